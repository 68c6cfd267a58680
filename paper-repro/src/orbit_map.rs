//! `paper-repro orbit-map` and `merge`: the Hopf and fold values of one parameter
//! (`--param`, continued over `[--from, --to]`) as curves over a second one
//! (`--over`, on `--values FROM:TO:N`). Each value is one Hopf location and one
//! continuation of the branch born there (`continue_from_hopf`), independent of
//! the others: they run in parallel with rayon on one machine, and `--shard K/N`
//! takes every N-th of them (index `i` with `i mod N = K - 1`), so a scheduler's
//! job array (`docs/orbit-map.sbatch` for Slurm) or GNU parallel runs the shards
//! and `merge` joins them. A row is a function of its value alone, written by
//! the same code in both cases, so the merged `map.csv` equals the unsharded one
//! byte for byte (tested); the manifests differ only in the shard, the command
//! and the timing.

use crate::cli::{MergeArgs, OrbitMapArgs};
use crate::exit::{bad, CliError};
use crate::orbit::shooting_options;
use crate::output::fmt_num;
use crate::runner::command_line;
use crate::settings::{parse_settings, parse_sweep};
use crate::staging::Staging;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;
use stickslip_models::orbits::continuation::{classify_fold, continue_from_hopf, ContinuationOptions, PointType};
use stickslip_models::orbits::equilibrium::locate_stability_change;
use stickslip_models::orbits::ModelSpec;

const HEADER: &str = "index,value,hopf,fold,fold_kind,grazing,complete,error";

/// What defines a map: equal in every shard of one map (checked by `merge`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct MapConfig {
    model: String,
    settings: Vec<(String, String)>,
    param: String,
    from: f64,
    to: f64,
    over: String,
    values: [f64; 2],
    n: usize,
    method: String,
    rtol: f64,
    /// `--atol` (null: the model's rule).
    atol: Option<f64>,
    /// `--h-max` and `--solver` settings, in order.
    #[serde(default)]
    solver: Vec<(String, String)>,
    max_points: usize,
}

/// `manifest.json` of a map or a shard.
#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    config: MapConfig,
    /// `[K, N]` for a shard, null for a whole map.
    shard: Option<[usize; 2]>,
    /// The shard directories a merged map came from.
    merged_from: Vec<String>,
    rows: usize,
    command: String,
    wall_s: Option<f64>,
}

fn parse_shard(s: &str) -> Result<[usize; 2], CliError> {
    let err = || bad(format!("--shard '{s}': expected K/N with 1 <= K <= N <= 10000"));
    let (k, n) = s.split_once('/').ok_or_else(err)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| err())?, n.trim().parse().map_err(|_| err())?);
    if !(1 <= k && k <= n && n <= 10_000) {
        return Err(err());
    }
    Ok([k, n])
}

fn cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, fmt_num)
}

/// The row of value `i`: Hopf point, and the fold and grazing of the branch born there.
fn row(spec: &ModelSpec, cfg: &MapConfig, opts: &ContinuationOptions, i: usize) -> String {
    let value = cfg.values[0] + (cfg.values[1] - cfg.values[0]) * i as f64 / (cfg.n - 1) as f64;
    let s = spec.with(&cfg.over, value);
    let (lo, hi) = (cfg.from.min(cfg.to), cfg.from.max(cfg.to));
    let result = locate_stability_change(&s, &cfg.param, lo, hi, 40).and_then(|h| {
        let hopf = h.filter(|h| h.hopf).map(|h| h.value);
        let branch = continue_from_hopf(&s, &cfg.param, cfg.from, cfg.to, opts, &mut |_| {})?;
        Ok((hopf, branch))
    });
    let (cells, error) = match result {
        Ok((hopf, branch)) => {
            let grazing = branch.as_ref().and_then(|b| b.grazing);
            let smooth = branch.as_ref().and_then(|b| b.fold);
            // On the branch from the Hopf point the stick-slip orbit's end is its
            // fold, or (non-smooth) its grazing.
            let (fold, kind) = classify_fold(smooth, grazing).map_or((None, ""), |(f, k)| (Some(f), k));
            let complete = branch
                .as_ref()
                .is_some_and(|b| b.end.complete() || b.points.iter().any(|p| p.point_type == Some(PointType::Grazing)));
            // Without a Hopf point there is no branch to continue: say so, rather
            // than leave an incomplete row unexplained.
            let note = if branch.is_none() {
                format!("no Hopf point of steady sliding for {} in [{}, {}]", cfg.param, fmt_num(lo), fmt_num(hi))
            } else {
                String::new()
            };
            ([cell(hopf), cell(fold), kind.to_string(), cell(grazing), complete.to_string()], note)
        }
        Err(e) => ([String::new(), String::new(), String::new(), String::new(), "false".into()], e.to_string()),
    };
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    let mut fields = vec![i.to_string(), fmt_num(value)];
    fields.extend(cells);
    fields.push(error);
    let line = w.write_record(&fields).ok().and_then(|()| w.into_inner().ok()).unwrap_or_default();
    String::from_utf8(line).unwrap_or_default()
}

fn write_map(out: &Path, rows: &[String], manifest: &Manifest) -> Result<(), CliError> {
    let mut staging = Staging::new(out)?;
    let mut csv = String::from(HEADER);
    csv.push('\n');
    for r in rows {
        csv.push_str(r);
    }
    staging.write("map.csv", csv.as_bytes())?;
    let mut json = serde_json::to_string_pretty(manifest)?;
    json.push('\n');
    staging.write("manifest.json", json.as_bytes())?;
    staging.commit(Some("manifest.json"))
}

