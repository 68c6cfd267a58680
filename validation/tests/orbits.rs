//! Periodic orbits, flow sensitivities and steady-sliding stability (issue 13),
//! against closed forms, finite differences of the flow and long simulations.

use stickslip_models::belt::coulomb_cycle;
use stickslip_models::contact::cycle_summary;
use stickslip_models::orbits::equilibrium::{locate_stability_change, steady_sliding};
use stickslip_models::orbits::shooting::{periodic_orbit, section_map, SectionMap, ShootingOptions};
use stickslip_models::orbits::ModelSpec;
use stickslip_models::run_model;
use stickslip_solvers::{flow_derivative, DenseMatrix, FlowRequest};

fn spec(name: &str, kv: &[(&str, &str)]) -> ModelSpec {
    let s: Vec<(String, String)> = kv.iter().map(|(k, v)| ((*k).to_string(), (*v).to_string())).collect();
    ModelSpec::new(name, &s)
}

/// The fixed-time flow `z ↦ y(t)` and its derivative from the variational layer.
fn flow(s: &ModelSpec, method: &str, z: &[f64], t: f64, rtol: f64) -> (Vec<f64>, DenseMatrix) {
    let inst = s.build().unwrap();
    let opts = inst.default_options(rtol);
    let request = FlowRequest::new(method, inst.t0, z, t, &opts).with_scale(inst.atol_scale.clone());
    let fl = flow_derivative(inst.problem, &request).unwrap();
    (fl.y, fl.jacobian)
}

/// Largest difference between the variational `∂y(t)/∂y0` and central differences
/// of the flow (radau5 at rtol 1e-12: its flow is smooth in the initial state to
/// that level; steps `1e-5` of each component's scale, small against the orbit), relative to
/// `max(|entry|, scale_i / scale_j)`; and the difference matrix.
fn worst_fd_mismatch(s: &ModelSpec, z: &[f64], t: f64) -> (f64, DenseMatrix) {
    let scale = s.build().unwrap().atol_scale;
    let (_, jac) = flow(s, "rodas5p", z, t, 1e-12);
    let mut fd_jac = DenseMatrix::zeros(z.len(), z.len());
    let mut worst: f64 = 0.0;
    for j in 0..z.len() {
        let h = 1e-5 * scale[j];
        let shifted = |sign: f64| {
            let mut zz = z.to_vec();
            zz[j] += sign * h;
            flow(s, "radau5", &zz, t, 1e-12).0
        };
        let (p, m) = (shifted(1.0), shifted(-1.0));
        for i in 0..z.len() {
            let fd = (p[i] - m[i]) / (2.0 * h);
            fd_jac[(i, j)] = fd;
            worst = worst.max((fd - jac[(i, j)]).abs() / fd.abs().max(scale[i] / scale[j]));
        }
    }
    (worst, fd_jac)
}

/// Eigenvalues `[re, im]` of `a`, largest modulus first (the order of
/// `PeriodicOrbit::multipliers`).
fn eigenvalues(a: &DenseMatrix) -> Vec<[f64; 2]> {
    let mut ev = stickslip_models::orbits::eigenvalues(a).unwrap();
    ev.sort_by(|x, y| y[0].hypot(y[1]).total_cmp(&x[0].hypot(x[1])));
    ev
}

/// The undamped Coulomb belt: the shooting orbit has the closed-form period
/// `slip + stick` and stick time of `coulomb_cycle` (docs/model.md), its
/// velocity range `[-A ω, vdr]`, and multipliers exactly `{1, 0}`: the trivial one
/// and the one stick wipes out (a one-degree-of-freedom stick–slip cycle forgets
/// its initial state in stick).
#[test]
fn coulomb_belt_orbit_matches_the_closed_form() {
    let b = spec("belt", &[]);
    let o = periodic_orbit(&b, None, None, &ShootingOptions::default()).unwrap();
    // Defaults of the belt model: m 1, k 100, fs 2, fk 1, vdr 0.05.
    let c = coulomb_cycle(1.0, 100.0, 0.05, 2.0, 1.0);
    assert!((o.period / (c.slip + c.stick) - 1.0).abs() < 1e-9, "period {} vs {}", o.period, c.slip + c.stick);
    assert!((o.stick_time / c.stick - 1.0).abs() < 1e-9, "stick {} vs {}", o.stick_time, c.stick);
    assert!((o.v_min + c.amplitude * 10.0).abs() < 1e-9 && (o.v_max - 0.05).abs() < 1e-12, "{} {}", o.v_min, o.v_max);
    assert!((o.multipliers[0][0] - 1.0).abs() < 1e-9 && o.multipliers[0][1] == 0.0, "{:?}", o.multipliers);
    assert!(o.multipliers[1][0].hypot(o.multipliers[1][1]) < 1e-12 && o.zero_multipliers == 1);
    assert!(o.stable() && o.trivial == 0 && o.trivial_residual < 1e-9);
}

