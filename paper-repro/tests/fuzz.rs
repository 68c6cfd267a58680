//! Fuzz test of the `paper-repro` binary (issue 11, "Done means"): thousands of
//! generated argument vectors (names, numbers, sizes, paths, arguments that are
//! not UTF-8) from a seeded xorshift generator, each run against the built binary
//! in a fresh scratch directory. For every run it asserts the CLI contract of
//! DESIGN section 6:
//! - the process never dies on a signal and never exits 101 (a panic): the
//!   status is 0, 1 or 2;
//! - every non-zero exit prints exactly one line starting with `error:` on stderr;
//! - a failed run leaves the scratch directory exactly as it was (no new file,
//!   no changed file, no empty directory), and no run leaves a
//!   `.paper-repro-staging-*` directory behind.
//!
//! The vectors are built around cheap valid commands (short end times, small
//! sample counts, a step limit, tiny sweeps) and then mutated, so most are
//! invalid and the valid ones take milliseconds; the values a mutation draws for
//! a size or a time are either cheap or out of range. The seed and the number of
//! cases can be changed with `PAPER_REPRO_FUZZ_SEED` and `PAPER_REPRO_FUZZ_CASES`
//! for longer runs.

#![cfg(unix)]

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Cases run by default.
const CASES: usize = 1500;
/// Default seed.
const SEED: u64 = 0x0005_eed1_1c11;
/// A run taking longer than this is a finding (the vectors are built to be cheap).
const TIMEOUT: Duration = Duration::from_secs(60);

/// xorshift64* (Vigna 2016): a small, seeded, deterministic generator.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }

    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }

    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Names, keys and methods as the binary lists them.
struct Catalog {
    models: Vec<String>,
    methods: Vec<String>,
    /// Per model: every key with its default value (as text).
    keys: BTreeMap<String, Vec<(String, String)>>,
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_paper-repro"))
}

fn catalog() -> Catalog {
    let o = bin().args(["list", "--json"]).output().expect("run paper-repro list --json");
    assert!(o.status.success(), "list --json failed");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("list --json is JSON");
    let names = |what: &str| -> Vec<String> {
        v[what].as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap().to_string()).collect()
    };
    let keys = v["models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let ks = m["parameters"].as_array().unwrap().iter().map(|p| {
                let d = &p["default"];
                let d = d.as_str().map_or_else(|| d.to_string(), str::to_string);
                (p["key"].as_str().unwrap().to_string(), d)
            });
            (m["name"].as_str().unwrap().to_string(), ks.collect())
        })
        .collect();
    Catalog { models: names("models"), methods: names("methods"), keys }
}

/// Hostile or edge-case numbers (as text).
const NUMBERS: &[&str] = &[
    "0", "-0", "1", "-1", "2", "0.5", "1e-3", "1e-6", "1e-12", "1e-15", "1e-16", "1e-300", "1e-320", "1e300", "1e308",
    "1e309", "1e400", "-1e300", "nan", "NaN", "-nan", "inf", "-inf", "infinity", "", " ", "1e", "e3", "0x1", "1_000",
    "3.", ".5", "+7", " 1e-6 ", "1e-6x", "12OO", "--1", "5", "1e3", "100", "-100", "1000", "0.1", "0.100001", "10",
];

/// Sizes (as text): cheap valid ones and out-of-range ones, never a valid huge one.
const SIZES: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "5",
    "11",
    "-1",
    "-4",
    "101",
    "1000001",
    "1000000000",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775808",
    "18446744073709551616",
    "1e3",
    "2.5",
    "0x10",
    " 7 ",
    "",
];

/// End times (as text) that are cheap under the step limit, or invalid.
const T_ENDS: &[&str] =
    &["1e-3", "0.01", "0.01", "0.05", "0.05", "1", "1", "0", "-5", "nan", "inf", "1e300", "1e-300", "x", " 0.01 ", ""];

