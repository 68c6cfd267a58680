//! Micro-benchmarks of the pieces every step is made of, to set the cost of solver
//! overhead against the work that cannot be avoided: one Rosenbrock step on HIRES,
//! the Jacobian evaluation and LU factorisation of the grinder's phase-II DAE
//! iteration matrix, one event location on dense output, one BDF step and one
//! BDF Newton (corrector) iteration on HIRES, and a whole HIRES solve with the
//! hand-written problem against the same problem from closures (`OdeBuilder`), which
//! should cost the same.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;
use stickslip_benches::{model, model_with};
use stickslip_models::testset::hires::Hires;
use stickslip_solvers::linalg::{DenseMatrix, Lu};
use stickslip_solvers::methods::bdf::Bdf;
use stickslip_solvers::{
    integrate_to, registry, Direction, EventLocator, EventOptions, EventSet, OdeBuilder, OdeProblem, Options,
    SolveOptions, Stepper,
};

fn rosenbrock_step(c: &mut Criterion) {
    for method in ["rodas4", "rodas5p"] {
        let inst = model("hires");
        let (t0, y0, t_end) = (inst.t0, inst.y0.clone(), inst.t_end);
        let mut s = registry::build(method, inst.problem, t0, &y0, Options::new(1e-8, 1e-12)).unwrap();
        s.set_stop_time(Some(t_end));
        c.bench_function(&format!("kernels/step/{method}/hires"), |b| {
            b.iter(|| {
                if s.t() >= t_end {
                    s.reinit(t0, &y0).unwrap();
                }
                black_box(s.step()).unwrap();
            });
        });
    }
}

fn grinder_lu(c: &mut Criterion) {
    let inst = model_with("grinder", &[("phase", "2"), ("formulation", "dae")]);
    let p = inst.problem;
    let n = p.dim();
    let y: Vec<f64> = (0..n).map(|i| 1e-6 * (i as f64 + 1.0)).collect();
    let mut jac = DenseMatrix::zeros(n, n);
    c.bench_function("kernels/jacobian/grinder-phase2-dae", |b| {
        b.iter(|| {
            jac.fill_zero();
            black_box(p.jacobian(0.3, &y, &mut jac));
        });
    });
    let mut lu = Lu::new(n);
    let h_gamma = 1e-6;
    c.bench_function("kernels/lu/grinder-phase2-dae", |b| {
        b.iter(|| {
            let m = lu.matrix_mut();
            for (d, s) in m.as_mut_slice().iter_mut().zip(jac.as_slice()) {
                *d = -s;
            }
            p.mass().add_scaled(1.0 / h_gamma, m);
            black_box(lu.factor()).unwrap();
        });
    });
}

/// `x' = v, v' = -x`: one long step crossing `x = 0`, located on the dense output.
struct Oscillator;
impl OdeProblem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
}
impl EventSet for Oscillator {
    fn event_count(&self) -> usize {
        1
    }
    fn eval_events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn direction(&self, _i: usize) -> Direction {
        Direction::Falling
    }
}

fn event_location(c: &mut Criterion) {
    // One step from t = 1.4 with h = 0.5 contains the root at pi/2.
    let (t0, y0) = (1.4f64, [1.4f64.cos(), -1.4f64.sin()]);
    let mut s =
        registry::build("rodas5p", Oscillator, t0, &y0, Options::new(1e-10, 1e-12).with_fixed_step(0.5)).unwrap();
    s.step().unwrap();
    // A fresh locator per iteration: repeating one event on one locator would (rightly)
    // trip its Zeno guard.
    c.bench_function("kernels/event-location/rodas5p", |b| {
        b.iter_batched(
            || EventLocator::new(1, 2, EventOptions::default()).unwrap(),
            |mut loc| {
                loc.start(s.problem(), t0, &y0);
                black_box(loc.check(&s, s.problem()).unwrap().expect("root in the step"))
            },
            BatchSize::SmallInput,
        );
    });
}

/// One step of the own variable-order BDF on HIRES at rtol 1e-8 (restarted at
/// the end of the interval), to set against the Rosenbrock step above.
fn bdf_step(c: &mut Criterion) {
    let inst = model("hires");
    let (t0, y0, t_end) = (inst.t0, inst.y0.clone(), inst.t_end);
    let mut s = registry::build("bdf", inst.problem, t0, &y0, Options::new(1e-8, 1e-12)).unwrap();
    s.set_stop_time(Some(t_end));
    c.bench_function("kernels/step/bdf/hires", |b| {
        b.iter(|| {
            if s.t() >= t_end {
                s.reinit(t0, &y0).unwrap();
            }
            black_box(s.step()).unwrap();
        });
    });
}

/// One simplified Newton iteration of the own BDF on HIRES (one RHS, the
/// residual, one solve with the current LU, the update and its WRMS norm),
/// taken at the point reached after 200 steps at rtol 1e-8.
fn bdf_newton_iteration(c: &mut Criterion) {
    let inst = model("hires");
    let mut s = Bdf::new(inst.problem, inst.t0, &inst.y0, Options::new(1e-8, 1e-12)).unwrap();
    s.set_stop_time(Some(inst.t_end));
    for _ in 0..200 {
        s.step().unwrap();
    }
    c.bench_function("kernels/newton-iteration/bdf/hires", |b| {
        b.iter(|| black_box(s.corrector_iteration()).unwrap());
    });
}

/// HIRES to its end time with rodas5p at rtol 1e-8: hand-written `OdeProblem` impl
/// against a closure problem whose callbacks forward to it.
fn closure_problem(c: &mut Criterion) {
    let inst = model("hires");
    let (y0, t_end) = (inst.y0.clone(), inst.t_end);
    let opts = Options::new(1e-8, 1e-12);
    c.bench_function("kernels/solve/hires/hand-written", |b| {
        b.iter(|| {
            let mut s = registry::build("rodas5p", Hires, 0.0, &y0, opts.clone()).unwrap();
            integrate_to(&mut s, t_end).unwrap();
            black_box(s.y()[0])
        });
    });
    let ivp = OdeBuilder::new()
        .init(0.0, &y0)
        .rhs(|t, y, dy| Hires.rhs(t, y, dy))
        .jacobian(|t, y, j| {
            Hires.jacobian(t, y, j);
        })
        .autonomous()
        .build()
        .unwrap();
    let solve = SolveOptions::from_options(opts);
    c.bench_function("kernels/solve/hires/closures", |b| {
        b.iter(|| black_box(ivp.solve("rodas5p", t_end, &solve).unwrap().y_final[0]));
    });
}

criterion_group!(benches, rosenbrock_step, grinder_lu, event_location, bdf_step, bdf_newton_iteration, closure_problem);
criterion_main!(benches);