/// Flow-map derivatives of the grinder (phase I, falling law, defaults) through
/// its stick and slip switches agree with central differences of the flow to
/// 1e-6; so does the belt's (falling law, whose slip field is nonlinear).
#[test]
fn flow_derivatives_agree_with_finite_differences() {
    let g = spec("grinder", &[]);
    let o = periodic_orbit(&g, None, None, &ShootingOptions::default()).unwrap();
    for frac in [0.3, 1.0] {
        let (e, fd) = worst_fd_mismatch(&g, &o.state, frac * o.period);
        assert!(e < 1e-6, "grinder at {frac} T: {e:e}");
        if frac == 1.0 {
            assert_same_multipliers(&o.multipliers, &eigenvalues(&fd), "grinder");
        }
    }
    let b = spec("belt", &[("friction", "falling"), ("c", "0.5")]);
    let ob = periodic_orbit(&b, None, None, &ShootingOptions::default()).unwrap();
    assert!(ob.stick_time > 0.0);
    let (e, fd) = worst_fd_mismatch(&b, &ob.state, ob.period);
    assert!(e < 1e-6, "belt: {e:e}");
    assert_same_multipliers(&ob.multipliers, &eigenvalues(&fd), "belt");
}

/// `dz/dp = −(DP − I)⁻¹ ∂P/∂p` and `dT/dp = ∂τ/∂z · dz/dp + ∂τ/∂p` along the
/// branch of orbits through a fixed point of `map`.
fn period_derivative(map: &SectionMap) -> f64 {
    let n = map.residual.len();
    let mut lu = stickslip_solvers::linalg::Lu::new(n);
    let a = lu.matrix_mut();
    a.as_mut_slice().copy_from_slice(map.state_jacobian.as_slice());
    for i in 0..n {
        a[(i, i)] -= 1.0;
    }
    lu.factor().unwrap();
    let mut dz: Vec<f64> = map.parameter_derivative.iter().map(|v| -v).collect();
    lu.solve_in_place(&mut dz);
    map.time_gradient.iter().zip(&dz).map(|(g, d)| g * d).sum::<f64>() + map.time_parameter_derivative
}

/// The undamped Coulomb belt's period `T = slip + stick` of `coulomb_cycle`
/// differentiated by hand (`a = (fs − fk)/k`, `ω² = k/m`, `D = vdr² + a²ω²`):
/// `dT/dvdr = 2a/D − 2a/vdr²` and `dT/dfs = −2 vdr/(k D) + 2/(k vdr)`. The
/// variational parameter column gives it along the branch: through the stick
/// (where `v ≡ vdr` moves with the parameter), the guard `|k x − …| = fs` and the
/// section level `v = vdr`, all of which depend on one of the two.
#[test]
fn coulomb_belt_period_derivative_matches_the_closed_form() {
    let b = spec("belt", &[]);
    let opts = ShootingOptions::default();
    let o = periodic_orbit(&b, None, None, &opts).unwrap();
    let (m, k, vdr, fs, fk) = (1.0, 100.0, 0.05, 2.0, 1.0);
    let (a, w2) = ((fs - fk) / k, k / m);
    let d = vdr * vdr + a * a * w2;
    for (key, scale, want) in
        [("vdr", vdr, 2.0 * a / d - 2.0 * a / (vdr * vdr)), ("fs", fs, -2.0 * vdr / (k * d) + 2.0 / (k * vdr))]
    {
        let map = section_map(&b, key, scale, &o.state, o.period, &opts).unwrap();
        let got = period_derivative(&map);
        assert!((got / want - 1.0).abs() < 1e-7, "dT/d{key}: {got} vs closed form {want}");
    }
}