/// Settings values beside numbers: choices and garbage.
const WORDS: &[&str] = &[
    "paper",
    "falling",
    "coulomb",
    "stribeck",
    "dae",
    "regularized",
    "rigid",
    "exact",
    "smooth",
    "1",
    "2",
    "3",
    "",
    "Paper",
    " 2 ",
    "x=y",
    "=",
];

/// `FROM:TO:N` sweeps: tiny valid ones and malformed or oversized ones.
const SWEEPS: &[&str] = &[
    "1e-3:2e-3:2",
    "5e-4:1e-3:3",
    " 1e-3 : 3e-3 : 2 ",
    "1e-3:2e-3",
    "2e-3:1e-3:2",
    "0:1e-3:2",
    "1e-3:2e-3:1",
    "1e-3:2e-3:100000",
    "1e-3:2e-3:99999999999999999999",
    "1e-300:1e-299:2",
    "nan:1:2",
    "1e-3:inf:2",
    "a:b:c",
    "",
    ":::",
    "1e-3:2e-3:2:4",
];

/// Methods that finish the cheap study runs quickly (implicit ones).
const STUDY_METHODS: &[&str] = &["rodas5p", "rodas4", "ros3p", "radau5", "bdf"];
/// Models with a published reference (no tight reference run needed).
const STUDY_MODELS: &[&str] = &["hires", "vdpol", "orego", "prothero-robinson", "rober"];

/// Fixtures of every scratch directory.
const KEEP: &str = "keep.csv";
const KEEP_TEXT: &[u8] = b"t,y\n0,1\n";

fn fixtures(dir: &Path) {
    std::fs::create_dir_all(dir.join("dir")).unwrap();
    std::fs::write(dir.join(KEEP), KEEP_TEXT).unwrap();
    std::fs::write(dir.join("dir").join("old.txt"), b"old").unwrap();
    std::os::unix::fs::symlink(KEEP, dir.join("link.csv")).unwrap();
    std::os::unix::fs::symlink("nowhere/x", dir.join("dangling.csv")).unwrap();
}

/// Everything under `dir`: relative path, and the bytes of files (link targets
/// for symbolic links, `None` for directories).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            let t = e.file_type().unwrap();
            if t.is_symlink() {
                out.insert(rel, Some(std::fs::read_link(&p).unwrap().into_os_string().into_vec()));
            } else if t.is_dir() {
                out.insert(rel, None);
                stack.push(p);
            } else {
                out.insert(rel, Some(std::fs::read(&p).unwrap()));
            }
        }
    }
    out
}

/// An argument that is not UTF-8 (never containing NUL, which no argv can).
fn non_utf8(rng: &mut Rng) -> OsString {
    let mut b: Vec<u8> = match rng.below(3) {
        0 => b"out-".to_vec(),
        1 => b"f0=".to_vec(),
        _ => Vec::new(),
    };
    b.push(*rng.pick(&[0xff, 0xfe, 0xc3, 0x80, 0xed]));
    for _ in 0..rng.below(4) {
        b.push(1 + (rng.next() % 255) as u8);
    }
    OsString::from_vec(b)
}

/// A random finite or huge number, as text.
fn random_number(rng: &mut Rng) -> String {
    let m = (rng.next() % 10_000) as f64 / 1000.0;
    let e = rng.below(700) as i32 - 350;
    let sign = if rng.chance(0.2) { "-" } else { "" };
    format!("{sign}{m}e{e}")
}

fn number(rng: &mut Rng) -> String {
    if rng.chance(0.3) {
        random_number(rng)
    } else {
        (*rng.pick(NUMBERS)).to_string()
    }
}

/// A path for `--csv` (relative to the scratch directory unless absolute).
fn csv_path(rng: &mut Rng, scratch: &Path) -> OsString {
    match rng.below(12) {
        0 | 1 => "out.csv".into(),
        2 => KEEP.into(),
        3 => "link.csv".into(),
        4 => "dangling.csv".into(),
        5 => "missing/dir/x.csv".into(),
        6 => "dir".into(),
        7 => "/dev/full".into(),
        8 => "".into(),
        9 => "new/".into(),
        10 => scratch.join("abs.csv").into_os_string(),
        _ => {
            let mut b = b"raw-".to_vec();
            b.extend_from_slice(&[0xff, 0xfe]);
            b.extend_from_slice(b".csv");
            OsString::from_vec(b)
        }
    }
}

