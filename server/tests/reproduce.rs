//! `servoarena reproduce` on the real binary: every case's claim holds, the JSON results parse,
//! the figures are real PNG files of the plotted size, and the report lists every case.

use std::path::Path;
use std::process::Command;

fn reproduce(out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_servoarena"))
        .arg("reproduce")
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// (width, height) from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn every_case_holds_with_json_png_figures_and_a_report() {
    let out = std::env::temp_dir().join(format!("servoarena-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = reproduce(&out, &[]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let lines: Vec<serde_json::Value> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines.len() >= 20, "both papers' cases");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for line in &lines {
        let case = line["case"].as_str().unwrap();
        assert_eq!(line["holds"], true, "{line}");
        assert!(report.contains(&format!("## {case}")), "{case} missing from the report");
        let dir = out.join(case);
        let (mut pngs, mut sweep) = (0, false);
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            match p.extension().and_then(|x| x.to_str()) {
                Some("png") => {
                    assert_eq!(png_size(&p), (640, 420));
                    // Drawn, not blank: a plot of a few curves compresses to more than this.
                    assert!(std::fs::metadata(&p).unwrap().len() > 10_000, "{}", p.display());
                    assert!(report.contains(&format!("{case}/{}", p.file_name().unwrap().to_str().unwrap())));
                    pngs += 1;
                }
                Some("json") => {
                    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
                    if p.file_name().unwrap() == "runs.json" {
                        // A sweep: every drawn run's summary.
                        sweep = true;
                        let runs = r.as_array().unwrap();
                        assert!(runs.len() >= 20, "{case}");
                        assert!(runs.iter().all(|x| ended(&x["summary"]) && x["label"].is_string()));
                    } else {
                        assert!(r["iterations"].as_array().unwrap().len() > 10);
                        assert!(ended(&r["summary"]));
                    }
                }
                _ => {}
            }
        }
        // Errors and velocities per run, the trajectory and the image; a sweep is a table, and a
        // figure where it has one.
        assert!(sweep || pngs >= 4, "{case}: {pngs} figures");
        assert!(!sweep || pngs <= 1, "{case}: {pngs} figures");
    }
    // The paper's claims the checks stand for, among them Table I with its draw and Fig. 6.
    let holds = |case: &str| lines.iter().any(|l| l["case"] == case && l["holds"] == true);
    for case in [
        "tro2009-table-1",
        "tro2009-table-1-orbit",
        "tro2011-large-rotation",
        "tro2011-readings",
    ] {
        assert!(holds(case), "{case}");
    }
    assert!(out.join("tro2009-table-1/success-by-zeta0.png").is_file());
    assert!(report.contains("s_cc fails on a substantial share"));
    assert!(report.contains("s_pp crosses the cylinder of singularities and ends at another global minimum"));
    assert!(report.contains("s_sp does not translate the camera; s_pp does"));
    assert!(report.contains("**Differs from the paper:**"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn fast_skips_the_figures_and_an_unknown_case_is_an_error() {
    let out = std::env::temp_dir().join(format!("servoarena-reproduce-fast-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = reproduce(&out, &["--fast", "--case", "tro2011-rotation"]);
    assert!(run.status.success());
    assert!(out.join("tro2011-rotation/s_sp.json").exists());
    assert!(!out.join("tro2011-rotation/trajectory.png").exists());
    let bad = reproduce(&out, &["--case", "no-such-case"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown case"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_fast_run_checks_the_claims_the_papers_prove() {
    let out = std::env::temp_dir().join(format!("servoarena-reproduce-claims-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = reproduce(&out, &["--fast"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let holds = |case: &str| {
        String::from_utf8_lossy(&run.stdout)
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .find(|v| v["case"] == case)
            .map(|v| (v["holds"] == true, v["measured"].as_str().unwrap().to_string()))
            .unwrap_or_else(|| panic!("{case} did not run"))
    };
    // T-RO 2011: zero translation for rotations with s_sp, even with depth errors, and on the arm.
    for case in [
        "tro2011-rotation",
        "tro2011-large-rotation",
        "tro2011-large-rotation-depth-errors",
    ] {
        let (ok, measured) = holds(case);
        assert!(ok, "{case}: {measured}");
    }
    // T-RO 2009: global convergence of s for every R^ > 0 (8 values, 6 starts each) ...
    let (ok, measured) = holds("tro2009-radius-sweep");
    assert!(ok && measured.matches("6/6").count() == 8, "{measured}");
    // ... local convergence of s_n for R^ > 0 ...
    let (ok, measured) = holds("tro2009-s_n-local");
    assert!(ok && measured.matches("5/5").count() == 4, "{measured}");
    // ... and s_p keeps the ball's image off the paracatadioptric image centre, where s crosses it.
    let (ok, measured) = holds("tro2009-paracatadioptric");
    assert!(ok, "{measured}");
    // No figures in the fast run.
    assert!(!out.join("tro2009-paracatadioptric/image.png").exists());
    assert!(out.join("tro2009-table-1/runs.json").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// Whether a recorded summary says how its run ended: a reason's code, or the law's error.
fn ended(summary: &serde_json::Value) -> bool {
    summary["reason"]["code"].is_string() || summary["law_error"].is_string()
}
