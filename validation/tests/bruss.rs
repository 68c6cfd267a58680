//! BRUSS (`stickslip_models::testset::bruss`, 400 unknowns, banded Jacobian) against a
//! reference that two method families agree on: rodas5p (Rosenbrock) and radau5
//! (collocation) at rtol 1e-11 must agree to 1e-8 relative to the largest component
//! (each is about 1e-10 from the solution; their errors are independent), and every
//! own stiff method at rtol 1e-6 with the model's default atol must end within the
//! reliability bound `100 (atol + rtol |ref|)` of it (docs/reliability.md).

use stickslip_models::{build_model, run_model};
use stickslip_solvers::registry;

fn final_state(method: &str, rtol: f64) -> Vec<f64> {
    let inst = build_model("bruss", &[]).unwrap();
    let opts = inst.default_options(rtol);
    run_model(inst, method, opts, &[], false).unwrap().final_state
}

#[test]
fn stiff_methods_agree_with_the_two_family_reference() {
    let a = final_state("rodas5p", 1e-11);
    let b = final_state("radau5", 1e-11);
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let gap = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(gap <= 1e-8 * scale, "rodas5p and radau5 differ by {gap:e} (scale {scale})");
    let methods: Vec<&str> =
        registry::methods().filter(|m| matches!(m.family, "rosenbrock" | "radau" | "bdf")).map(|m| m.name).collect();
    for method in methods {
        let y = final_state(method, 1e-6);
        let worst =
            y.iter().zip(&a).map(|(v, r)| (v - r).abs() / (100.0 * (1e-6 + 1e-6 * r.abs()))).fold(0.0, f64::max);
        eprintln!("bruss {method} rtol 1e-6: {worst:.3} bounds");
        assert!(worst <= 1.0, "{method}: {worst} bounds off");
    }
}
