//! End-to-end tests of the `paper-repro` binary against the CLI contract
//! (DESIGN section 6): listings, `simulate --json` and `--csv`, and exit status 2
//! with exactly one `error:` line for every kind of bad input.
//!
//! The grinder cases need the `grinder` model in the catalog; they fail (with a
//! message saying so) until it is there.

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_paper-repro"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run paper-repro")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("utf-8 stdout")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("utf-8 stderr")
}

/// A fresh scratch directory under the target directory.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn list_json() -> Value {
    let o = run(&["list", "--json"]);
    assert!(o.status.success(), "list --json failed: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).expect("list --json is JSON")
}

fn names(v: &Value, what: &str) -> Vec<String> {
    v[what].as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap().to_string()).collect()
}

fn has_grinder() -> bool {
    names(&list_json(), "models").iter().any(|n| n == "grinder")
}

/// Asserts exit status `code` and exactly one stderr line, starting with `error:`.
fn assert_error(args: &[&str], code: i32) -> String {
    let o = run(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: status {:?}, stderr {err:?}", o.status);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: want one stderr line, got {err:?}");
    assert!(lines[0].starts_with("error:"), "{args:?}: {err:?}");
    assert!(!err.contains("panicked"), "{args:?}: {err:?}");
    lines[0].to_string()
}

fn assert_bad_input(args: &[&str]) -> String {
    assert_error(args, 2)
}

