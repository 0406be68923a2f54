//! `servoarena tune`: every law variant's gains searched on training seeds
//! (`servoarena_env::eval::tuning`), written as the one file `all_baselines` reads.

use indicatif::{ProgressBar, ProgressStyle};
use servoarena_env::eval::tuned::TunedGains;
use servoarena_env::eval::tuning::{about, tune};
use servoarena_env::eval::{Builtin, all_baselines};
use servoarena_env::scenario::{env_ids, make_spec};
use std::path::Path;

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Tunes `only` (every registered id when empty), of those only the variants of `features`
/// (all when empty), and writes `out`, keeping every other entry the file already holds.
pub fn run(only: &[String], features: &[String], out: &Path) -> Result<()> {
    let ids = if only.is_empty() { env_ids() } else { only.to_vec() };
    let mut file: TunedGains = match std::fs::read_to_string(out) {
        Ok(text) => serde_json::from_str(&text)?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => TunedGains {
            about: String::new(),
            gains: Default::default(),
        },
        Err(e) => return Err(e.into()),
    };
    file.about = about();
    let mut plan = Vec::new();
    for id in &ids {
        let spec = make_spec(id)?;
        for b in all_baselines(&spec).into_iter().filter(Builtin::tunable) {
            if features.is_empty() || features.iter().any(|f| b.id().split('/').next() == Some(f)) {
                plan.push((spec.clone(), b));
            }
        }
    }
    let bar = ProgressBar::new(plan.len() as u64);
    bar.set_style(ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} variants ({eta} left) {msg}",
    )?);
    // A whole id is replaced, so that a variant it lacks goes; a feature's entries are
    // overwritten one by one.
    if features.is_empty() {
        for id in &ids {
            file.gains.remove(id);
        }
    }
    for (spec, base) in plan {
        bar.set_message(format!("{} {}", spec.id, base.id()));
        let tuned = tune(&spec, &base)?;
        bar.suspend(|| {
            println!(
                "{}",
                serde_json::json!({ "env_id": spec.id, "controller": base.id(), "tuned": tuned })
            )
        });
        file.gains.entry(spec.id.clone()).or_default().insert(base.id(), tuned);
        bar.inc(1);
    }
    bar.finish_and_clear();
    std::fs::write(out, serde_json::to_string_pretty(&file)? + "\n")?;
    Ok(())
}