/// A path for `--out`.
fn out_path(rng: &mut Rng) -> OsString {
    match rng.below(9) {
        0..=2 => "study".into(),
        3 => "a/b/c".into(),
        4 => "dir".into(),
        5 => KEEP.into(),
        6 => "/dev/full".into(),
        7 => "".into(),
        _ => OsString::from_vec(b"st\xffudy".to_vec()),
    }
}

/// One argument, and whether mutations may touch it.
struct Arg(OsString, bool);

fn free(a: impl Into<OsString>) -> Arg {
    Arg(a.into(), true)
}

fn pinned(a: impl Into<OsString>) -> Arg {
    Arg(a.into(), false)
}

fn setting(rng: &mut Rng, cat: &Catalog, model: &str) -> String {
    let keys = cat.keys.get(model).cloned().unwrap_or_default();
    if !keys.is_empty() && rng.chance(0.5) {
        // A valid setting: a key at its default value.
        let (k, d) = rng.pick(&keys);
        return format!("{k}={d}");
    }
    let key = if !keys.is_empty() && rng.chance(0.8) {
        rng.pick(&keys).0.clone()
    } else {
        (*rng.pick(&["", " ", "nosuch", "f0 ", "phase", "t_end", "k2", "cut_gamma"])).to_string()
    };
    let value = if rng.chance(0.6) { number(rng) } else { (*rng.pick(WORDS)).to_string() };
    if rng.chance(0.05) {
        key
    } else {
        format!("{key}={value}")
    }
}

fn simulate(rng: &mut Rng, cat: &Catalog, scratch: &Path) -> Vec<Arg> {
    let model = if rng.chance(0.95) { rng.pick(&cat.models).clone() } else { number(rng) };
    let method = if rng.chance(0.95) { rng.pick(&cat.methods).clone() } else { number(rng) };
    let mut a = vec![free("simulate"), free("--model"), free(model.as_str()), free("--method"), free(method)];
    let t_end = if rng.chance(0.8) { *rng.pick(&["1e-3", "0.01", "0.05", "1"]) } else { *rng.pick(T_ENDS) };
    a.extend([pinned("--t-end"), free(t_end)]);
    for _ in 0..rng.below(3) {
        a.extend([free("--set"), free(setting(rng, cat, &model))]);
    }
    for (flag, good) in [("--rtol", ["1e-3", "1e-6", "1e-8"]), ("--atol", ["1e-6", "1e-8", "1e-10"])] {
        if rng.chance(0.3) {
            let v = if rng.chance(0.7) { (*rng.pick(&good)).to_string() } else { number(rng) };
            a.extend([free(flag), free(v)]);
        }
    }
    if rng.chance(0.3) {
        let v = if rng.chance(0.7) { *rng.pick(&["2", "11", "101"]) } else { *rng.pick(SIZES) };
        a.extend([free("--samples"), free(v)]);
    }
    if rng.chance(0.5) {
        a.push(free("--json"));
    }
    if rng.chance(0.4) {
        a.extend([free("--csv"), free(csv_path(rng, scratch))]);
    }
    // Every run is bounded (a limit of 20 steps makes most runs fail: exit 1); a
    // second --max-steps (from a mutation) is a usage error.
    a.extend([pinned("--max-steps"), pinned(*rng.pick(&["3000", "3000", "20"]))]);
    a
}

