//! `features` and `simulate`: JSON in, JSON out.

use servoarena_env::{
    control::{first_commands, simulate as run},
    scenario::ServoConfig,
};
use std::io::{BufWriter, Read, Write};
use std::path::Path;

fn load(path: &Path) -> Result<ServoConfig, Box<dyn std::error::Error>> {
    let mut text = String::new();
    if path == Path::new("-") {
        std::io::stdin().read_to_string(&mut text)?;
    } else {
        text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    }
    Ok(ServoConfig::from_json(&text)?)
}

pub fn features(path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let out = first_commands(&load(path)?)?;
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

pub fn simulate(path: &Path, summary_only: bool) -> Result<(), Box<dyn std::error::Error>> {
    let result = run(&load(path)?)?;
    let mut out = BufWriter::new(std::io::stdout().lock());
    if !summary_only {
        for it in &result.iterations {
            serde_json::to_writer(&mut out, it)?;
            out.write_all(b"\n")?;
        }
    }
    serde_json::to_writer(&mut out, &serde_json::json!({ "summary": result.summary }))?;
    out.write_all(b"\n")?;
    Ok(())
}