#[test]
fn list_names_every_model_and_method() {
    let o = run(&["list"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let v = list_json();
    let models = names(&v, "models");
    let methods = names(&v, "methods");
    for m in ["rober", "rober-dae", "hires", "vdpol", "orego", "pollution", "prothero-robinson"] {
        assert!(models.iter().any(|n| n == m), "model {m} missing from {models:?}");
    }
    assert!(methods.iter().any(|n| n == "ros3p"), "{methods:?}");
    for n in models.iter().chain(&methods) {
        assert!(text.contains(n.as_str()), "text listing lacks {n}");
    }
    for m in v["models"].as_array().unwrap() {
        for p in m["parameters"].as_array().unwrap() {
            for field in ["key", "default", "unit", "doc"] {
                assert!(p.get(field).is_some(), "{m}: parameter without {field}");
            }
            assert!(text.contains(p["key"].as_str().unwrap()));
        }
    }
    for m in v["methods"].as_array().unwrap() {
        for field in ["family", "order", "dense_order", "dae"] {
            assert!(m.get(field).is_some(), "{m}: no {field}");
        }
    }
}

#[test]
fn simulate_json_has_every_contract_field() {
    let o = run(&["simulate", "--model", "hires", "--method", "ros3p", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert_eq!(out.trim().lines().count(), 1, "one JSON object on one line: {out}");
    let v: Value = serde_json::from_str(&out).expect("JSON");
    for f in [
        "model",
        "method",
        "rtol",
        "atol",
        "t_end",
        "parameters",
        "state_names",
        "final_state",
        "stats",
        "events",
        "summary",
        "wall_s",
    ] {
        assert!(v.get(f).is_some(), "missing field {f} in {v}");
    }
    for f in ["steps", "rejected", "rhs_evals", "jac_evals", "lu_decomps"] {
        assert!(v["stats"][f].as_u64().is_some(), "stats.{f} in {v}");
    }
    assert_eq!(v["model"], "hires");
    assert_eq!(v["method"], "ros3p");
    assert_eq!(v["rtol"], 1e-6);
    // Without --atol the model's rule applies: atol = rtol * 1e-4 for the test set
    // (models::testset::ATOL_SCALE, the Bari test set's usual choice).
    assert_eq!(v["atol"], 1e-6 * stickslip_models::testset::ATOL_SCALE);
    assert!(v["parameters"].is_object());
    assert!(v["events"].as_array().unwrap().is_empty());
    assert!(v["summary"].is_null());
    assert!(v["t_end"].as_f64().unwrap() > 0.0);
    assert!(v["wall_s"].as_f64().unwrap() >= 0.0);
    let names = v["state_names"].as_array().unwrap();
    let y = v["final_state"].as_array().unwrap();
    assert_eq!(names.len(), 8, "HIRES has 8 components");
    assert_eq!(y.len(), names.len());
    assert!(y.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)), "{y:?}");
    assert!(v["stats"]["steps"].as_u64().unwrap() > 0);
    // HIRES has a published reference at its default end time.
    assert!(v["reference_scd"].as_f64().is_some_and(|d| d > 2.0), "{v}");
}

#[test]
fn simulate_json_is_deterministic_apart_from_wall_time() {
    let args = ["simulate", "--model", "vdpol", "--method", "ros3p", "--json", "--t-end", "0.5"];
    let mut a: Value = serde_json::from_str(&stdout(&run(&args))).unwrap();
    let mut b: Value = serde_json::from_str(&stdout(&run(&args))).unwrap();
    a["wall_s"] = Value::Null;
    b["wall_s"] = Value::Null;
    assert_eq!(a, b);
    assert_eq!(a["t_end"], 0.5);
}

#[test]
fn simulate_settings_are_recorded() {
    let o = run(&["simulate", "--model", "vdpol", "--method", "ros3p", "--set", "eps=1e-3", "--t-end", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["parameters"]["eps"], 1e-3, "{v}");
}

#[test]
fn simulate_human_summary() {
    let o = run(&["simulate", "--model", "hires", "--method", "ros3p"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("hires") && text.contains("ros3p") && text.contains("steps"), "{text}");
}

#[test]
fn simulate_csv_writes_header_and_samples() {
    let dir = scratch("csv");
    let file = dir.join("hires.csv");
    let o = run(&[
        "simulate",
        "--model",
        "hires",
        "--method",
        "ros3p",
        "--csv",
        file.to_str().unwrap(),
        "--samples",
        "11",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let names: Vec<&str> = v["state_names"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    assert_eq!(lines[0], format!("t,{}", names.join(",")));
    assert_eq!(lines.len(), 1 + 11, "header and 11 rows");
    let t_end = v["t_end"].as_f64().unwrap();
    let rows: Vec<Vec<f64>> =
        lines[1..].iter().map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect()).collect();
    assert!(rows.iter().all(|r| r.len() == names.len() + 1));
    assert_eq!(rows[0][0], 0.0);
    assert_eq!(rows[10][0], t_end);
    for w in rows.windows(2) {
        assert!(w[1][0] > w[0][0]);
    }
    // The last row is the final state, exactly.
    let fin: Vec<f64> = v["final_state"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(&rows[10][1..], fin.as_slice());
    // The default sample count.
    let file2 = dir.join("default.csv");
    let o =
        run(&["simulate", "--model", "vdpol", "--method", "ros3p", "--t-end", "0.1", "--csv", file2.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&file2).unwrap().lines().count(), 1 + 1001);
}

#[test]
fn bad_names_exit_2() {
    let l = assert_bad_input(&["simulate", "--model", "nosuchmodel", "--method", "ros3p"]);
    assert!(l.contains("nosuchmodel"), "{l}");
    let l = assert_bad_input(&["simulate", "--model", "hires", "--method", "nosuchmethod"]);
    assert!(l.contains("nosuchmethod"), "{l}");
    let l = assert_bad_input(&["simulate", "--model", "hires", "--method", "ros3p", "--set", "nosuchkey=1"]);
    assert!(l.contains("nosuchkey"), "{l}");
}

#[test]
fn bad_values_exit_2() {
    let sim = |extra: &[&str]| {
        let mut a = vec!["simulate", "--model", "vdpol", "--method", "ros3p"];
        a.extend_from_slice(extra);
        assert_bad_input(&a)
    };
    assert!(sim(&["--set", "eps=nan"]).contains("eps"));
    assert!(sim(&["--set", "eps=1e-6x"]).contains("eps"));
    assert!(sim(&["--set", "eps"]).contains("eps"));
    sim(&["--set", "=1"]);
    assert!(sim(&["--rtol", "0"]).contains("rtol"));
    assert!(sim(&["--rtol", "-1"]).contains("rtol"));
    assert!(sim(&["--rtol", "abc"]).contains("rtol"));
    assert!(sim(&["--rtol", "nan"]).contains("rtol"));
    assert!(sim(&["--atol", "-1e-9"]).contains("atol"));
    assert!(sim(&["--t-end", "0"]).contains("t-end"));
    assert!(sim(&["--t-end", "-5"]).contains("t-end"));
    assert!(sim(&["--t-end", "inf"]).contains("t-end"));
    assert!(sim(&["--samples", "1"]).contains("samples"));
    assert!(sim(&["--samples", "-4"]).contains("samples"));
    sim(&["--csv", "/nonexistent-dir-paper-repro/out.csv"]);
}

#[test]
fn usage_errors_exit_2_and_help_exits_0() {
    assert_bad_input(&[]);
    assert_bad_input(&["nosuchcommand"]);
    assert_bad_input(&["simulate", "--model", "hires"]);
    assert_bad_input(&["simulate", "--model", "hires", "--method", "ros3p", "--frobnicate"]);
    for args in [&["--help"][..], &["--version"], &["simulate", "--help"]] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}");
        assert!(!stdout(&o).is_empty());
    }
}

#[test]
fn solver_failure_exits_1_and_says_where() {
    let l = assert_error(&["simulate", "--model", "hires", "--method", "ros3p", "--max-steps", "5"], 1);
    assert!(l.contains("ros3p") && l.contains("hires") && l.contains("t ="), "{l}");
    // An rtol below what double precision can deliver is refused before any step: bad input.
    assert_bad_input(&["simulate", "--model", "hires", "--method", "ros3p", "--rtol", "1e-17"]);
    assert_bad_input(&["simulate", "--model", "hires", "--method", "ros3p", "--max-steps", "0"]);
}

#[test]
fn study_commands_refuse_bad_arguments() {
    // The commands themselves are tested in tests/figures.rs and tests/studies.rs.
    assert_bad_input(&["figures", "--out", "x", "--method", "nosuchmethod"]);
    assert_bad_input(&["work-precision", "--model", "hires", "--rtols", "0", "--out", "x"]);
    assert_bad_input(&["critical-velocity", "--out", "x", "--v0", "1:2"]);
    assert_bad_input(&["work-precision", "--model", "hires"]);
}

#[test]
fn grinder_bad_values_exit_2() {
    assert!(has_grinder(), "the grinder model is not in the catalog yet (models/src/grinder is being written)");
    let g = |extra: &[&str]| {
        let mut a = vec!["simulate", "--model", "grinder", "--method", "ros3p", "--t-end", "0.01"];
        a.extend_from_slice(extra);
        assert_bad_input(&a)
    };
    assert!(g(&["--set", "f0=nan"]).contains("f0"));
    assert!(g(&["--set", "m1=-1"]).contains("m1"));
    assert!(g(&["--set", "friction=nosuchlaw"]).contains("friction"));
    assert!(g(&["--set", "f0=12OO"]).contains("f0"));
}

#[test]
fn grinder_parameters_are_listed_and_recorded() {
    assert!(has_grinder(), "the grinder model is not in the catalog yet (models/src/grinder is being written)");
    let v = list_json();
    let grinder = v["models"].as_array().unwrap().iter().find(|m| m["name"] == "grinder").unwrap();
    let keys: Vec<&str> =
        grinder["parameters"].as_array().unwrap().iter().map(|p| p["key"].as_str().unwrap()).collect();
    for k in ["phase", "friction", "formulation", "f0", "v0", "x0", "t1", "m1", "m2", "c1", "k1"] {
        assert!(keys.contains(&k), "grinder key {k} missing from {keys:?}");
    }
}

fn grinder_json(extra: &[&str]) -> Value {
    let mut a = vec!["simulate", "--model", "grinder", "--method", "rodas5p", "--json"];
    a.extend_from_slice(extra);
    let o = run(&a);
    assert!(o.status.success(), "{a:?}: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).expect("JSON")
}

/// Every event has the contract fields, kinds are stick/slip/mode, mode names are
/// the ContactMode names, times increase, and consecutive events chain (to == next from).
fn check_events(v: &Value) -> Vec<(f64, String, String, String)> {
    let names = ["stick", "slip+", "slip-", "slip+held", "slip-held", "slip+plateau", "slip-plateau", "smooth"];
    let ev: Vec<(f64, String, String, String)> = v["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let s = |k: &str| e[k].as_str().unwrap_or_else(|| panic!("event without {k}: {e}")).to_string();
            (e["t"].as_f64().unwrap(), s("kind"), s("from"), s("to"))
        })
        .collect();
    for (t, kind, from, to) in &ev {
        assert!(names.contains(&from.as_str()) && names.contains(&to.as_str()), "{from} -> {to}");
        let want = match (from == "stick", to == "stick") {
            (false, true) => "stick",
            (true, false) => "slip",
            _ => "mode",
        };
        assert_eq!(kind, want, "at t = {t}: {from} -> {to}");
    }
    for w in ev.windows(2) {
        assert!(w[1].0 >= w[0].0, "event times decrease: {} then {}", w[0].0, w[1].0);
        assert_eq!(w[0].3, w[1].2, "events do not chain at t = {}", w[1].0);
    }
    ev
}

/// Phase 1 with exact switching keeps stick–slip and reports a cycle, with the
/// default `friction=falling` (the paper's curve without its held branch): under the
/// paper's memory law the paper's drive damping lets the table slip only once
/// (docs/model.md, "The memory law as modes"). Expected values: the validation
/// suite's converged cycle (period 0.0241700 s, stick 0.0088433 s).
#[test]
fn grinder_phase_1_reports_stick_slip_events_and_a_cycle() {
    let v = grinder_json(&[]);
    assert_eq!(v["parameters"]["friction"], "falling", "the default law");
    let ev = check_events(&v);
    let kinds = |k: &str| ev.iter().filter(|e| e.1 == k).count();
    assert!(kinds("stick") >= 15 && kinds("slip") >= 15, "{ev:?}");
    assert_eq!((ev[0].1.as_str(), ev[0].2.as_str(), ev[0].3.as_str()), ("slip", "stick", "slip+"));
    let s = &v["summary"];
    let period = s["period"].as_f64().expect("a period in phase 1");
    assert!((period - 0.02417).abs() < 1e-4, "{s}");
    assert!((s["stick_time"].as_f64().unwrap() - 0.008843).abs() < 1e-5, "{s}");
    let vmax = s["v_max"].as_f64().unwrap();
    assert!(vmax > 2.7e-3 && vmax < 2.9e-3, "{s}");
    assert_eq!(v["parameters"]["contact"], "exact");
}

/// Phase 2 (cutting from t1 = 0.2 s, the default end time 0.5 s): the stick–slip
/// dies out (last stick near 0.28 s), so the summary has null fields; the restart at
/// t1 is a "mode" event from a mode to itself.
#[test]
fn grinder_phase_2_stick_slip_dies_out() {
    let v = grinder_json(&["--set", "friction=falling", "--set", "phase=2"]);
    let ev = check_events(&v);
    let restart: Vec<_> = ev.iter().filter(|e| e.2 == e.3).collect();
    assert_eq!(restart.len(), 1, "{ev:?}");
    assert!((restart[0].0 - 0.2).abs() < 1e-12 && restart[0].1 == "mode", "{restart:?}");
    let last_stick = ev.iter().rev().find(|e| e.1 == "stick").unwrap().0;
    assert!(last_stick > 0.2 && last_stick < 0.35, "{ev:?}");
    for f in ["period", "stick_time", "v_max"] {
        assert!(v["summary"][f].is_null(), "{f}: {}", v["summary"]);
    }
    assert_eq!(v["t_end"], 0.5);
    let v1 = v["final_state"][1].as_f64().unwrap();
    assert!(v1 > 0.95e-3 && v1 < 1e-3, "v1 = {v1}");
}

/// The default law (the paper's memory law) reports its held and plateau modes as
/// "mode" events; `contact=smooth` has no contact events at all.
#[test]
fn grinder_memory_law_modes_and_smooth_variant() {
    // The memory law of eq. 4 (not the default: docs/model.md 1.4): one slip, the held
    // branch, then steady sliding (docs/model.md 1.12).
    let v = grinder_json(&["--set", "friction=paper"]);
    let ev = check_events(&v);
    assert_eq!((ev[0].2.as_str(), ev[0].3.as_str()), ("stick", "slip+"));
    assert_eq!((ev[1].1.as_str(), ev[1].3.as_str()), ("mode", "slip+held"));
    assert!(ev.len() <= 3, "{ev:?}");
    assert!(v["summary"]["period"].is_null());
    let v = grinder_json(&["--set", "contact=smooth"]);
    assert!(v["events"].as_array().unwrap().is_empty());
    assert_eq!(v["parameters"]["contact"], "smooth");
    assert_bad_input(&["simulate", "--model", "grinder", "--method", "rodas5p", "--set", "contact=sticky"]);
}

// ---- Issue 11: panics, aborts, lost output. Each of these failed on the main
// of 2026-12-17 (the status or the effect named in its comment).

/// A scratch directory's entries (names only).
fn entries(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn parameters_that_panicked_or_overflowed_are_refused_up_front() {
    let g = |extra: &[&str]| {
        let mut a = vec!["simulate", "--model", "grinder", "--method", "rodas5p", "--set", "phase=2", "--t-end", "0.3"];
        a.extend_from_slice(extra);
        assert_bad_input(&a)
    };
    // Was a panic in phase2.rs ("min > max, or either was NaN"), exit 101.
    assert!(g(&["--set", "cut_gamma=-100"]).contains("cut_gamma"));
    assert!(g(&["--set", "cut_gamma=-10"]).contains("cut_gamma"));
    // Were reported as solver failures (exit 1, non-finite state at t = 0.2).
    assert!(g(&["--set", "cut_gamma=1000"]).contains("cut_gamma"));
    // Each in range, but K_c = 1146.7 N * (1e9)^3 / 8000 overflows the force bound.
    assert!(g(&["--set", "cut_c=1e9", "--set", "cut_gamma=3"]).contains("K_c"));
    // Was exit 1, "non-finite state or right-hand side at t = 0".
    let l = assert_bad_input(&["simulate", "--model", "rober", "--method", "rodas5p", "--set", "k2=1e300"]);
    assert!(l.contains("k2") && l.contains("1e13"), "{l}");
}

#[test]
fn every_given_value_is_checked_even_when_overridden() {
    // Ran with f0 = 1300 and exit 0: the invalid first value was never read.
    let l = assert_bad_input(&[
        "simulate", "--model", "grinder", "--method", "rodas5p", "--t-end", "0.01", "--set", "f0=abc", "--set",
        "f0=1300",
    ]);
    assert!(l.contains("f0") && l.contains("abc"), "{l}");
    // A key the chosen law does not read is still checked (belt: delta with coulomb).
    let l = assert_bad_input(&["simulate", "--model", "belt", "--method", "rodas5p", "--set", "delta=-1"]);
    assert!(l.contains("delta"), "{l}");
}

#[test]
fn values_are_trimmed_the_same_for_every_option() {
    // `--set f0= 1200 ` was trimmed but `--rtol " 1e-6"` was refused.
    let o = run(&[
        "simulate",
        "--model",
        " hires ",
        "--method",
        "rodas5p ",
        "--rtol",
        " 1e-6 ",
        "--atol",
        "1e-8 ",
        "--samples",
        " 11",
        "--t-end",
        " 1 ",
        "--set",
        " t_end = 2 ",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["rtol"].as_f64(), Some(1e-6));
    assert_eq!(v["t_end"].as_f64(), Some(1.0));
}

#[test]
fn tolerances_that_cannot_work_are_refused_with_the_reason() {
    // Was exit 1, "non-finite state or right-hand side at t = 0": the grinder
    // starts at rest, and atol = 0 makes the weight of a zero component infinite.
    let l = assert_bad_input(&["simulate", "--model", "grinder", "--method", "rodas5p", "--atol", "0"]);
    assert!(l.contains("atol") && l.contains("component 0"), "{l}");
    // ROBER's y1 starts at 1: atol = 0 is fine there for y1 but not for y2 = 0.
    let l = assert_bad_input(&["simulate", "--model", "rober", "--method", "rodas5p", "--atol", "0"]);
    assert!(l.contains("component 1"), "{l}");
    // `--rtol 5` gave negative concentrations with exit 0; `--rtol 1e3` a solver failure.
    for r in ["5", "1e3", "1", "0.2"] {
        let l = assert_bad_input(&["simulate", "--model", "rober", "--method", "rodas5p", "--rtol", r]);
        assert!(l.contains("rtol") && l.contains("0.1"), "{l}");
    }
    assert!(run(&["simulate", "--model", "rober", "--method", "rodas5p", "--rtol", "0.1"]).status.success());
}

#[test]
fn sizes_have_upper_bounds() {
    // Aborted on allocation (exit 134), also without --csv.
    for n in ["1000000000", "9223372036854775807", "1000001"] {
        let l = assert_bad_input(&["simulate", "--model", "hires", "--method", "rodas5p", "--samples", n]);
        assert!(l.contains("samples"), "{l}");
    }
    let dir = scratch("sizes");
    let out = dir.join("wp");
    // Panicked on a capacity overflow (exit 101) after creating the directory.
    let l = assert_bad_input(&[
        "work-precision",
        "--model",
        "hires",
        "--methods",
        "rodas5p",
        "--repeats",
        "9223372036854775807",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(l.contains("repeats"), "{l}");
    let l = assert_bad_input(&["critical-velocity", "--out", out.to_str().unwrap(), "--v0", "1e-3:2e-3:100000"]);
    assert!(l.contains("10000"), "{l}");
    // figures samples every 1e-4 s: t_end = 1e6 s would be 1e10 samples.
    let l = assert_bad_input(&["figures", "--out", out.to_str().unwrap(), "--set", "t_end=1e6"]);
    assert!(l.contains("samples"), "{l}");
    assert!(!out.exists(), "nothing is created for refused input");
}

#[test]
fn critical_velocity_memory_does_not_scale_with_one_over_v0() {
    // `--v0 1e-9:2e-9:2` runs for TRAVEL / v0 = 6e5 s; sampled every 1e-4 s over
    // the whole run that was 6e9 samples and an abort allocating 48 GB. Under a
    // 2 GB address-space limit it must now succeed.
    let dir = scratch("v0tiny");
    let out = dir.join("cv");
    let script = format!(
        "ulimit -v 2000000; exec '{}' critical-velocity --out '{}' --v0 1e-9:2e-9:2 --no-timing",
        env!("CARGO_BIN_EXE_paper-repro"),
        out.display()
    );
    let o = Command::new("sh").arg("-c").arg(&script).output().unwrap();
    assert!(o.status.success(), "{:?}: {}", o.status, stderr(&o));
    let csv = std::fs::read_to_string(out.join("critical_velocity.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4, "{csv}");
}

#[test]
fn output_errors_exit_one_and_a_closed_pipe_ends_quietly() {
    let full = || std::process::Stdio::from(std::fs::File::create("/dev/full").unwrap());
    // Both panicked with "failed printing to stdout" (exit 101).
    for args in [&["list"][..], &["simulate", "--model", "hires", "--method", "rodas5p", "--json"], &["--help"]] {
        let o = bin().args(args).stdout(full()).output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("error: cannot write to standard output"), "{err}");
    }
    // A pipe whose reader has gone (`paper-repro list | head -c1`): the reader
    // here is a process that exits without reading; the binary then writes into
    // a pipe without readers and must end with status 0 and nothing on stderr.
    let mut reader = Command::new("sh").arg("-c").arg("exit 0").stdin(std::process::Stdio::piped()).spawn().unwrap();
    let pipe = reader.stdin.take().unwrap();
    reader.wait().unwrap();
    let o = bin().arg("list").stdout(std::process::Stdio::from(pipe)).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
}

#[cfg(unix)]
#[test]
fn non_utf8_output_paths_work_and_refused_input_leaves_no_directory() {
    use std::ffi::OsStr;
    use std::os::unix::ffi::OsStrExt;
    let dir = scratch("nonutf8");
    let out = dir.join(OsStr::from_bytes(b"fig\xff\xfe"));
    // Panicked in runner::command_line (exit 101) and left an empty directory.
    let o = bin().arg("figures").arg("--out").arg(&out).args(["--set", "t_end=0.01", "--no-timing"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest: Value = serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let cmd = manifest["command"].as_str().unwrap();
    assert!(cmd.contains(r"$'") && cmd.contains(r"fig\xff\xfe'"), "{cmd}");
    // Refused input creates no directory (a failure after the directory was made
    // removes it again: the unit tests of staging.rs).
    let nested = dir.join(OsStr::from_bytes(b"a\xff")).join("b");
    let o = bin().arg("critical-velocity").arg("--out").arg(&nested).args(["--method", "nosuch"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = bin()
        .arg("work-precision")
        .arg("--out")
        .arg(&nested)
        .args(["--model", "hires", "--methods", "rodas5p", "--rtols", "1e-3", "--set", "t_end=-1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(entries(&dir), vec![out.file_name().unwrap().to_string_lossy().into_owned()]);
}

#[cfg(unix)]
#[test]
fn csv_is_replaced_atomically_and_a_failed_write_keeps_the_old_file() {
    let dir = scratch("atomic");
    let file = dir.join("out.csv");
    let sim = |extra: &[&str]| {
        let mut a = vec!["simulate", "--model", "hires", "--method", "rodas5p", "--csv", file.to_str().unwrap()];
        a.extend_from_slice(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let o = bin().args(sim(&["--samples", "3"])).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let good = std::fs::read(&file).unwrap();
    assert_eq!(String::from_utf8_lossy(&good).lines().count(), 4);
    // A file-size limit of 16 KiB (`ulimit -f 16`) and 100000 rows of 9 columns
    // (some 2 MB): the write in place left a truncated file and the process died
    // of SIGXFSZ. Now the run fails with exit 1 and the good file is kept.
    let o = Command::new("sh")
        .arg("-c")
        .arg("ulimit -f 16; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_paper-repro"))
        .args(sim(&["--samples", "100000"]))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{:?} {err}", o.status);
    assert!(err.starts_with("error: cannot write") && err.contains("ulimit"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), good, "the old file is intact");
    assert_eq!(entries(&dir), vec!["out.csv"], "no temporary file is left");
    // A failed run (step limit) leaves the old file as it was, too.
    let o = bin().args(sim(&["--max-steps", "3"])).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read(&file).unwrap(), good);
    assert_eq!(entries(&dir), vec!["out.csv"]);
    // A symbolic link is written through (the link stays a link); a device is
    // written in place (/dev/null), never replaced; /dev/full reports the error.
    std::os::unix::fs::symlink("out.csv", dir.join("link.csv")).unwrap();
    let o = bin()
        .args(["simulate", "--model", "hires", "--method", "rodas5p", "--samples", "5", "--csv"])
        .arg(dir.join("link.csv"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(dir.join("link.csv")).unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read_to_string(&file).unwrap().lines().count(), 6);
    let o = bin().args(["simulate", "--model", "hires", "--method", "rodas5p", "--csv", "/dev/null"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let l = assert_error(&["simulate", "--model", "hires", "--method", "rodas5p", "--csv", "/dev/full"], 1);
    assert!(l.contains("/dev/full"), "{l}");
}

#[test]
fn stale_staging_directories_of_dead_runs_are_removed() {
    // An aborted run (a signal, an allocation abort) cannot clean up after itself:
    // the next run into the same directory removes what it left, and only that.
    let dir = scratch("stale");
    // pid_max on Linux is at most 2^22: no process 4999999 exists.
    let stale = dir.join(".paper-repro-staging-4999999-12345");
    std::fs::create_dir(&stale).unwrap();
    std::fs::write(stale.join("fig5.png"), b"partial").unwrap();
    std::fs::create_dir(dir.join(".paper-repro-staging-not-a-pid")).unwrap();
    let o = run(&["simulate", "--model", "hires", "--method", "rodas5p", "--csv", dir.join("x.csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    if std::path::Path::new("/proc/self/stat").exists() {
        assert_eq!(entries(&dir), vec![".paper-repro-staging-not-a-pid", "x.csv"]);
    }
}

/// `periodic-orbit --json` on the undamped Coulomb belt: the orbit's period and
/// stick time are the closed form of docs/model.md (`coulomb_cycle` at the
/// defaults m 1, k 100, fs 2, fk 1, vdr 0.05: stick 2 (fs - fk)/(k vdr) = 0.4 s,
/// slip (2π - 2φ)/ω with φ = atan(ω (fs - fk)/(k vdr))), the multipliers 1 and 0.
#[test]
fn periodic_orbit_json_on_the_coulomb_belt() {
    let o = run(&["periodic-orbit", "--model", "belt", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let w = 10.0f64;
    let slip = (2.0 * std::f64::consts::PI - 2.0 * (w * 1.0 / (100.0 * 0.05)).atan()) / w;
    let orbit = &v["orbit"];
    assert!((orbit["period"].as_f64().unwrap() / (slip + 0.4) - 1.0).abs() < 1e-9, "{orbit}");
    assert!((orbit["stick_time"].as_f64().unwrap() - 0.4).abs() < 1e-9);
    assert_eq!(orbit["state"].as_array().unwrap().len(), 2);
    for key in ["v_min", "v_max"] {
        assert!(orbit[key].is_f64(), "{key}");
    }
    let m = v["multipliers"].as_array().unwrap();
    assert_eq!(m.len(), 2);
    assert!((m[0][0].as_f64().unwrap() - 1.0).abs() < 1e-9 && m[1][0].as_f64().unwrap().abs() < 1e-12);
    assert!(!v["newton"].as_array().unwrap().is_empty());
}

/// Bad input to the orbit commands and `--y0`: exit 2 with one line; no orbit
/// (steady sliding attracts, the section is never reached): exit 1.
#[test]
fn orbit_commands_refuse_bad_input() {
    for args in [
        &["periodic-orbit", "--model", "grinder", "--set", "phase=2"][..],
        &["periodic-orbit", "--model", "grinder", "--set", "friction=paper"],
        &["periodic-orbit", "--model", "hires"],
        &["periodic-orbit", "--model", "belt", "--rtol", "0.5"],
        &["periodic-orbit", "--model", "belt", "--guess", "1"],
        &["periodic-orbit", "--model", "belt", "--max-iterations", "0"],
        &["bifurcation", "--param", "v0", "--from", "1e-3", "--to", "1e-3", "--out", "x"],
        &["bifurcation", "--param", "nope", "--from", "1e-3", "--to", "2e-3", "--out", "x"],
        &["bifurcation", "--param", "v0", "--from", "1e-3", "--to", "2", "--out", "x"],
        &["bifurcation", "--param", "v0", "--from", "1e-3", "--to", "2e-3", "--set", "v0=1", "--out", "x"],
        &["bifurcation", "--param", "v0", "--from", "1e-3", "--to", "2e-3", "--set", "phase=2", "--out", "x"],
        &["simulate", "--model", "belt", "--method", "rodas5p", "--y0", "1"],
        &["simulate", "--model", "belt", "--method", "rodas5p", "--y0", "1,nan"],
        &["simulate", "--model", "rober-dae", "--method", "rodas5p", "--y0", "1,0,0.5"],
        // The held ramp: a DAE formulation, an unknown shape, a level out of range.
        &["periodic-orbit", "--model", "grinder", "--set", "phase=2", "--set", "ramp=hold", "--set", "t1=0"],
        &["periodic-orbit", "--model", "grinder", "--set", "ramp=flat"],
        &["periodic-orbit", "--model", "grinder", "--set", "ramp=hold", "--set", "ramp_level=0"],
        // Solver settings of the flows.
        &["periodic-orbit", "--model", "belt", "--atol", "0"],
        &["periodic-orbit", "--model", "belt", "--h-max", "-1"],
        &["periodic-orbit", "--model", "belt", "--solver", "nope=1"],
        &["bifurcation", "--param", "c", "--model", "belt", "--from", "0", "--to", "1", "--atol", "-1", "--out", "x"],
        &[
            "orbit-map",
            "--param",
            "v0",
            "--from",
            "1e-3",
            "--to",
            "2e-3",
            "--over",
            "f0",
            "--values",
            "900:1000:2",
            "--solver",
            "max_steps=0",
            "--out",
            "x",
        ],
    ] {
        assert_error(args, 2);
    }
    assert!(!std::path::Path::new("x").exists(), "bad input must not create the output directory");
    // A start on the edge of the parameter's range, where the parameter
    // derivative's shifted model (c1 < 0) does not exist: exit 2, saying so.
    let edge = ["bifurcation", "--param", "c1", "--from", "0", "--to", "1e5", "--out", "x"];
    assert_error(&edge, 2);
    assert!(stderr(&run(&edge)).contains("inside its range"));
    assert!(!std::path::Path::new("x").exists());
    assert_error(&["periodic-orbit", "--model", "grinder", "--set", "v0=3e-3"], 1);
    // The settings reach the flows: too few steps allowed fails the flow (exit 1);
    // an h_max that only costs steps gives the same orbit.
    assert_error(&["periodic-orbit", "--model", "belt", "--solver", "max_steps=20"], 1);
    let orbit = |extra: &[&str]| -> Value {
        let o = run(&[&["periodic-orbit", "--model", "belt", "--json"][..], extra].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_str(&stdout(&o)).unwrap()
    };
    let (plain, capped) = (orbit(&[]), orbit(&["--h-max", "1e-3", "--atol", "1e-12"]));
    assert_eq!(capped["atol"], 1e-12);
    assert_eq!(capped["solver"], serde_json::json!([["h_max", "0.001"]]));
    assert!(plain["atol"].is_null());
    let period = |v: &Value| v["orbit"]["period"].as_f64().unwrap();
    assert!((period(&plain) / period(&capped) - 1.0).abs() < 1e-9);
}

/// `simulate --y0` starts from the given state: the Coulomb belt started on its
/// orbit's section state (from `periodic-orbit`) is back there after one period.
#[test]
fn simulate_from_an_orbit_state_returns_to_it() {
    let o = run(&["periodic-orbit", "--model", "belt", "--json"]);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let z: Vec<f64> = v["orbit"]["state"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let period = v["orbit"]["period"].as_f64().unwrap();
    let y0 = format!("{},{}", z[0], z[1]);
    let t_end = format!("{period}");
    let o = run(&[
        "simulate", "--model", "belt", "--method", "rodas5p", "--rtol", "1e-10", "--y0", &y0, "--t-end", &t_end,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let y: Vec<f64> = s["final_state"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    // Position to 1e-8 m (amplitude 0.011 m); the velocity is at the section level 0.
    assert!((y[0] - z[0]).abs() < 1e-8 && (y[1] - z[1]).abs() < 1e-7, "{y:?} vs {z:?}");
}

/// The arguments of `command` (`bifurcation` or `orbit-map`) continuing the damped
/// belt with the falling law in its damping `c` over `[from, to]` (at most 12
/// points, no timing), then `extra`.
fn belt_in_c<'a>(command: &'a str, from: &'a str, to: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a =
        vec![command, "--model", "belt", "--set", "friction=falling", "--param", "c", "--from", from, "--to", to];
    a.extend_from_slice(&["--max-points", "12", "--no-timing"]);
    a.extend_from_slice(extra);
    a
}

/// `bifurcation` on the damped belt with the falling law in its damping `c`
/// (steady sliding loses stability where `c` equals the friction slope
/// `fs δ / (1 + δ vdr)^2 = 2·3/1.15^2 = 4.537 N s/m`, the Hopf point): writes the
/// four files, branch.csv with the contract's columns, summary.json with the
/// located points, and the Hopf value.
#[test]
fn bifurcation_writes_branch_summary_and_diagram() {
    let dir = scratch("bifurcation");
    let out = dir.join("out");
    let o = run(&belt_in_c("bifurcation", "0.5", "6", &["--out", out.to_str().unwrap()]));
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["branch.csv", "summary.json", "bifurcation.png", "bifurcation.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("branch.csv")).unwrap();
    assert!(csv.starts_with("param,period,amplitude,v_min,v_max,stick_time,stable,multiplier_max,point_type"), "{csv}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in ["hopf", "grazing", "fold", "complete", "branches", "model", "param", "rtol", "parameters"] {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    let hopf = s["hopf"].as_f64().expect("a Hopf point in [0.5, 6]");
    let slope = 2.0 * 3.0 / (1.15f64 * 1.15);
    assert!((hopf / slope - 1.0).abs() < 1e-10, "{hopf} vs {slope}");
    assert!(s["wall_s"].is_null());
    // The summary line says whether a branch stopped short, as summary.json does.
    let partial = s["branches"].as_array().unwrap().iter().any(|b| b["complete"] == false);
    assert_eq!(stdout(&o).contains("bifurcation: partial: a branch"), partial, "{}", stdout(&o));
}

/// A value without a Hopf point in the interval gets a row that says so. Belt
/// (fs 2, vdr 0.05): the Hopf value of `c` is `fs δ / (1 + δ vdr)^2`, 3.64 at
/// δ = 2 (outside [4.5, 6]) and 4.54 at δ = 3 (inside).
#[test]
fn orbit_map_says_where_there_is_no_hopf_point() {
    let dir = scratch("orbit-map-no-hopf");
    let out = dir.join("map");
    let extra = ["--over", "delta", "--values", "2:3:2", "--out", out.to_str().unwrap()];
    let o = run(&belt_in_c("orbit-map", "4.5", "6", &extra));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("map.csv")).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(rows[0].contains("no Hopf point of steady sliding for c in [4.5, 6]"), "{text}");
    let hopf: f64 = rows[1].split(',').nth(2).unwrap().parse().unwrap();
    assert!((hopf / (6.0 / 1.15f64.powi(2)) - 1.0).abs() < 1e-10, "{text}");
    assert!(!rows[1].contains("no Hopf"), "{text}");
}

/// `orbit-map` sharded over two jobs and merged equals the unsharded map byte
/// for byte; the Hopf column is the belt's closed form `fs δ / (1 + δ vdr)^2`
/// (fs 2, vdr 0.05) at each δ; shards of different maps, or a missing shard, are
/// refused.
#[test]
fn orbit_map_shards_merge_to_the_unsharded_map() {
    let dir = scratch("orbit-map");
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let base = belt_in_c("orbit-map", "0.5", "6", &["--over", "delta", "--values", "2:4:3"]);
    let with = |extra: &[&str]| {
        let mut a = base.clone();
        a.extend_from_slice(extra);
        let o = run(&a);
        assert!(o.status.success(), "{a:?}: {}", stderr(&o));
    };
    let (all, s1, s2, merged) = (p("all"), p("s1"), p("s2"), p("merged"));
    with(&["--out", &all]);
    with(&["--shard", "1/2", "--out", &s1]);
    with(&["--shard", "2/2", "--out", &s2]);
    let o = run(&["merge", "--out", &merged, &s1, &s2]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a = std::fs::read(dir.join("all/map.csv")).unwrap();
    assert_eq!(a, std::fs::read(dir.join("merged/map.csv")).unwrap());
    let text = String::from_utf8(a).unwrap();
    for (k, line) in text.lines().skip(1).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let delta = 2.0 + k as f64;
        let closed = 2.0 * delta / (1.0 + 0.05 * delta).powi(2);
        let hopf: f64 = f[2].parse().unwrap();
        assert!((hopf / closed - 1.0).abs() < 1e-10, "{line}");
    }
    assert_error(&["merge", "--out", &p("m2"), &s1], 2);
    let other = p("other");
    let o = run(&[
        "orbit-map",
        "--model",
        "belt",
        "--set",
        "friction=falling",
        "--param",
        "c",
        "--from",
        "0.5",
        "--to",
        "5",
        "--over",
        "delta",
        "--values",
        "2:4:3",
        "--max-points",
        "12",
        "--shard",
        "2/2",
        "--out",
        &other,
    ]);
    assert!(o.status.success());
    assert_error(&["merge", "--out", &p("m3"), &s1, &other], 2);
    assert_error(&[&base[..], &["--shard", "3/2", "--out", &p("x")]].concat(), 2);
}

/// `chain` writes its events, plots and manifest; the events are consistent with
/// the switches the manifest counts (every event has at least one block and a
/// switch, starts before it ends, and the events are in order of their start). Bad
/// sizes are refused before anything is written.
#[test]
fn chain_writes_events_plots_and_a_manifest() {
    let dir = scratch("chain");
    let o = run(&["chain", "--n", "8", "--t-end", "300", "--out", dir.to_str().unwrap(), "--no-timing"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["events.csv", "spacetime.png", "spacetime.svg", "sizes.png", "sizes.svg", "manifest.json"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let m: Value = serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!((m["model"].as_str(), m["parameters"]["n"].as_f64()), (Some("bk-chain"), Some(8.0)));
    assert!(m["wall_s"].is_null());
    let csv = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("event,start,end,blocks,first_block,last_block,moment"));
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap_or(f64::INFINITY)).collect()).collect();
    assert_eq!(rows.len() as u64, m["events"].as_u64().unwrap());
    assert!(rows.len() >= 5 && m["switches"].as_u64().unwrap() >= rows.len() as u64, "{m}");
    for w in rows.windows(2) {
        assert!(w[0][1] <= w[0][2] && w[0][1] <= w[1][1], "{w:?}");
    }
    assert!(rows.iter().all(|r| r[3] >= 1.0 && r[3] <= 8.0 && r[4] <= r[5]));
    let _ = std::fs::remove_dir_all(&dir);
    for bad in [
        &["--n", "0"][..],
        &["--n", "100001"],
        &["--set", "sigma=1"],
        &["--set", "seed=1.5"],
        &["--t-end", "-1"],
        &["--set", "contact=smooth"],
    ] {
        let out = scratch("chain-bad").join("out");
        let mut args = vec!["chain", "--out", out.to_str().unwrap()];
        args.extend_from_slice(bad);
        assert_error(&args, 2);
        assert!(!out.exists(), "{bad:?}: nothing written");
    }
}

/// `simulate --model bk-chain` reports which block each event belongs to and the
/// chain's energy account, which closes (the work in equals the stored change plus
/// the dissipated energy to 1e-8 of the work at rtol 1e-8).
#[test]
fn simulate_bk_chain_names_the_contact_of_every_event() {
    let o =
        run(&["simulate", "--model", "bk-chain", "--method", "rodas5p", "--rtol", "1e-8", "--json", "--set", "n=6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let ev = v["events"].as_array().unwrap();
    assert!(ev.len() >= 6);
    let contacts: std::collections::BTreeSet<u64> = ev.iter().map(|e| e["contact"].as_u64().unwrap()).collect();
    assert!(contacts.len() >= 3 && contacts.iter().all(|&c| c < 6), "{contacts:?}");
    let e = &v["energy"];
    let work = e["work_in"].as_f64().unwrap();
    assert!(e["residual"].as_f64().unwrap().abs() <= 1e-8 * work.abs(), "{e}");
}

/// A large model sampled densely is refused before the run (it would run out of
/// memory part way): 200 000 unknowns times 100 000 samples.
#[test]
fn too_many_sampled_values_are_refused() {
    let err = assert_error(
        &["simulate", "--model", "bk-chain", "--method", "rodas5p", "--set", "n=100000", "--samples", "100000"],
        2,
    );
    assert!(err.contains("samples"), "{err}");
}

/// A declared band forced into dense storage beyond the dense limit (BRUSS with 6000
/// unknowns) is refused up front with the setting that would take it, for our methods
/// and for a diffsol adapter on its dense default backend; with the declared band it runs.
#[test]
fn forced_dense_storage_of_a_large_banded_problem_names_the_way_out() {
    let base = ["simulate", "--model", "bruss", "--set", "n=3000", "--t-end", "1e-3"];
    let with = |extra: &[&'static str]| -> Vec<&str> { base.iter().copied().chain(extra.iter().copied()).collect() };
    let err = assert_error(&with(&["--method", "rodas5p", "--solver", "linear_solver=dense"]), 2);
    assert!(err.contains("linear_solver=auto takes it") && !err.contains("declare a"), "{err}");
    let err = assert_error(&with(&["--method", "diffsol-bdf"]), 2);
    assert!(err.contains("diffsol.backend=faer-sparse takes it"), "{err}");
    let o = run(&with(&["--method", "rodas5p", "--samples", "2"]));
    assert!(o.status.success(), "{}", stderr(&o));
}
