//! Work–precision benchmarks: every case of `CASES` × every registered method ×
//! rtol 1e-4, 1e-6, 1e-8, 1e-10. Before timing, each configuration is run once and
//! its accuracy (scd against the case's reference) and work are printed, so the
//! timings can be compared at matched accuracy. Explicit methods are timed only on
//! non-stiff cases; configurations that fail are reported and skipped.
//!
//! `cargo bench --bench work_precision -- hires` selects by name; add `--quick` for a
//! short run.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use std::hint::black_box;
use std::time::Duration;
use stickslip_benches::{model_with, reference, run, scd, CASES};
use stickslip_solvers::registry;

const RTOLS: &[f64] = &[1e-4, 1e-6, 1e-8, 1e-10];

fn work_precision(c: &mut Criterion) {
    for case in CASES {
        let (yref, source) = match reference(case) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{}: no reference ({e}), skipped", case.label);
                continue;
            }
        };
        let mut group = c.benchmark_group(case.label);
        group.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
        for info in registry::methods() {
            if info.family == "erk" && !case.explicit_ok {
                continue;
            }
            for &rtol in RTOLS {
                match run(model_with(case.model, case.settings), info.name, rtol) {
                    Ok((y, st)) => {
                        let digits = format!("{:.2}", scd(&y, &yref));
                        eprintln!(
                            "{:<19} {:<17} rtol {rtol:.0e}: scd {digits} ({source}), {} steps ({} rejected), \
                             {} rhs, {} jac, {} lu",
                            case.label, info.name, st.steps, st.rejected, st.rhs_evals, st.jac_evals, st.lu_decomps
                        );
                    }
                    Err(e) => {
                        eprintln!("{:<19} {:<17} rtol {rtol:.0e}: failed ({e}), not timed", case.label, info.name);
                        continue;
                    }
                }
                group.bench_function(BenchmarkId::new(info.name, format!("rtol={rtol:.0e}")), |b| {
                    b.iter_batched(
                        || model_with(case.model, case.settings),
                        |inst| black_box(run(inst, info.name, rtol)),
                        BatchSize::SmallInput,
                    );
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, work_precision);
criterion_main!(benches);
