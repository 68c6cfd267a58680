//! The Burridge–Knopoff chain (`bk-chain`) as it grows: the smooth chain over a fixed
//! span of simulated time at N = 100, 1000 and 10 000 blocks (banded linear algebra,
//! cost per unit time against N; beside it diffsol on its sparse backend, natively and
//! through the `diffsol-bdf` adapter, up to N = 1000, beyond which native diffsol's
//! sparsity detection would need gigabytes), and the exact stick–slip chain at N = 100 and 1000,
//! whose cost per switch the bench prints beside its time (switches, steps and
//! rejected steps per switch). Long runs belong here, not in the tests.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;
use stickslip_benches::peers::diffsol_native;
use stickslip_benches::{model_with, run};
use stickslip_models::run_model;
use stickslip_solvers::options::DiffsolBackend;

fn smooth_chain(c: &mut Criterion) {
    let mut g = c.benchmark_group("chain/smooth");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for n in [100usize, 1000, 10_000] {
        for method in ["rodas5p", "bdf"] {
            let build = || {
                let (n, t_end) = (n.to_string(), "20".to_string());
                model_with("bk-chain", &[("n", &n), ("contact", "smooth"), ("t_end", &t_end)])
            };
            let (_, stats) = run(build(), method, 1e-6).unwrap();
            eprintln!(
                "chain/smooth/{method}/n{n}: {} steps, {} rejected over 20 time units",
                stats.steps, stats.rejected
            );
            g.bench_function(format!("{method}/n{n}"), |b| b.iter(|| black_box(run(build(), method, 1e-6)).unwrap()));
        }
        if n <= 1000 {
            let build = || model_with("bk-chain", &[("n", &n.to_string()), ("contact", "smooth"), ("t_end", "20")]);
            let adapter = |inst: stickslip_models::ModelInstance| {
                let mut opts = inst.default_options(1e-6);
                opts.diffsol.backend = DiffsolBackend::FaerSparse;
                run_model(inst, "diffsol-bdf", opts, &[], false).unwrap()
            };
            g.bench_function(format!("diffsol-bdf-faer-sparse/n{n}"), |b| b.iter(|| black_box(adapter(build()))));
            let native = || {
                let mut inst = build();
                let atol = inst.default_options(1e-6).atol_vector(inst.y0.len());
                diffsol_native::solve_bdf(&mut inst, DiffsolBackend::FaerSparse, 1e-6, &atol).unwrap()
            };
            let (r, _) = native();
            eprintln!("chain/smooth/diffsol-native-faer-sparse/n{n}: {} steps over 20 time units", r.steps);
            g.bench_function(format!("diffsol-native-faer-sparse/n{n}"), |b| b.iter(|| black_box(native())));
        }
    }
    g.finish();
}

fn exact_chain(c: &mut Criterion) {
    let mut g = c.benchmark_group("chain/exact");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for (n, t_end) in [(100usize, "200"), (1000, "50")] {
        let build = || model_with("bk-chain", &[("n", &n.to_string()), ("t_end", t_end)]);
        let method = "rodas5p";
        let once = |inst| {
            let opts = stickslip_models::ModelInstance::default_options(&inst, 1e-6);
            run_model(inst, method, opts, &[], false).unwrap()
        };
        let r = once(build());
        let sw = r.switches.len().max(1) as f64;
        eprintln!(
            "chain/exact/{method}/n{n} to t = {t_end}: {} switches, {:.2} steps and {:.2} rejected steps per switch",
            r.switches.len(),
            r.stats.steps as f64 / sw,
            r.stats.rejected as f64 / sw
        );
        g.bench_function(format!("{method}/n{n}"), |b| b.iter(|| black_box(once(build()))));
    }
    g.finish();
}

criterion_group!(benches, smooth_chain, exact_chain);
criterion_main!(benches);
