//! `paper-repro chain`: a run of the Burridge–Knopoff chain (`bk-chain`) and what
//! users of the model look at first: the slip events, their sizes, and where and when
//! the chain slipped.
//!
//! An event is a cluster of slips connected in space and time: neighbouring blocks
//! (or the same block) whose slip intervals overlap. Writes `events.csv` (one row per
//! event: start, end, number of blocks that slipped, the first and last of them, and
//! the moment, the summed slip `Σ_j ΔX_j`),
//! `spacetime.png/.svg` (every slip interval of every block: block against time),
//! `sizes.png/.svg` (the number of events per moment bin on log–log axes, the
//! Gutenberg–Richter plot) and `manifest.json` (the settings, the work and the
//! counts). The run goes in segments so that a progress bar can follow it; the
//! integrator continues across the segment ends without a restart.

use crate::cli::ChainArgs;
use crate::exit::{bad, CliError};
use crate::output::{fmt_num, AtolOut, Parameters, StatsOut};
use crate::plot::{colors, Chart, Panel, Series, Style};
use crate::runner::command_line;
use crate::settings::{parse_settings, solver_options, solver_settings};
use crate::staging::Staging;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::IsTerminal;
use std::time::Instant;
use stickslip_models::run::method_for;
use stickslip_models::ContactMode;
use stickslip_solvers::{registry, run_hybrid, HybridOptions, ModeSwitch};

/// Segments of the run, for the progress bar.
const SEGMENTS: usize = 100;

/// One slip event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SlipEvent {
    /// Time the first block broke away.
    pub start: f64,
    /// Time the last block stuck again (`None`: still slipping at the end).
    pub end: Option<f64>,
    /// Number of blocks that slipped.
    pub blocks: usize,
    /// The first and last block that slipped (indices from 0).
    pub first_block: usize,
    /// See `first_block`.
    pub last_block: usize,
    /// Summed slip of every block over the event.
    pub moment: f64,
}

/// One slip of one block: from breakaway to sticking again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// The block.
    pub block: usize,
    /// Breakaway (or the start of the run).
    pub start: f64,
    /// Sticking again (`None`: still sliding at the end).
    pub end: Option<f64>,
    /// How far the block moved.
    pub slip: f64,
}

