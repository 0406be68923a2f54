//! `servoarena reproduce`: the papers' simulations, run from the configs built into the binary,
//! written as JSON results, PNG figures in the papers' style and one markdown report that sets
//! each result beside what the paper reports.

mod cases;
mod readings;
mod sweeps;
mod table_one;
use crate::plot;

use cases::{CASES, Case, Runs};
use indicatif::{ProgressBar, ProgressStyle};
use servoarena_env::{
    control::{Run, simulate},
    scenario::ServoConfig,
};
use std::fmt::Write as _;
use std::path::Path;

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// One case run: its runs (label, result) and the check of its claim.
struct Done<'a> {
    case: &'a Case,
    runs: Vec<(String, Run)>,
    /// A sweep's section (its tabulation).
    table: Option<String>,
    check: cases::Check,
    figures: Vec<String>,
}

/// Runs every case (or `only`), writes `out/<case>/*.json|png` and `out/report.md`; prints one
/// JSON line per case. `fast` skips the figures (the checks and JSON are the same). Fails when a
/// claim does not hold.
pub fn run(out: &Path, only: Option<&str>, fast: bool) -> Result<()> {
    let chosen: Vec<&Case> = CASES.iter().filter(|c| only.is_none_or(|n| c.name == n)).collect();
    if chosen.is_empty() {
        let names: Vec<&str> = CASES.iter().map(|c| c.name).collect();
        return Err(format!("unknown case {:?}; cases: {}", only.unwrap_or(""), names.join(", ")).into());
    }
    std::fs::create_dir_all(out)?;
    // Every case's configs first (the sweeps draw theirs), so that the bar knows the total.
    let mut planned = Vec::new();
    for case in chosen {
        let configs: Vec<(String, ServoConfig)> = match &case.runs {
            Runs::Fixed(list) => list
                .iter()
                .map(|(label, json)| Ok((label.to_string(), ServoConfig::from_json(json)?)))
                .collect::<Result<_>>()?,
            Runs::Sweep { draw, .. } => draw(),
        };
        planned.push((case, configs));
    }
    let bar = ProgressBar::new(planned.iter().map(|(_, c)| c.len() as u64).sum());
    bar.set_style(ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} simulations ({eta} left) {msg}",
    )?);
    let mut done = Vec::new();
    for (case, configs) in planned {
        bar.set_message(case.name);
        let dir = out.join(case.name);
        std::fs::create_dir_all(&dir)?;
        let mut results = Vec::new();
        for (label, config) in configs {
            let mut r = simulate(&config)?;
            bar.inc(1);
            match case.runs {
                Runs::Fixed(_) => std::fs::write(dir.join(format!("{label}.json")), serde_json::to_string(&r)?)?,
                // A sweep's runs are counted, not plotted: the start is all a table needs.
                Runs::Sweep { .. } => r.iterations.truncate(1),
            }
            results.push((label, r));
        }
        let check = (case.check)(&results);
        let runs = results;
        let (table, figures) = match case.runs {
            Runs::Fixed(_) if fast => (None, Vec::new()),
            Runs::Fixed(_) => (None, figures(&dir, case, &runs)?),
            Runs::Sweep { tabulate, .. } => {
                // One file of summaries.
                let summaries: Vec<_> = runs
                    .iter()
                    .map(|(label, r)| serde_json::json!({ "label": label, "summary": r.summary }))
                    .collect();
                std::fs::write(dir.join("runs.json"), serde_json::to_string(&summaries)?)?;
                let (md, figures) = tabulate(&runs, (!fast).then_some(dir.as_path()))?;
                (Some(md), figures)
            }
        };
        bar.suspend(|| {
            println!(
            "{}",
                serde_json::json!({ "case": case.name, "claim": check.claim, "holds": check.holds, "measured": check.measured })
            )
        });
        done.push(Done {
            case,
            runs,
            table,
            check,
            figures,
        });
    }
    bar.finish_and_clear();
    std::fs::write(out.join("report.md"), report(&done))?;
    let failed: Vec<&str> = done.iter().filter(|d| !d.check.holds).map(|d| d.case.name).collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(format!("claims that do not hold: {}", failed.join(", ")).into())
    }
}