/// `∂P/∂p` and `∂τ/∂p` of the section map from the variational parameter column
/// (rodas5p at the default rtol 1e-10) against central differences of the map
/// in the parameter (radau5 at rtol 1e-12, steps 1e-5 of the parameter), to 1e-6
/// relative to `max(|entry|, scale_i / |p|)`: the grinder in phase I in the feed
/// velocity (which moves the frame's drift and the section level too) and the
/// friction level, and the falling-law belt in the belt speed and the static limit.
#[test]
fn section_map_parameter_derivatives_agree_with_finite_differences() {
    let cases = [
        (spec("grinder", &[]), "v0"),
        (spec("grinder", &[]), "f0"),
        (spec("belt", &[("friction", "falling"), ("c", "0.5")]), "vdr"),
        (spec("belt", &[("friction", "falling"), ("c", "0.5")]), "fs"),
    ];
    for (s, key) in &cases {
        let opts = ShootingOptions::default();
        let o = periodic_orbit(s, None, None, &opts).unwrap();
        let p = s.number(key).unwrap();
        let map = section_map(s, key, p.abs(), &o.state, o.period, &opts).unwrap();
        let tight = ShootingOptions { method: "radau5".into(), rtol: 1e-12, ..ShootingOptions::default() };
        let h = 1e-5 * p.abs();
        let at = |q: f64| section_map(&s.with(key, q), key, p.abs(), &o.state, o.period, &tight).unwrap();
        let (plus, minus) = (at(p + h), at(p - h));
        let scale = s.build().unwrap().atol_scale;
        let mut worst: f64 = 0.0;
        for i in 0..scale.len() {
            let fd = (plus.residual[i] - minus.residual[i]) / (2.0 * h);
            let got = map.parameter_derivative[i];
            worst = worst.max((fd - got).abs() / fd.abs().max(scale[i] / p.abs()));
        }
        assert!(worst < 1e-6, "{key}: dP/dp off by {worst:e}: {:?}", map.parameter_derivative);
        let fd_tau = (plus.return_time - minus.return_time) / (2.0 * h);
        let tau_err = (fd_tau - map.time_parameter_derivative).abs() / fd_tau.abs().max(o.period / p.abs());
        assert!(
            tau_err < 1e-6,
            "{key}: dtau/dp {} vs differences {fd_tau} ({tau_err:e})",
            map.time_parameter_derivative
        );
    }
}

/// The Floquet multipliers of an orbit (eigenvalues of its return map's
/// Jacobian) against the eigenvalues of the central-difference monodromy
/// `∂φ_T/∂y0` over one period: the same spectrum (the section's trivial
/// multiplier 1 is the flow direction's), to 1e-6 in modulus 1.
fn assert_same_multipliers(shooting: &[[f64; 2]], fd: &[[f64; 2]], what: &str) {
    assert_eq!(shooting.len(), fd.len());
    for (a, b) in shooting.iter().zip(fd) {
        assert!((a[0] - b[0]).hypot(a[1].abs() - b[1].abs()) < 1e-6, "{what}: {shooting:?} vs differences {fd:?}");
    }
}

