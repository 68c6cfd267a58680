//! End-to-end tests of `paper-repro critical-velocity` and `work-precision`:
//! the classifier on runs whose answer is known, the work-precision table, and
//! bad input (exit 2, one `error:` line, nothing written).

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_paper-repro")).args(args).output().expect("run paper-repro")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("studies-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn assert_bad(args: &[&str]) {
    let o = run(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: stderr {err:?}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: {err:?}");
    assert!(lines[0].starts_with("error:") && !err.contains("panicked"), "{args:?}: {err:?}");
}

fn records(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records().map(|rec| h.iter().cloned().zip(rec.unwrap().iter().map(String::from)).collect()).collect()
}

fn num(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?} is not a number", r[k]))
}

/// Well below the linear-stability threshold of steady sliding (1.59 mm/s for the
/// memoryless falling law at F0 = 1200 N) the idle table sticks and slips; well
/// above it, and with the cutting force engaged, it slides steadily.
#[test]
fn classifier_on_runs_with_known_answers() {
    let out = scratch("cv").join("cv");
    let o = run(&[
        "critical-velocity",
        "--out",
        out.to_str().unwrap(),
        "--v0",
        "5e-4:6e-3:2",
        "--set",
        "friction=falling",
        "--no-timing",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["critical_velocity.csv", "critical_velocity.png", "critical_velocity.svg", "manifest.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let rows = records(&out.join("critical_velocity.csv"));
    assert_eq!(rows.len(), 4, "2 velocities x 2 phases");
    let find = |phase: &str, v0: f64| rows.iter().find(|r| r["phase"] == phase && num(r, "v0_m_s") == v0).unwrap();
    let slow = find("1", 5e-4);
    assert_eq!(slow["class"], "stick-slip", "{slow:?}");
    assert!(num(slow, "stick_fraction") > 0.05 && num(slow, "amplitude_v1_m_s") > 2.5e-4, "{slow:?}");
    assert_eq!(slow["linear_curve"], "unstable");
    let fast = find("1", 6e-3);
    assert_eq!(fast["class"], "steady", "{fast:?}");
    assert_eq!(num(fast, "stick_fraction"), 0.0);
    assert!(num(fast, "amplitude_v1_m_s") < 0.01 * 6e-3, "{fast:?}");
    assert_eq!(fast["linear_curve"], "stable");
    assert_eq!(find("2", 6e-3)["class"], "steady");
    let m: Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let c1 = m["critical"].as_array().unwrap().iter().find(|c| c["phase"] == 1).unwrap();
    assert_eq!(c1["v_crit"], 6e-3);
    assert_eq!(c1["last_unsteady"], 5e-4);
    let lin = m["closed_form_phase1_curve_m_s"].as_f64().unwrap();
    assert!((lin - 1.5938e-3).abs() < 1e-6, "{lin}");
    assert!(m["wall_s"].is_null());
}

#[test]
fn critical_velocity_bad_input() {
    let dir = scratch("cv-bad");
    let out = dir.join("cv");
    let o = out.to_str().unwrap();
    for v0 in ["", "0:1e-3:5", "-1e-3:1e-3:4", "2e-3:1e-3:5", "1e-3:1e-3:5", "1e-3:2e-3:0", "1e-3:2e-3:1", "a:b:c"] {
        assert_bad(&["critical-velocity", "--out", o, "--v0", v0]);
    }
    assert_bad(&["critical-velocity", "--out", o, "--method", "nosuchmethod"]);
    assert_bad(&["critical-velocity", "--out", o, "--set", "v0=1e-3"]);
    assert_bad(&["critical-velocity", "--out", o, "--set", "f0=-3"]);
    assert!(!out.exists(), "bad input created the output directory");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    assert_bad(&["critical-velocity", "--out", file.to_str().unwrap(), "--v0", "1e-3:2e-3:2"]);
}

fn methods() -> Vec<(String, bool)> {
    let o = run(&["list", "--json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["name"].as_str().unwrap().to_string(), m["dae"] == true))
        .collect()
}

/// Every registered method at three tolerances on HIRES: one row each, finite
/// numbers, and the error falls as the tolerance does.
#[test]
fn work_precision_table() {
    let out = scratch("wp").join("wp");
    // HIRES is stiff: dopri5 and tsit5 stop with a "problem is stiff" error by
    // default. The table is what is tested here, so their stiffness detection is
    // switched off through the one solver-option path (`--solver`), which the study
    // applies to every method.
    let o = run(&[
        "work-precision",
        "--model",
        "hires",
        "--rtols",
        "1e-4,1e-7,1e-10",
        "--solver",
        "erk.detect_stiffness=false",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["work_precision.csv", "work_precision.png", "work_precision.svg", "manifest.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let mut r = csv::Reader::from_path(out.join("work_precision.csv")).unwrap();
    assert_eq!(
        r.headers().unwrap().iter().collect::<Vec<_>>(),
        [
            "model",
            "method",
            "rtol",
            "atol",
            "error",
            "scd",
            "wall_s",
            "steps",
            "rejected",
            "rhs_evals",
            "jac_evals",
            "lu_decomps",
            "switch_error",
            "switch_scd"
        ]
    );
    let rows = records(&out.join("work_precision.csv"));
    // Every registered method, and diffsol run natively on both backends (HIRES is an
    // ODE with an analytic Jacobian and no switches).
    let mut all: Vec<String> = methods().into_iter().map(|(m, _)| m).collect();
    all.extend(["diffsol-native-nalgebra".to_string(), "diffsol-native-faer".to_string()]);
    assert_eq!(rows.len(), all.len() * 3, "one row per method and tolerance");
    for r in &rows {
        assert!(r["switch_error"].is_empty() && r["switch_scd"].is_empty(), "HIRES does not switch: {r:?}");
    }
    for m in &all {
        let mine: Vec<&BTreeMap<String, String>> = rows.iter().filter(|r| &r["method"] == m).collect();
        assert_eq!(mine.len(), 3, "{m}");
        for r in &mine {
            assert_eq!(r["model"], "hires");
            for k in ["rtol", "atol", "error", "scd", "wall_s"] {
                assert!(num(r, k).is_finite(), "{m}: {k} = {}", r[k]);
            }
            assert!(num(r, "wall_s") > 0.0 && num(r, "steps") > 0.0 && num(r, "rhs_evals") > 0.0);
        }
        let rt: Vec<f64> = mine.iter().map(|r| num(r, "rtol")).collect();
        assert_eq!(rt, [1e-4, 1e-7, 1e-10]);
        let err: Vec<f64> = mine.iter().map(|r| num(r, "error")).collect();
        assert!(err[0] > err[1] && err[1] > err[2], "{m}: error does not fall with the tolerance: {err:?}");
    }
    let m: Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert!(m["reference"].as_str().unwrap().starts_with("published"));
}

#[test]
fn work_precision_skips_explicit_methods_on_daes_and_computes_references() {
    let dir = scratch("wp-dae");
    let out = dir.join("dae");
    let o = run(&[
        "work-precision",
        "--model",
        "rober-dae",
        "--methods",
        "dopri5,rodas5p",
        "--rtols",
        "1e-4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("dopri5"), "the skip is reported: {}", stderr(&o));
    let rows = records(&out.join("work_precision.csv"));
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["method"], "rodas5p");
    let m: Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["skipped"][0]["method"], "dopri5");

    // The grinder has no published reference: a tight rodas5p run is the reference.
    // It switches between stick and slip, so the switch times are measured too, also
    // for native diffsol (restarted at every switch; it has no samples, so no
    // trajectory error).
    let out = dir.join("grinder");
    let o = run(&[
        "work-precision",
        "--model",
        "grinder",
        "--methods",
        "rodas5p,diffsol-native-nalgebra",
        "--rtols",
        "1e-5,1e-8",
        "--set",
        "t_end=0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let reference = m["reference"].as_str().unwrap();
    assert!(reference.contains("rodas5p") && reference.contains("1e-12"), "{reference}");
    let rows = records(&out.join("work_precision.csv"));
    assert_eq!(rows.len(), 4, "2 methods x 2 tolerances");
    assert!(num(&rows[0], "error") > num(&rows[1], "error"), "{rows:?}");
    // The switch times of a run at rtol 1e-8 are closer to the reference's than at
    // 1e-5, and both have at least 3 digits on the run's time scale, for both drivers.
    for pair in rows.chunks(2) {
        let (s5, s8) = (num(&pair[0], "switch_scd"), num(&pair[1], "switch_scd"));
        assert!(s8 > s5 && s5 > 3.0, "{}: switch digits {s5} (1e-5), {s8} (1e-8)", pair[0]["method"]);
    }
    assert_eq!(rows[2]["method"], "diffsol-native-nalgebra");
    assert!(num(&rows[2], "error").is_nan(), "native runs have no trajectory: {:?}", rows[2]);
    assert!(out.join("matched_switch_times.csv").is_file());
    assert_eq!(m["matched_switch_times"].as_array().unwrap().len(), 8, "2 methods x 4 targets");
}

/// diffsol's sparse backend (`diffsol-native-faer-sparse`: faer's sparse LU over the
/// pattern diffsol detects from the `J v` closure, as for its own users) takes the
/// same steps as its dense default (nalgebra) and reaches the same accuracy, so the
/// sparse run loses no nonzero of BRUSS's Jacobian (a missing one would change the
/// Newton iteration and the steps). Expected value: diffsol's own dense run.
#[test]
fn work_precision_runs_diffsol_on_its_sparse_backend() {
    let dir = scratch("wp-sparse");
    let out = dir.join("bruss");
    let o = run(&[
        "work-precision",
        "--model",
        "bruss",
        "--set",
        "n=20",
        "--methods",
        "diffsol-native-nalgebra,diffsol-native-faer-sparse",
        "--rtols",
        "1e-5,1e-8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = records(&out.join("work_precision.csv"));
    assert_eq!(rows.len(), 4, "2 methods x 2 tolerances");
    for (dense, sparse) in rows[..2].iter().zip(&rows[2..]) {
        assert_eq!(sparse["method"], "diffsol-native-faer-sparse");
        assert_eq!(dense["steps"], sparse["steps"], "{dense:?} vs {sparse:?}");
        let (ed, es) = (num(dense, "error"), num(sparse, "error"));
        assert!((ed - es).abs() <= 1e-3 * ed, "errors {ed:e} vs {es:e}");
    }
    assert!(num(&rows[2], "error") > num(&rows[3], "error"), "{rows:?}");
}

#[test]
fn work_precision_bad_input() {
    let dir = scratch("wp-bad");
    let out = dir.join("wp");
    let o = out.to_str().unwrap();
    assert_bad(&["work-precision", "--model", "hires", "--methods", "rodas5p,nosuchmethod", "--out", o]);
    assert_bad(&["work-precision", "--model", "nosuchmodel", "--out", o]);
    assert_bad(&["work-precision", "--model", "hires", "--rtols", "0", "--out", o]);
    assert_bad(&["work-precision", "--model", "hires", "--rtols", "-1e-6", "--out", o]);
    assert_bad(&["work-precision", "--model", "hires", "--repeats", "2", "--out", o]);
    // Every requested method skipped (native diffsol and an explicit method on a DAE):
    // nothing to run is bad input, not an empty study.
    assert_bad(&["work-precision", "--model", "rober-dae", "--methods", "diffsol-native-nalgebra,dopri5", "--out", o]);
    // A misspelt peer is refused with the names that exist, the native peers included.
    let e = stderr(&run(&["work-precision", "--model", "hires", "--methods", "diffsol-native", "--out", o]));
    assert!(e.contains("diffsol-native-nalgebra") && e.contains("rodas5p"), "{e}");
    assert!(!out.exists(), "bad input created the output directory");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    assert_bad(&[
        "work-precision",
        "--model",
        "hires",
        "--methods",
        "rodas5p",
        "--rtols",
        "1e-4",
        "--out",
        file.to_str().unwrap(),
    ]);
}

/// `matched_accuracy.csv` beside `work_precision.csv`: one row per method and
/// target scd, finite times where the curve reaches the target, and the baseline's
/// own speed-up is 1.
#[test]
fn work_precision_matched_accuracy() {
    let out = scratch("wp-matched").join("wp");
    let o = run(&[
        "work-precision",
        "--model",
        "hires",
        "--methods",
        "rodas5p,diffsol-bdf",
        "--rtols",
        "1e-4,1e-6,1e-8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("matched accuracy on hires"));
    let path = out.join("matched_accuracy.csv");
    assert!(path.is_file(), "matched_accuracy.csv missing");
    let mut r = csv::Reader::from_path(&path).unwrap();
    assert_eq!(
        r.headers().unwrap().iter().collect::<Vec<_>>(),
        [
            "model",
            "method",
            "target_scd",
            "wall_s",
            "speedup_vs_diffsol_bdf",
            "speedup_vs_fastest_diffsol",
            "fastest_diffsol",
            "steps",
            "rhs_evals",
            "jac_evals",
            "lu_decomps"
        ]
    );
    let rows = records(&path);
    assert_eq!(rows.len(), 2 * 4, "2 methods x 4 targets");
    let wp = records(&out.join("work_precision.csv"));
    let mut finite = 0;
    for r in &rows {
        assert_eq!(r["model"], "hires");
        let t = num(r, "target_scd");
        assert!([4.0, 6.0, 8.0, 10.0].contains(&t), "{r:?}");
        let scds: Vec<f64> = wp.iter().filter(|w| w["method"] == r["method"]).map(|w| num(w, "scd")).collect();
        let (lo, hi) = scds.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &s| (a.min(s), b.max(s)));
        if r["wall_s"].is_empty() {
            assert!(r["speedup_vs_diffsol_bdf"].is_empty(), "{r:?}");
            continue;
        }
        finite += 1;
        assert!(t >= lo && t <= hi, "no extrapolation: {r:?} from scd {scds:?}");
        let w = num(r, "wall_s");
        assert!(w.is_finite() && w > 0.0, "{r:?}");
        if !r["speedup_vs_diffsol_bdf"].is_empty() {
            let s = num(r, "speedup_vs_diffsol_bdf");
            assert!(s.is_finite() && s > 0.0, "{r:?}");
            if r["method"] == "diffsol-bdf" {
                assert!((s - 1.0).abs() < 1e-12, "{r:?}");
            }
        }
    }
    // Both methods span scd 6 (about 4..9 at rtol 1e-4..1e-8 on HIRES).
    for m in ["rodas5p", "diffsol-bdf"] {
        let r = rows.iter().find(|r| r["method"] == m && num(r, "target_scd") == 6.0).unwrap();
        assert!(!r["wall_s"].is_empty() && !r["speedup_vs_diffsol_bdf"].is_empty(), "{r:?}");
    }
    assert!(finite >= 2);
    let m: Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["matched_accuracy"].as_array().unwrap().len(), 8);
}