/// The case's figures: feature errors and camera velocities per run, the camera trajectories, the
/// image trajectories, and cond(L_v) where the set has it.
fn figures(dir: &Path, case: &Case, runs: &[(String, Run)]) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for (label, r) in runs {
        let k = r.iterations.first().map_or(0, |i| i.e.len());
        let errors: Vec<(String, Vec<f64>)> = (0..k)
            .map(|j| (format!("e{j}"), r.iterations.iter().map(|i| i.e[j]).collect()))
            .collect();
        let name = format!("errors-{label}.png");
        std::fs::write(
            dir.join(&name),
            plot::curves(&format!("{}: errors on {label}", case.figure), "e", &errors, false)?,
        )?;
        names.push(name);
        let axes = ["vx", "vy", "vz", "wx", "wy", "wz"];
        let v: Vec<(String, Vec<f64>)> = axes
            .iter()
            .enumerate()
            .map(|(j, a)| (a.to_string(), r.iterations.iter().map(|i| i.v[j]).collect()))
            .collect();
        let name = format!("velocities-{label}.png");
        std::fs::write(
            dir.join(&name),
            plot::curves(
                &format!("{}: camera velocities, {label} (m/s, rad/s)", case.figure),
                "v",
                &v,
                false,
            )?,
        )?;
        names.push(name);
        if r.iterations.iter().any(|i| i.cond_lv.is_some()) {
            let cond = vec![(
                "cond(L_v)".to_string(),
                r.iterations.iter().map(|i| i.cond_lv.unwrap_or(f64::NAN)).collect(),
            )];
            let name = format!("cond-lv-{label}.png");
            std::fs::write(
                dir.join(&name),
                plot::curves(&format!("{}: cond(L_v), {label}", case.figure), "cond", &cond, false)?,
            )?;
            names.push(name);
        }
    }
    // A run that ran away (R^ < 0) would squash the others: it is left out of the 3-D plot.
    let paths: Vec<(String, Vec<[f64; 3]>)> = runs
        .iter()
        .filter(|(_, r)| !r.summary.ran_away())
        .map(|(label, r)| (label.to_string(), r.iterations.iter().map(|i| i.pose.t).collect()))
        .collect();
    std::fs::write(
        dir.join("trajectory.png"),
        plot::trajectory(&format!("{}: camera trajectory (m)", case.figure), &paths)?,
    )?;
    names.push("trajectory.png".into());
    let tracks: Vec<(String, Vec<Vec<[f64; 2]>>)> = runs
        .iter()
        .map(|(label, r)| {
            let n = r.iterations.first().map_or(0, |i| i.pixels.len());
            let t = (0..n)
                .map(|p| r.iterations.iter().map(|i| i.pixels[p]).collect())
                .collect();
            (label.to_string(), t)
        })
        .collect();
    std::fs::write(
        dir.join("image.png"),
        plot::image_tracks(&format!("{}: image trajectories", case.figure), (640.0, 480.0), &tracks)?,
    )?;
    names.push("image.png".into());
    Ok(names)
}

fn report(done: &[Done]) -> String {
    let mut md = String::from(
        "# Reproduction of the papers' simulations\n\n\
         Written by `servoarena reproduce` from the configs in `configs/` (built into the binary): the \
         free-flying camera of both papers, its pose moved by the exponential map of the command over dt as \
         ViSP's simulator does. That simulator bounds no velocity; here the T-RO 2011 §IV-A cases and Table I \
         run unsaturated, and the other cases saturate at 1 m/s and 90 deg/s, a choice of this project. \
         For each case: what the paper reports, what ran here, the check of the claim, and where the two \
         differ, why (or that the cause is unknown). Where the paper leaves a setting open, the reading is \
         chosen from the evidence of case tro2011-readings and configs/README.md says why.\n\n| case | paper | figure | claim | holds |\n|---|---|---|---|---|\n",
    );
    for d in done {
        let _ = writeln!(
            md,
            "| [{}](#{}) | {} | {} | {} | {} |",
            d.case.name,
            d.case.name,
            d.case.paper,
            d.case.figure,
            d.check.claim,
            if d.check.holds { "yes" } else { "**no**" }
        );
    }
    for d in done {
        let _ = write!(
            md,
            "\n## {}\n\n{}, {}. **Paper:** {}\n\n",
            d.case.name, d.case.paper, d.case.figure, d.case.reported
        );
        if let Some(table) = &d.table {
            md.push_str(table);
        } else {
            md.push_str(
                "| run | outcome | iterations | final ‖t‖ (m) | final θ (rad) | path (m) | max ‖v‖ (m/s) | cond(L_v) at start |\n\
                 |---|---|---|---|---|---|---|---|\n",
            );
            for (label, r) in &d.runs {
                let s = &r.summary;
                let outcome = s.ending();
                let _ = writeln!(
                    md,
                    "| {label} | {outcome} | {} | {:.3} | {:.3} | {:.3} | {:.2e} | {} |",
                    s.iterations,
                    s.final_translation_error,
                    s.final_rotation_error,
                    s.path_length,
                    s.max_translation_speed,
                    s.initial_cond_lv.map_or("—".into(), |c| format!("{c:.1}"))
                );
            }
        }
        let _ = write!(
            md,
            "\n**Claim:** {} — {}. Measured: {}.\n",
            d.check.claim,
            if d.check.holds { "holds" } else { "**does not hold**" },
            d.check.measured
        );
        if let Some(why) = d.case.differs {
            let _ = write!(md, "\n**Differs from the paper:** {why}\n");
        }
        if !d.figures.is_empty() {
            md.push('\n');
            for f in &d.figures {
                let _ = writeln!(md, "![{f}]({}/{f})", d.case.name);
            }
        }
    }
    md
}