fn figures(rng: &mut Rng, cat: &Catalog) -> Vec<Arg> {
    let mut a = vec![free("figures"), free("--out"), free(out_path(rng))];
    // Short runs: the user's t_end overrides both phases' own.
    a.extend([pinned("--set"), pinned("t_end=0.01")]);
    for _ in 0..rng.below(3) {
        a.extend([free("--set"), free(setting(rng, cat, "grinder"))]);
    }
    if rng.chance(0.3) {
        a.extend([free("--method"), free(*rng.pick(STUDY_METHODS))]);
    }
    for flag in ["--rtol", "--atol"] {
        if rng.chance(0.3) {
            a.extend([free(flag), free(number(rng))]);
        }
    }
    if rng.chance(0.5) {
        a.push(free("--no-timing"));
    }
    a
}

fn work_precision(rng: &mut Rng) -> Vec<Arg> {
    let mut a = vec![free("work-precision"), pinned("--model"), pinned(*rng.pick(STUDY_MODELS))];
    a.extend([free("--methods"), free(*rng.pick(STUDY_METHODS))]);
    let rtols: Vec<String> =
        (0..1 + rng.below(2)).map(|_| (*rng.pick(&["1e-3", "1e-4", "0.1", "5", "0", "x", ""])).to_string()).collect();
    a.extend([free("--rtols"), free(rtols.join(","))]);
    a.extend([free("--out"), free(out_path(rng))]);
    a.extend([free("--repeats"), free(*rng.pick(&["3", "3", "2", "101", "9223372036854775807", "-1", "x"]))]);
    a
}

fn critical_velocity(rng: &mut Rng, cat: &Catalog) -> Vec<Arg> {
    let mut a = vec![free("critical-velocity"), free("--out"), free(out_path(rng))];
    a.extend([pinned("--v0"), free(*rng.pick(SWEEPS))]);
    // Short runs: an idle part of 0.02 s and cutting from 0.02 s.
    a.extend([pinned("--set"), pinned("t_end=0.02"), pinned("--set"), pinned("t1=0.02")]);
    for _ in 0..rng.below(2) {
        let s = setting(rng, cat, "grinder");
        if !s.starts_with("t_end") && !s.starts_with("t1") {
            a.extend([free("--set"), free(s)]);
        }
    }
    if rng.chance(0.3) {
        a.extend([free("--method"), free(*rng.pick(STUDY_METHODS))]);
    }
    if rng.chance(0.3) {
        a.extend([free("--rtol"), free(number(rng))]);
    }
    a
}

fn other(rng: &mut Rng) -> Vec<Arg> {
    let mut a = vec![free(*rng.pick(&["list", "list", "--help", "--version", "", "nosuch", "simulate", "help", "-h"]))];
    if rng.chance(0.3) {
        a.push(free("--json"));
    }
    a
}

/// Mutates the free arguments of `a` in place.
fn mutate(rng: &mut Rng, a: &mut Vec<Arg>, cat: &Catalog) {
    let flags = [
        "--model",
        "--method",
        "--set",
        "--rtol",
        "--atol",
        "--t-end",
        "--samples",
        "--csv",
        "--json",
        "--out",
        "--frob",
        "-x",
        "--",
    ];
    for _ in 0..1 + rng.below(3) {
        let free_at: Vec<usize> = (0..a.len()).filter(|&i| a[i].1).collect();
        let at = if free_at.is_empty() { a.len() } else { free_at[rng.below(free_at.len())] };
        match rng.below(7) {
            0 if at < a.len() => {
                a.remove(at);
            }
            1 if at < a.len() => a[at].0 = number(rng).into(),
            2 if at < a.len() => a[at].0 = non_utf8(rng),
            3 if at < a.len() => a[at].0 = (*rng.pick(SIZES)).into(),
            4 => a.insert(at.min(a.len()), free(*rng.pick(&flags))),
            5 if at < a.len() => a[at].0 = rng.pick(&cat.models).as_str().into(),
            _ => a.insert(at.min(a.len()), free(OsString::from(format!("--set={}", number(rng))))),
        }
    }
}