/// Every slip of every block from the run's switches and `x_at`, the position of the
/// switching block just after each switch (block `j` at state index `2 j`; it does not
/// move while stuck); `slipping0` are the blocks sliding at the start, `y0` the
/// initial and `y_end` the final state. In order of sticking (unfinished ones last).
#[must_use]
pub fn slips(
    switches: &[ModeSwitch<ContactMode>],
    x_at: &[f64],
    slipping0: &[usize],
    y0: &[f64],
    y_end: &[f64],
    t0: f64,
) -> Vec<Slip> {
    let n = y0.len() / 2;
    let mut open: Vec<Option<(f64, f64)>> = vec![None; n];
    for &j in slipping0 {
        open[j] = Some((t0, y0[2 * j]));
    }
    let mut out = Vec::new();
    for (s, &x) in switches.iter().zip(x_at) {
        let sliding = s.to != ContactMode::Stick;
        match (open[s.contact], sliding) {
            (None, true) => open[s.contact] = Some((s.t, x)),
            (Some((start, x0)), false) => {
                out.push(Slip { block: s.contact, start, end: Some(s.t), slip: x - x0 });
                open[s.contact] = None;
            }
            _ => {}
        }
    }
    out.extend(
        (0..n).filter_map(|j| open[j].map(|(start, x0)| Slip { block: j, start, end: None, slip: y_end[2 * j] - x0 })),
    );
    out
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// The slip events: the clusters of slips connected in space and time (two slips
/// belong to one event when their blocks are neighbours, or the same, and their
/// intervals overlap or touch), so that separate ruptures at the same time in a long
/// chain are separate events. In order of their start.
#[must_use]
pub fn slip_events(slips: &[Slip]) -> Vec<SlipEvent> {
    let n_blocks = slips.iter().map(|s| s.block + 1).max().unwrap_or(0);
    let mut by_block: Vec<Vec<usize>> = vec![Vec::new(); n_blocks];
    for (i, s) in slips.iter().enumerate() {
        by_block[s.block].push(i);
    }
    for list in &mut by_block {
        list.sort_by(|&a, &b| slips[a].start.total_cmp(&slips[b].start));
    }
    let end = |i: usize| slips[i].end.unwrap_or(f64::INFINITY);
    let mut parent: Vec<usize> = (0..slips.len()).collect();
    for j in 0..n_blocks.saturating_sub(1) {
        let (a, b) = (&by_block[j], &by_block[j + 1]);
        let (mut p, mut q) = (0, 0);
        while p < a.len() && q < b.len() {
            let (x, y) = (a[p], b[q]);
            if slips[x].start <= end(y) && slips[y].start <= end(x) {
                let (rx, ry) = (find(&mut parent, x), find(&mut parent, y));
                parent[rx] = ry;
            }
            if end(x) <= end(y) {
                p += 1;
            } else {
                q += 1;
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = std::collections::BTreeMap::new();
    for i in 0..slips.len() {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    let mut events: Vec<SlipEvent> = groups
        .values()
        .map(|members| {
            let mut blocks: Vec<usize> = members.iter().map(|&i| slips[i].block).collect();
            blocks.sort_unstable();
            blocks.dedup();
            let unfinished = members.iter().any(|&i| slips[i].end.is_none());
            SlipEvent {
                start: members.iter().map(|&i| slips[i].start).fold(f64::INFINITY, f64::min),
                end: (!unfinished).then(|| members.iter().map(|&i| end(i)).fold(f64::NEG_INFINITY, f64::max)),
                blocks: blocks.len(),
                first_block: blocks[0],
                last_block: blocks[blocks.len() - 1],
                moment: members.iter().map(|&i| slips[i].slip).sum(),
            }
        })
        .collect();
    events.sort_by(|a, b| a.start.total_cmp(&b.start).then(a.first_block.cmp(&b.first_block)));
    events
}

fn csv_bytes(events: &[SlipEvent]) -> Result<Vec<u8>, CliError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| bad(format!("cannot format events.csv: {e}"));
    w.write_record(["event", "start", "end", "blocks", "first_block", "last_block", "moment"]).map_err(io)?;
    for (i, e) in events.iter().enumerate() {
        w.write_record([
            i.to_string(),
            fmt_num(e.start),
            e.end.map_or_else(String::new, fmt_num),
            e.blocks.to_string(),
            e.first_block.to_string(),
            e.last_block.to_string(),
            fmt_num(e.moment),
        ])
        .map_err(io)?;
    }
    w.into_inner().map_err(|e| bad(format!("cannot format events.csv: {e}")))
}

/// Events per moment bin (ten bins per decade), as `(bin centre, count)`.
fn size_histogram(events: &[SlipEvent]) -> Vec<(f64, f64)> {
    let logs: Vec<f64> = events.iter().filter(|e| e.moment > 0.0).map(|e| e.moment.log10()).collect();
    let Some(lo) = logs.iter().copied().reduce(f64::min) else { return Vec::new() };
    let first = (lo * 10.0).floor();
    let mut counts: Vec<usize> = Vec::new();
    for l in &logs {
        let k = ((l * 10.0).floor() - first) as usize;
        if counts.len() <= k {
            counts.resize(k + 1, 0);
        }
        counts[k] += 1;
    }
    counts
        .iter()
        .enumerate()
        .filter(|(_, &c)| c > 0)
        .map(|(k, &c)| (10f64.powf((first + k as f64 + 0.5) / 10.0), c as f64))
        .collect()
}

#[derive(Serialize)]
struct Manifest<'a> {
    model: &'static str,
    parameters: Parameters<'a>,
    method: &'static str,
    rtol: f64,
    atol: AtolOut,
    solver: Vec<(String, String)>,
    t_end: f64,
    stats: StatsOut,
    switches: usize,
    events: usize,
    unfinished_event: bool,
    files: &'a [String],
    command: String,
    wall_s: Option<f64>,
}

fn progress() -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(SEGMENTS as u64);
    if let Ok(style) = ProgressStyle::with_template("bk-chain {bar:40} {percent}% of t_end {elapsed_precise} {msg}") {
        pb.set_style(style);
    }
    pb
}

/// Runs `chain`.
///
/// # Errors
/// Bad input (exit 2) before anything is written; a failed run (with the time it
/// reached) or unwritable output (exit 1).
pub fn run(args: &ChainArgs) -> Result<(), CliError> {
    let mut settings = parse_settings(&args.set)?;
    if args.n < 1 {
        return Err(bad(format!("--n must be at least 1, got {}", args.n)));
    }
    settings.push(("n".into(), args.n.to_string()));
    if let Some(t) = args.t_end {
        settings.push(("t_end".into(), fmt_num(t)));
    }
    let inst = stickslip_models::build_model("bk-chain", &settings)?;
    if inst.problem.mode() == ContactMode::Smooth {
        return Err(bad(
            "chain: slip events need exact stick per block (contact=exact); run the smooth chain with simulate"
                .to_string(),
        ));
    }
    let method = args.method.as_deref().unwrap_or("rodas5p");
    let info = method_for(method, inst.name, false)?;
    let opts = solver_options(args.rtol, args.atol, &args.solver, &inst)?;
    let (rtol, atol) = (opts.rtol, AtolOut::from(&opts.atol));
    let parameters = inst.parameters.clone();
    let (t0, t_end, y0) = (inst.t0, inst.t_end, inst.y0.clone());
    let mut staging = Staging::new(&args.out)?;

    let started = Instant::now();
    let mut stepper = registry::build(info.name, inst.problem, t0, &y0, opts).map_err(CliError::Setup)?;
    let mut y = y0.clone();
    stepper.problem_mut().initialize(t0, &mut y).map_err(CliError::Setup)?;
    let n = stepper.problem().contact_count();
    let slipping0: Vec<usize> = (0..n)
        .filter(|&k| !matches!(stepper.problem().contact_mode(k), ContactMode::Stick | ContactMode::Smooth))
        .collect();
    // The states after the switches are kept one segment at a time: a whole state per
    // switch for the whole run would grow with size times events.
    let hopts = HybridOptions { sample_switches: false, ..HybridOptions::default() };
    let (mut switches, mut x_at) = (Vec::new(), Vec::new());
    let mut event_evals = 0;
    let pb = progress();
    for k in 1..=SEGMENTS {
        let t_k = if k == SEGMENTS { t_end } else { t0 + (t_end - t0) * k as f64 / SEGMENTS as f64 };
        let run = run_hybrid(&mut stepper, t_k, &[], &hopts).map_err(|source| CliError::Solver {
            model: "bk-chain".into(),
            method: info.name.into(),
            source: Box::new(source),
            t_reached: stepper.t(),
        })?;
        event_evals += run.event_evals;
        for (i, s) in run.switches.iter().enumerate() {
            switches.push(*s);
            x_at.push(run.switch_states.state(i)[2 * s.contact]);
        }
        pb.inc(1);
        pb.set_message(format!("{} switches", switches.len()));
    }
    pb.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    let y_end = stepper.y().to_vec();
    let all_slips = slips(&switches, &x_at, &slipping0, &y0, &y_end, t0);
    let events = slip_events(&all_slips);

    let caption = format!(
        "n = {}, {}, rtol {}, t_end {}: {} switches, {} events",
        n.max(y0.len() / 2),
        info.name,
        fmt_num(rtol),
        fmt_num(t_end),
        switches.len(),
        events.len()
    );
    let mut space = Panel::new("block", "time");
    space.series = all_slips
        .iter()
        .map(|s| (s.block, s.start, s.end.unwrap_or(t_end)))
        .map(|(j, a, b)| Series {
            label: String::new(),
            points: vec![(j as f64, a), (j as f64, b.max(a + 1e-3 * (t_end - t0)))],
            color: colors::BLUE,
            style: Style::Line,
        })
        .collect();
    let mut sizes = Panel::new("moment (summed slip)", "events per bin (10 per decade)");
    sizes.log_x = true;
    sizes.log_y = true;
    sizes.series = vec![Series {
        label: String::new(),
        points: size_histogram(&events),
        color: colors::RED,
        style: Style::Markers,
    }];
    let draw = |name: &str, title: &str, panel: Panel| -> Result<(Vec<u8>, String), CliError> {
        let ch = Chart { title: title.into(), caption: caption.clone(), panels: vec![panel], size: (900, 640) };
        let png = crate::plot::png(&ch).map_err(|e| bad(format!("cannot draw {name}.png: {e}")))?;
        let svg = crate::plot::svg(&ch).map_err(|e| bad(format!("cannot draw {name}.svg: {e}")))?;
        Ok((png, svg))
    };
    let (png, svg) = draw("spacetime", "Burridge-Knopoff chain: where and when the blocks slip", space)?;
    staging.write("spacetime.png", &png)?;
    staging.write("spacetime.svg", svg.as_bytes())?;
    let (png, svg) = draw("sizes", "Burridge-Knopoff chain: event sizes", sizes)?;
    staging.write("sizes.png", &png)?;
    staging.write("sizes.svg", svg.as_bytes())?;
    staging.write("events.csv", &csv_bytes(&events)?)?;
    let files = staging.files().to_vec();
    let manifest = Manifest {
        model: "bk-chain",
        parameters: Parameters(&parameters),
        method: info.name,
        rtol,
        atol,
        solver: solver_settings(&args.solver)?,
        t_end,
        stats: StatsOut::new(stepper.stats(), event_evals),
        switches: switches.len(),
        events: events.len(),
        unfinished_event: events.last().is_some_and(|e| e.end.is_none()),
        files: &files,
        command: command_line(),
        wall_s: (!args.no_timing).then_some(wall_s),
    };
    let mut json = serde_json::to_string_pretty(&manifest)?;
    json.push('\n');
    staging.write("manifest.json", json.as_bytes())?;
    staging.commit(Some("manifest.json"))?;
    crate::output::out(&format!(
        "chain: {} switches, {} slip events in {} s; wrote events.csv, spacetime.png/.svg, sizes.png/.svg and manifest.json to {}",
        switches.len(),
        events.len(),
        fmt_num(wall_s),
        args.out.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ContactMode::{SlipPlus, Stick};

    /// A hand-made record of three blocks: block 1 slips alone (slip 0.5), then blocks
    /// 0 and 2 slip at overlapping times (0.25, 0.75) but are not neighbours, then
    /// block 1 again until the end (unfinished); with a slip of block 1 between them,
    /// 0, 1 and 2 are one event.
    #[test]
    fn events_are_slips_connected_in_space_and_time() {
        let sw = |t: f64, contact: usize, from, to| ModeSwitch { t, contact, from, to };
        let switches = [
            sw(1.0, 1, Stick, SlipPlus),
            sw(2.0, 1, SlipPlus, Stick),
            sw(5.0, 0, Stick, SlipPlus),
            sw(5.5, 2, Stick, SlipPlus),
            sw(6.0, 0, SlipPlus, Stick),
            sw(7.0, 2, SlipPlus, Stick),
            sw(9.0, 1, Stick, SlipPlus),
        ];
        // The switching block's position just after each switch.
        let x_at = [0.0, 0.5, 0.0, 0.0, 0.25, 0.75, 0.5];
        let y0 = [0.0; 6];
        let y_end = [0.25, 0.0, 0.9, 0.0, 0.75, 0.0];
        let sl = slips(&switches, &x_at, &[], &y0, &y_end, 0.0);
        assert_eq!(sl.len(), 4);
        assert_eq!(sl[3], Slip { block: 1, start: 9.0, end: None, slip: 0.9 - 0.5 });
        let ev = slip_events(&sl);
        assert_eq!(ev.len(), 4, "{ev:?}");
        assert_eq!((ev[0].start, ev[0].end, ev[0].blocks, ev[0].moment), (1.0, Some(2.0), 1, 0.5));
        // Blocks 0 and 2 overlap in time but are not neighbours: two events.
        assert_eq!((ev[1].start, ev[1].end, ev[1].first_block, ev[1].moment), (5.0, Some(6.0), 0, 0.25));
        assert_eq!((ev[2].start, ev[2].end, ev[2].first_block, ev[2].moment), (5.5, Some(7.0), 2, 0.75));
        assert_eq!((ev[3].end, ev[3].blocks), (None, 1));
        assert!((ev[3].moment - 0.4).abs() < 1e-15);
        // A slip of block 1 overlapping both joins them into one event of three blocks.
        let mut joined = sl.clone();
        joined.push(Slip { block: 1, start: 5.8, end: Some(5.9), slip: 0.1 });
        let ev = slip_events(&joined);
        assert_eq!(ev.len(), 3, "{ev:?}");
        assert_eq!(
            (ev[1].start, ev[1].end, ev[1].blocks, ev[1].first_block, ev[1].last_block),
            (5.0, Some(7.0), 3, 0, 2)
        );
        assert!((ev[1].moment - 1.1).abs() < 1e-15);
        let h = size_histogram(&ev);
        assert_eq!(h.iter().map(|p| p.1).sum::<f64>(), 3.0);
    }
}