/// Runs `orbit-map`.
///
/// # Errors
/// Bad input (exit 2) before anything is written; unwritable output (exit 1).
/// A value whose computation fails gets its row with the error, not a failed map.
pub fn run(args: &OrbitMapArgs) -> Result<(), CliError> {
    let start = Instant::now();
    let settings = parse_settings(&args.flow.set)?;
    if args.param == args.over {
        return Err(bad("--param and --over must be different parameters"));
    }
    for key in [&args.param, &args.over] {
        if settings.iter().any(|(k, _)| k == key) {
            return Err(bad(format!("--set {key}=...: orbit-map sets {key} itself")));
        }
    }
    let sweep = parse_sweep("--values", &args.values)?;
    if !(args.from.is_finite() && args.to.is_finite() && args.from != args.to) {
        return Err(bad("--from and --to must be finite and distinct"));
    }
    let spec = ModelSpec::new(&args.model, &settings);
    spec.number(&args.param)?;
    spec.number(&args.over)?;
    for v in [sweep.from, sweep.to] {
        for p in [args.from, args.to] {
            spec.with(&args.over, v).with(&args.param, p).build()?;
        }
    }
    let shooting = shooting_options(&args.flow, &spec.build()?)?;
    let max_points = usize::try_from(args.max_points)
        .ok()
        .filter(|n| (2..=10_000).contains(n))
        .ok_or_else(|| bad(format!("--max-points must be between 2 and 10000, got {}", args.max_points)))?;
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    let cfg = MapConfig {
        model: args.model.clone(),
        settings: settings.clone(),
        param: args.param.clone(),
        from: args.from,
        to: args.to,
        over: args.over.clone(),
        values: [sweep.from, sweep.to],
        n: sweep.n,
        method: shooting.method.clone(),
        rtol: shooting.rtol,
        atol: shooting.atol,
        solver: shooting.solver.clone(),
        max_points,
    };
    let opts = ContinuationOptions { shooting, max_points, ..ContinuationOptions::default() };
    let mine: Vec<usize> = (0..sweep.n).filter(|i| shard.is_none_or(|[k, n]| i % n == k - 1)).collect();
    let rows: Vec<String> = mine.par_iter().map(|&i| row(&spec, &cfg, &opts, i)).collect();
    let manifest = Manifest {
        config: cfg,
        shard,
        merged_from: Vec::new(),
        rows: rows.len(),
        command: command_line(),
        wall_s: (!args.no_timing).then(|| start.elapsed().as_secs_f64()),
    };
    write_map(&args.out, &rows, &manifest)?;
    crate::outln!(
        "orbit-map: {} of {} values; wrote map.csv and manifest.json to {}",
        rows.len(),
        sweep.n,
        args.out.display()
    )
}

/// Runs `merge`.
///
/// # Errors
/// Bad input (exit 2): a directory without a shard's files, shards of different
/// maps, a value missing or given twice. Unwritable output (exit 1).
pub fn merge(args: &MergeArgs) -> Result<(), CliError> {
    let mut config: Option<MapConfig> = None;
    let mut rows: Vec<(usize, String)> = Vec::new();
    for dir in &args.shards {
        let read = |name: &str| {
            std::fs::read_to_string(dir.join(name))
                .map_err(|e| bad(format!("{}: cannot read {name}: {e}", dir.display())))
        };
        let m: Manifest = serde_json::from_str(&read("manifest.json")?)
            .map_err(|e| bad(format!("{}: manifest.json is not an orbit-map manifest: {e}", dir.display())))?;
        match &config {
            Some(c) if *c != m.config => {
                return Err(bad(format!("{}: a shard of a different map (its settings differ)", dir.display())))
            }
            _ => config = Some(m.config.clone()),
        }
        let csv = read("map.csv")?;
        let mut lines = csv.split_inclusive('\n');
        if lines.next().map(str::trim_end) != Some(HEADER) {
            return Err(bad(format!("{}: map.csv does not start with the map header", dir.display())));
        }
        for line in lines {
            let index = line.split(',').next().and_then(|f| f.parse::<usize>().ok());
            let index = index.ok_or_else(|| bad(format!("{}: a map.csv row without an index", dir.display())))?;
            rows.push((index, line.to_string()));
        }
    }
    let config = config.ok_or_else(|| bad("merge needs at least one shard directory"))?;
    rows.sort_by_key(|(i, _)| *i);
    for (k, (i, _)) in rows.iter().enumerate() {
        if *i != k {
            return Err(bad(format!(
                "the shards do not hold every value exactly once: index {k} {}",
                if *i > k { "is missing" } else { "appears twice" }
            )));
        }
    }
    if rows.len() != config.n {
        return Err(bad(format!("the shards hold {} of the map's {} values", rows.len(), config.n)));
    }
    let manifest = Manifest {
        rows: rows.len(),
        config,
        shard: None,
        merged_from: args.shards.iter().map(|d| d.display().to_string()).collect(),
        command: command_line(),
        wall_s: None,
    };
    let lines: Vec<String> = rows.into_iter().map(|(_, l)| l).collect();
    write_map(&args.out, &lines, &manifest)?;
    crate::outln!("merge: {} values from {} shards into {}", lines.len(), args.shards.len(), args.out.display())
}