/// One generated command line.
fn generate(rng: &mut Rng, cat: &Catalog, scratch: &Path) -> Vec<OsString> {
    let (mut a, p_valid) = match rng.below(20) {
        0..=9 => (simulate(rng, cat, scratch), 0.4),
        10 | 11 => (other(rng), 0.5),
        12 | 13 => (figures(rng, cat), 0.05),
        14..=16 => (work_precision(rng), 0.05),
        _ => (critical_velocity(rng, cat), 0.1),
    };
    if !rng.chance(p_valid) {
        mutate(rng, &mut a, cat);
    }
    a.into_iter().map(|x| x.0).collect()
}

/// Runs `args` in `dir` with a time limit; `None` on a timeout (the child is killed).
fn run_in(dir: &Path, args: &[OsString]) -> Option<std::process::Output> {
    let mut child = bin()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn paper-repro");
    // Drain the pipes on threads so that a chatty child cannot block.
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let to = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut so, &mut b).map(|_| b).unwrap_or_default()
    });
    let te = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut se, &mut b).map(|_| b).unwrap_or_default()
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    Some(std::process::Output { status, stdout: to.join().unwrap(), stderr: te.join().unwrap() })
}

fn staging_dirs(snap: &BTreeMap<PathBuf, Option<Vec<u8>>>) -> Vec<&PathBuf> {
    snap.keys()
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(".paper-repro-staging-")))
        .collect()
}

#[test]
fn generated_command_lines_keep_the_cli_contract() {
    let cases = std::env::var("PAPER_REPRO_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(CASES);
    let seed = std::env::var("PAPER_REPRO_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(SEED);
    let cat = catalog();
    let mut rng = Rng::new(seed);
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("fuzz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let start = Instant::now();
    let mut findings: Vec<String> = Vec::new();
    let mut by_code = BTreeMap::new();
    for case in 0..cases {
        let dir = root.join(case.to_string());
        fixtures(&dir);
        let args = generate(&mut rng, &cat, &dir);
        let before = snapshot(&dir);
        let shown = format!("case {case}: {args:?}");
        let Some(o) = run_in(&dir, &args) else {
            findings.push(format!("{shown}: no exit within {TIMEOUT:?}"));
            continue;
        };
        let err = String::from_utf8_lossy(&o.stderr);
        *by_code.entry(o.status.code()).or_insert(0usize) += 1;
        if let Some(sig) = o.status.signal() {
            findings.push(format!("{shown}: killed by signal {sig}; stderr {err:?}"));
        } else if !matches!(o.status.code(), Some(0..=2)) {
            findings.push(format!("{shown}: exit {:?}; stderr {err:?}", o.status.code()));
        }
        if err.contains("panicked") {
            findings.push(format!("{shown}: panicked; stderr {err:?}"));
        }
        let after = snapshot(&dir);
        if !staging_dirs(&after).is_empty() {
            findings.push(format!("{shown}: left {:?}", staging_dirs(&after)));
        }
        if !o.status.success() {
            let errors = err.lines().filter(|l| l.starts_with("error:")).count();
            if errors != 1 {
                findings
                    .push(format!("{shown}: exit {:?} with {errors} error: lines; stderr {err:?}", o.status.code()));
            }
            if after != before {
                let changed: Vec<&PathBuf> = after
                    .iter()
                    .filter(|(p, v)| before.get(*p) != Some(v))
                    .map(|(p, _)| p)
                    .chain(before.keys().filter(|p| !after.contains_key(*p)))
                    .collect();
                findings.push(format!("{shown}: failed but changed {changed:?}; stderr {err:?}"));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&root);
    eprintln!("fuzz: {cases} cases (seed {seed}) in {:.1} s; exit codes {by_code:?}", start.elapsed().as_secs_f64());
    assert!(findings.is_empty(), "{} findings:\n{}", findings.len(), findings.join("\n"));
    // The generator must reach every outcome, or it tests less than it claims.
    for code in [Some(0), Some(1), Some(2)] {
        assert!(by_code.get(&code).copied().unwrap_or(0) >= cases / 100, "too few exits {code:?}: {by_code:?}");
    }
}