/// The grinder's stick–slip orbit at the defaults (v0 = 1 mm/s, below the
/// critical velocity): Newton from a perturbed start converges quadratically;
/// the period equals the long-run period of a plain simulation (rodas5p rtol
/// 1e-12, 3 s ≈ 120 cycles, cycle located on the dense output) to 1e-9; the
/// multipliers are the trivial 1, the stick's zero, the stiff chuck mode's
/// numerical zero (exp(-5e6 T)) and one stable multiplier, and `S w = w` for the
/// flow direction `w`.
#[test]
fn grinder_orbit_converges_quadratically_and_matches_the_long_run() {
    let g = spec("grinder", &[]);
    let opts = ShootingOptions::default();
    let o = periodic_orbit(&g, None, None, &opts).unwrap();
    let mut guess = o.state.clone();
    guess[0] *= 1.01;
    guess[3] *= 0.99;
    let p = periodic_orbit(&g, Some(&guess), Some(o.period), &opts).unwrap();
    let r = &p.newton;
    assert!(r.len() >= 3, "{r:?}");
    for k in 1..r.len() {
        if r[k] > 1e3 * opts.rtol {
            // Quadratic: each residual below a modest multiple of the previous one squared.
            assert!(r[k] < 100.0 * r[k - 1] * r[k - 1], "not quadratic: {r:?}");
        }
    }
    // Both stop at a residual of 10 rtol = 1e-9 (scaled state units).
    assert!((p.period / o.period - 1.0).abs() < 1e-9, "{} vs {}", p.period, o.period);
    let mut inst = g.build().unwrap();
    inst.t_end = 3.0;
    let run_opts = inst.default_options(1e-12);
    let run = run_model(inst, "rodas5p", run_opts, &[], false).unwrap();
    let long = cycle_summary(&run.observed).unwrap();
    assert!((long.period / o.period - 1.0).abs() < 1e-9, "{} vs {}", long.period, o.period);
    assert!((long.stick_time / o.stick_time - 1.0).abs() < 1e-8);
    let m = &o.multipliers;
    assert!((m[o.trivial][0] - 1.0).abs() < 1e-7 && o.trivial_residual < 1e-7, "{m:?}");
    assert_eq!(o.zero_multipliers, 2, "{m:?}");
    assert!(o.stable() && o.multiplier_max > 1e-3 && o.multiplier_max < 1.0);
}

