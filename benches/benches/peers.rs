//! diffsol as its users run it, beside the adapters and our own methods (issue 12): on
//! HIRES, ROBER, OREGO, VDPOL and the grinder in phase I (exact stick–slip; native diffsol
//! restarted at every switch with the guards as its root functions) at rtol 1e-4, 1e-6,
//! 1e-8 with each model's default atol
//! (`ModelInstance::default_options`, the one per-model rule), time one full integration
//! (model build excluded) of
//! - `native-nalgebra`, `native-faer`: diffsol's BDF through its own `OdeBuilder` closure
//!   API (`stickslip_benches::peers::diffsol_native`);
//! - `diffsol-bdf-nalgebra`, `diffsol-bdf-faer`: our `diffsol-bdf` adapter on each backend;
//! - `rodas5p`, `radau5`, `bdf`: our own methods.
//!
//! Before timing, each configuration is run once and its accuracy (scd against the
//! published reference; on the grinder the digits of the switch times against rodas5p at
//! rtol 1e-12, as in `work-precision`) and work are printed, so that speed is read at
//! matched accuracy.
//!
//! `cargo bench -p stickslip-benches --bench peers -- 'hires/.*rtol=1e-6'` selects.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use std::hint::black_box;
use std::time::Duration;
use stickslip_benches::peers::diffsol_native::solve_bdf;
use stickslip_benches::{model, scd};
use stickslip_models::accuracy::switch_time_error;
use stickslip_models::run_model;
use stickslip_solvers::options::DiffsolBackend;

const PROBLEMS: &[&str] = &["hires", "rober", "orego", "vdpol", "grinder"];
const RTOLS: &[f64] = &[1e-4, 1e-6, 1e-8];
const BACKENDS: &[DiffsolBackend] = &[DiffsolBackend::Nalgebra, DiffsolBackend::Faer];

/// One configuration: a native diffsol run on a backend, or a registered method (with
/// the diffsol backend it takes, if it is an adapter).
#[derive(Clone, Copy)]
enum Config {
    Native(DiffsolBackend),
    Method(&'static str, DiffsolBackend),
}

impl Config {
    fn label(self) -> String {
        match self {
            Self::Native(b) => format!("native-{}", b.name()),
            Self::Method(m, b) if m.starts_with("diffsol-") => format!("{m}-{}", b.name()),
            Self::Method(m, _) => m.to_string(),
        }
    }

    /// Final state, switch times and a one-line work summary of a run on `name` at `rtol`.
    fn run(self, name: &str, rtol: f64) -> Result<(Vec<f64>, Vec<f64>, String), String> {
        let mut inst = model(name);
        let mut opts = inst.default_options(rtol);
        match self {
            Self::Native(b) => {
                let atol = opts.atol_vector(inst.y0.len());
                let (r, switches) = solve_bdf(&mut inst, b, rtol, &atol).map_err(|e| e.to_string())?;
                let work = format!(
                    "{} steps ({} error-test failures), {} rhs, {} J·v, {} LU setups",
                    r.steps, r.error_test_failures, r.rhs_evals, r.jac_products, r.lu_setups
                );
                Ok((r.y, switches, work))
            }
            Self::Method(m, b) => {
                opts.diffsol.backend = b;
                let r = run_model(inst, m, opts, &[], false).map_err(|e| e.to_string())?;
                let st = r.stats;
                let work = format!(
                    "{} steps ({} rejected), {} rhs, {} jac, {} LU",
                    st.steps, st.rejected, st.rhs_evals, st.jac_evals, st.lu_decomps
                );
                Ok((r.final_state, r.switches.iter().map(|s| s.t).collect(), work))
            }
        }
    }
}

/// What a run's accuracy is measured against.
enum Accuracy {
    /// The published final state (test set).
    Published(Vec<f64>),
    /// The switch times of rodas5p at rtol 1e-12 over a run of length `span` (stick–slip).
    Switches(Vec<f64>, f64),
}

impl Accuracy {
    fn of(name: &str) -> Self {
        let inst = model(name);
        match inst.reference {
            Some(r) => Self::Published(r.y),
            None => {
                let span = inst.t_end - inst.t0;
                let opts = inst.default_options(1e-12);
                let r = run_model(inst, "rodas5p", opts, &[], false).expect("the rodas5p reference run");
                Self::Switches(r.switches.iter().map(|s| s.t).collect(), span)
            }
        }
    }

    /// `scd` of the final state, or the correct digits of the switch times
    /// (`-log10(max |t - t_ref| / span)`, none if the number of switches differs).
    fn describe(&self, y: &[f64], switches: &[f64]) -> String {
        match self {
            Self::Published(yref) => format!("scd {:.2}", scd(y, yref)),
            Self::Switches(tref, _) if tref.len() != switches.len() => {
                format!("{} switches against the reference's {}", switches.len(), tref.len())
            }
            Self::Switches(tref, span) => {
                format!("switch-time digits {:.2}", -switch_time_error(switches, tref, *span).log10())
            }
        }
    }
}

fn configs() -> Vec<Config> {
    let mut c: Vec<Config> = BACKENDS.iter().map(|&b| Config::Native(b)).collect();
    c.extend(BACKENDS.iter().map(|&b| Config::Method("diffsol-bdf", b)));
    c.extend(["rodas5p", "radau5", "bdf"].iter().map(|&m| Config::Method(m, DiffsolBackend::default())));
    c
}

fn peers(c: &mut Criterion) {
    for &name in PROBLEMS {
        let accuracy = Accuracy::of(name);
        let mut group = c.benchmark_group(name);
        group.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
        for config in configs() {
            for &rtol in RTOLS {
                let label = config.label();
                match config.run(name, rtol) {
                    Ok((y, switches, work)) => {
                        eprintln!(
                            "{name:<7} {label:<22} rtol {rtol:.0e}: {}, {work}",
                            accuracy.describe(&y, &switches)
                        );
                    }
                    Err(e) => {
                        eprintln!("{name:<6} {label:<22} rtol {rtol:.0e}: failed ({e}), not timed");
                        continue;
                    }
                }
                group.bench_function(BenchmarkId::new(label, format!("rtol={rtol:.0e}")), |b| match config {
                    Config::Native(backend) => b.iter_batched(
                        || {
                            let inst = model(name);
                            let atol = inst.default_options(rtol).atol_vector(inst.y0.len());
                            (inst, atol)
                        },
                        |(mut inst, atol)| black_box(solve_bdf(&mut inst, backend, rtol, &atol)),
                        BatchSize::SmallInput,
                    ),
                    Config::Method(m, backend) => b.iter_batched(
                        || {
                            let inst = model(name);
                            let mut opts = inst.default_options(rtol);
                            opts.diffsol.backend = backend;
                            (inst, opts)
                        },
                        |(inst, opts)| black_box(run_model(inst, m, opts, &[], false)),
                        BatchSize::SmallInput,
                    ),
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, peers);
criterion_main!(benches);