/// Steady sliding of the full phase-I model loses stability at a Hopf point. The
/// reference is independent of the eigenvalue solver: the Routh–Hurwitz condition
/// `a1 a2 a3 − a0 a3² − a1² a4 = 0` on the characteristic quartic of
/// `M s² + C s + K` (two masses; `C` includes the friction slope `S'(v0)`),
/// solved by bisection here. The one-degree-of-freedom formula of
/// docs/results.md (1.594 mm/s) must be close but is not the reference.
#[test]
fn hopf_point_matches_routh_hurwitz() {
    let g = spec("grinder", &[]);
    let h = locate_stability_change(&g, "v0", 1e-4, 4e-3, 20).unwrap().unwrap();
    assert!(h.hopf && h.frequency > 0.0);
    let num = |k: &str| g.number(k).unwrap();
    let (m1, m2, c1, c2, k1, k2) = (num("m1"), num("m2"), num("c1"), num("c2"), num("k1"), num("k2"));
    let ab = num("fric_a") * num("fric_b") * 1e3;
    let f0 = num("f0");
    let hurwitz = |v: f64| {
        let ceq = c1 + c2 - f0 * ab / (1.0 + ab * v).powi(2);
        let a0 = m1 * m2;
        let a1 = m1 * c2 + m2 * ceq;
        let a2 = m1 * k2 + ceq * c2 + m2 * (k1 + k2) - c2 * c2;
        let a3 = ceq * k2 + c2 * (k1 + k2) - 2.0 * c2 * k2;
        let a4 = k1 * k2;
        a1 * a2 * a3 - a0 * a3 * a3 - a1 * a1 * a4
    };
    let (mut lo, mut hi) = (1e-4, 4e-3);
    assert!(hurwitz(lo) * hurwitz(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if hurwitz(mid) * hurwitz(lo) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    assert!((h.value / lo - 1.0).abs() < 1e-10, "{} vs Routh-Hurwitz {lo}", h.value);
    assert!((h.value - 1.594e-3).abs() < 1e-5);
    // Stable above, unstable below.
    assert!(steady_sliding(&g.with("v0", 1.1 * h.value)).unwrap().leading_real_part() < 0.0);
    assert!(steady_sliding(&g.with("v0", 0.9 * h.value)).unwrap().leading_real_part() > 0.0);
}

/// Models the layer cannot treat are refused with a reason, not approximated.
#[test]
fn unsupported_models_are_refused() {
    let held_dae = vec![("phase", "2"), ("ramp", "hold"), ("t1", "0")];
    for (name, kv) in [
        ("grinder", vec![("phase", "2")]),
        ("grinder", held_dae),
        ("grinder", vec![("friction", "paper")]),
        ("hires", vec![]),
    ] {
        let e = periodic_orbit(&spec(name, &kv), None, None, &ShootingOptions::default()).unwrap_err();
        assert!(matches!(e, stickslip_models::orbits::OrbitError::Unsupported(_)), "{name} {kv:?}: {e}");
    }
}

/// The critical velocity of phase I as a computed fold. Steady sliding loses
/// stability at the Hopf point (checked against Routh–Hurwitz above); the orbits
/// born there lie above it in v0 and are unstable (a subcritical Hopf
/// bifurcation); they grow until their least velocity reaches zero (grazing), and
/// there the stable stick–slip orbit ends: below that end a run started on the
/// stable orbit keeps sticking, above it the stick–slip dies out (forward runs of
/// 400 periods, ±0.1 %). That is the forward sweep's bracket of docs/results.md
/// (stick–slip at 1.7 mm/s, steady at 1.8 mm/s), now located.
#[test]
fn grinder_hopf_branch_is_subcritical_and_grazes_where_stable_stick_slip_ends() {
    use stickslip_models::orbits::continuation::{continue_from_hopf, ContinuationOptions};
    use stickslip_models::orbits::shooting::forward_check;
    let g = spec("grinder", &[]);
    let opts = ContinuationOptions::default();
    let branch = continue_from_hopf(&g, "v0", 1.55e-3, 1.9e-3, &opts, &mut |_| {}).unwrap().unwrap();
    let hopf = branch.hopf.unwrap();
    let orbits: Vec<_> = branch.points.iter().filter_map(|p| p.orbit.as_ref().map(|o| (p.param, o))).collect();
    assert!(orbits.len() > 5);
    // Subcritical: the orbits without stick lie above the Hopf point and are
    // unstable. The located grazing points are left out: there the monodromy jumps
    // (3.59 from the sliding side, 0.11 from the sticking side), so the computed
    // multipliers of an orbit at the graze are either one-sided limit.
    let slip: Vec<_> = branch
        .points
        .iter()
        .filter(|p| p.point_type.is_none())
        .filter_map(|p| p.orbit.as_ref().map(|o| (p.param, o)))
        .filter(|(_, o)| o.stick_time == 0.0)
        .collect();
    assert!(slip.len() > 5);
    for (p, o) in &slip {
        assert!(*p > hopf && !o.stable(), "v0 {p}: stable {}", o.stable());
    }
    // Where they end, the stable stick-slip orbit ends too.
    let top = slip.iter().map(|(p, _)| *p).fold(0.0, f64::max);
    assert!((1.7e-3..1.8e-3).contains(&top), "{top}");
    let below = periodic_orbit(&g.with("v0", top * (1.0 - 1e-3)), None, None, &ShootingOptions::default()).unwrap();
    assert!(below.stable() && below.stick_time > 0.0);
    let sh = ShootingOptions::default();
    let persist = |v: f64| forward_check(&g, "v0", v, &below.state, below.period, 400.0, &sh).unwrap().persists;
    assert!(persist(top * (1.0 - 1e-3)) && !persist(top * (1.0 + 1e-3)));
}

/// Phase II with the cutting factor held (`ramp=hold`, rigid contact): steady
/// grinding loses stability at a Hopf point of the three-mass model. The
/// reference is the Hurwitz determinant `Δ5 = 0` of the characteristic sextic
/// `det(M s² + C s + K)`, expanded here by polynomial arithmetic (table,
/// workpiece, wheel; `C` has the friction slope `S'(v0)` on the table and the
/// cutting slope `r F_st'(v0)` between workpiece and wheel, with `F_st` from
/// eq. 3 of the paper evaluated literally by `paper_force_mm`), its root in v0
/// bisected. The one-degree-of-freedom estimate `c1 + S' + r F_st' = 0` of
/// docs/results.md (0.864 mm/s at r = 0.063) must be close but is not the
/// reference.
#[test]
fn held_ramp_hopf_point_matches_the_hurwitz_determinant() {
    use stickslip_models::grinder::cutting::paper_force_mm;
    use stickslip_models::grinder::params::CuttingConstants;
    let g = spec("grinder", &[("phase", "2"), ("ramp", "hold"), ("t1", "0"), ("formulation", "rigid")]);
    let h = locate_stability_change(&g, "v0", 3e-4, 1.5e-3, 20).unwrap().unwrap();
    assert!(h.hopf && h.frequency > 0.0);
    let num = |k: &str| g.number(k).unwrap();
    let (m1, m2, m4) = (num("m1"), num("m2"), num("m4"));
    let (c1, c2, c4, k1, k2, k4) = (num("c1"), num("c2"), num("c4"), num("k1"), num("k2"), num("k4"));
    let (ab, f0, r) = (num("fric_a") * num("fric_b") * 1e3, num("f0"), num("ramp_level"));
    let cut = CuttingConstants::default();
    let p = 2.0 * cut.eps - 1.0;
    let kc = paper_force_mm(1.0, &cut); // N at 1 mm/s
    let delta5 = |v: f64| {
        let slope = -f0 * ab / (1.0 + ab * v).powi(2);
        let cc = r * p * kc * (v * 1e3).powf(p - 1.0) * 1e3; // d F_st / d v, N s/m
        let q = |m: f64, c: f64, k: f64| vec![k, c, m]; // k + c s + m s², ascending
        let e = [
            [q(m1, c1 + c2 + slope, k1 + k2), q(0.0, -c2, -k2), q(0.0, 0.0, 0.0)],
            [q(0.0, -c2, -k2), q(m2, c2 + cc, k2), q(0.0, -cc, 0.0)],
            [q(0.0, 0.0, 0.0), q(0.0, -cc, 0.0), q(m4, cc + c4, k4)],
        ];
        let det = sub(
            &add(&mul(&e[0][0], &sub(&mul(&e[1][1], &e[2][2]), &mul(&e[1][2], &e[2][1]))), &{
                let t = sub(&mul(&e[1][2], &e[2][0]), &mul(&e[1][0], &e[2][2]));
                mul(&e[0][1], &t)
            }),
            &mul(&e[0][2], &sub(&mul(&e[1][1], &e[2][0]), &mul(&e[1][0], &e[2][1]))),
        );
        // Descending coefficients a0 s^6 + ... + a6; Hurwitz matrix H_ij = a_(2j-i).
        let a: Vec<f64> = det.iter().rev().copied().collect();
        let n = a.len() - 1;
        assert_eq!(n, 6);
        let coef = |k: i64| if (0..=n as i64).contains(&k) { a[k as usize] } else { 0.0 };
        let mut hm: Vec<Vec<f64>> = (1..n as i64).map(|i| (1..n as i64).map(|j| coef(2 * j - i)).collect()).collect();
        determinant(&mut hm)
    };
    let (mut lo, mut hi) = (3e-4, 1.5e-3);
    assert!(delta5(lo) * delta5(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if delta5(mid) * delta5(lo) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    assert!((h.value / lo - 1.0).abs() < 1e-10, "{} vs Hurwitz {lo}", h.value);
    assert!((h.value - 0.864e-3).abs() < 0.05e-3, "{}", h.value);
    assert!(steady_sliding(&g.with("v0", 1.1 * h.value)).unwrap().leading_real_part() < 0.0);
    assert!(steady_sliding(&g.with("v0", 0.9 * h.value)).unwrap().leading_real_part() > 0.0);
}

/// Phase II with the cutting factor held: the stick–slip orbit while grinding at
/// v0 = 0.5 mm/s (below the Hopf point) has the long-run period of a plain
/// simulation (rodas5p rtol 1e-12, 2 s ≈ 90 cycles, located on the dense output)
/// to 1e-9, and sticks as long per cycle.
#[test]
fn held_ramp_orbit_matches_the_long_run() {
    let kv = [("phase", "2"), ("ramp", "hold"), ("t1", "0"), ("formulation", "rigid"), ("v0", "5e-4")];
    let g = spec("grinder", &kv);
    let o = periodic_orbit(&g, None, None, &ShootingOptions::default()).unwrap();
    assert!(o.stable() && o.stick_time > 0.0, "{o:?}");
    let mut inst = g.build().unwrap();
    inst.t_end = 2.0;
    let run_opts = inst.default_options(1e-12);
    let run = run_model(inst, "rodas5p", run_opts, &[], false).unwrap();
    let long = cycle_summary(&run.observed).unwrap();
    assert!((long.period / o.period - 1.0).abs() < 1e-9, "{} vs {}", long.period, o.period);
    assert!((long.stick_time / o.stick_time - 1.0).abs() < 1e-8, "{} vs {}", long.stick_time, o.stick_time);
}

/// Phase II with the cutting factor held at 0.063 (rigid contact): unlike phase
/// I, the branch from the (subcritical) Hopf point of steady grinding turns at a
/// smooth fold above it, where the largest non-trivial Floquet multiplier passes
/// through +1 (the defining property of a fold of cycles, checked on the located
/// point); below the fold the orbits are stable and slide throughout, down to a
/// grazing below the Hopf point where they start to stick. The fold is checked
/// independently by forward runs started on the last stable orbit: the
/// oscillation keeps its amplitude 0.1 % below the fold and decays 0.1 % above.
#[test]
fn held_ramp_branch_folds_smoothly_above_the_hopf_point() {
    use stickslip_models::orbits::continuation::{continue_from_hopf, ContinuationOptions, PointType};
    use stickslip_models::orbits::shooting::forward_check;
    let g = spec("grinder", &[("phase", "2"), ("ramp", "hold"), ("t1", "0"), ("formulation", "rigid")]);
    let branch =
        continue_from_hopf(&g, "v0", 8e-4, 9e-4, &ContinuationOptions::default(), &mut |_| {}).unwrap().unwrap();
    let (hopf, fold) = (branch.hopf.unwrap(), branch.fold.unwrap());
    assert!(hopf < fold && fold < 1.01 * hopf, "hopf {hopf}, fold {fold}");
    let at_fold = branch.points.iter().find(|p| p.point_type == Some(PointType::Fold)).unwrap();
    let m = at_fold.orbit.as_ref().unwrap().multiplier_max;
    assert!((m - 1.0).abs() < 1e-2, "largest multiplier at the fold {m}");
    let grazing = branch.grazing.unwrap();
    assert!(grazing < hopf, "grazing {grazing}, hopf {hopf}");
    for p in branch.points.iter().filter(|p| p.point_type.is_none()) {
        let o = p.orbit.as_ref().unwrap();
        if p.param > hopf {
            continue; // both sides of the fold: stable and unstable orbits
        }
        assert!(o.stable(), "v0 {}: multiplier {}", p.param, o.multiplier_max);
        assert_eq!(o.stick_time > 0.0, p.param < grazing, "v0 {}: stick {}", p.param, o.stick_time);
    }
    let last_stable = branch
        .points
        .iter()
        .filter_map(|p| p.orbit.as_ref().filter(|o| o.stable() && p.point_type.is_none()).map(|o| (p.param, o)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap()
        .1;
    let sh = ShootingOptions::default();
    let check = |v: f64| forward_check(&g, "v0", v, &last_stable.state, last_stable.period, 400.0, &sh).unwrap();
    let (below, above) = (check(fold * (1.0 - 1e-3)), check(fold * (1.0 + 1e-3)));
    assert!(below.persists && below.stick_fraction == 0.0, "{below:?}");
    assert!(!above.persists && above.amplitude < 0.2 * above.amplitude_start, "{above:?}");
}

/// Stick durations of the last `k` complete sticks of a forward run from rest
/// (rodas5p, rtol 1e-9, to `t_end`).
fn last_sticks(s: &ModelSpec, t_end: f64, k: usize) -> Vec<f64> {
    use stickslip_models::contact::ContactMode;
    let mut inst = s.build().unwrap();
    inst.t_end = t_end;
    let opts = inst.default_options(1e-9);
    let run = run_model(inst, "rodas5p", opts, &[], false).unwrap();
    let mut sticks = Vec::new();
    let mut entered = None;
    for sw in &run.switches {
        if sw.to == ContactMode::Stick {
            entered = Some(sw.t);
        } else if let (ContactMode::Stick, Some(t)) = (sw.from, entered.take()) {
            sticks.push(sw.t - t);
        }
    }
    assert!(sticks.len() > k, "{} sticks", sticks.len());
    sticks[sticks.len() - k..].to_vec()
}

/// A real period doubling. The grinder with a heavy workpiece on a soft, weakly
/// damped chuck (`m2 = 208 kg`, `k2 = 5e6 N/m`, `c2 = 100 N s/m`: two masses
/// alike, the second mode weakly coupled) has a stick–slip orbit that loses its
/// stability as `v0` falls through about 0.72 mm/s, a real multiplier passing
/// through −1. The continuation must locate it with a multiplier at −1. The
/// expected behaviour on either side comes from outside the continuation:
/// shooting finds a real multiplier below −1 at 0.70 mm/s and every non-trivial
/// one inside the unit circle at 0.75 mm/s, and plain forward runs from rest
/// (6 s, about 260 cycles) settle onto cycles whose stick durations alternate 2 %
/// below the located point (a period-2 orbit: equal every other cycle) and are
/// all equal 5 % above it.
#[test]
fn period_doubling_is_located_where_forward_runs_start_to_alternate() {
    use stickslip_models::orbits::continuation::{continue_branch, ContinuationOptions, PointType};
    let g = spec("grinder", &[("m2", "208"), ("k2", "5e6"), ("c2", "100"), ("t_end", "3")]);
    let branch = continue_branch(&g, "v0", 7.6e-4, 6.9e-4, &ContinuationOptions::default(), &mut |_| {}).unwrap();
    let pd = branch.period_doubling.unwrap();
    assert!(pd > 7.0e-4 && pd < 7.5e-4, "period doubling at {pd}");
    let at = branch.points.iter().find(|p| p.point_type == Some(PointType::PeriodDoubling)).unwrap();
    let m = &at.orbit.as_ref().unwrap().multipliers;
    assert!(m.iter().any(|mu| (mu[0] + 1.0).hypot(mu[1]) < 1e-3), "multipliers at the point {m:?}");
    let sh = ShootingOptions::default();
    let below = periodic_orbit(&g.with("v0", 7e-4), None, None, &sh).unwrap();
    assert!(below.multipliers.iter().any(|mu| mu[0] < -1.0 && mu[1].abs() < 1e-9), "{:?}", below.multipliers);
    let above = periodic_orbit(&g.with("v0", 7.5e-4), None, None, &sh).unwrap();
    assert!(above.stable(), "{:?}", above.multipliers);
    let rel = |a: f64, b: f64| (a - b).abs() / a.max(b);
    let d = last_sticks(&g.with("v0", 0.98 * pd), 6.0, 10);
    for w in d.windows(3) {
        assert!(rel(w[0], w[1]) > 1e-2 && rel(w[0], w[2]) < 1e-5, "below: not period 2: {d:?}");
    }
    let d = last_sticks(&g.with("v0", 1.05 * pd), 6.0, 10);
    for w in d.windows(2) {
        assert!(rel(w[0], w[1]) < 1e-5, "above: not period 1: {d:?}");
    }
}

fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    (0..a.len().max(b.len())).map(|i| a.get(i).unwrap_or(&0.0) + b.get(i).unwrap_or(&0.0)).collect()
}

fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    add(a, &b.iter().map(|x| -x).collect::<Vec<_>>())
}

fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut c = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            c[i + j] += x * y;
        }
    }
    c
}

/// Determinant by Gaussian elimination with partial pivoting (destroys `m`).
fn determinant(m: &mut [Vec<f64>]) -> f64 {
    let n = m.len();
    let mut det = 1.0;
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs())).unwrap();
        if m[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            m.swap(p, k);
            det = -det;
        }
        det *= m[k][k];
        for i in k + 1..n {
            let f = m[i][k] / m[k][k];
            for j in k..n {
                m[i][j] -= f * m[k][j];
            }
        }
    }
    det
}
