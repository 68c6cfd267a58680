//! A stiff problem from closures, solved by a method chosen by name.

use stickslip_solvers::{OdeBuilder, Output, SolveOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Robertson's chemical kinetics: stiff, three species, mass conserved.
    let ivp = OdeBuilder::new()
        .init(0.0, [1.0, 0.0, 0.0])
        .rhs(|_t, y, dy| {
            dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
            dy[2] = 3e7 * y[1] * y[1];
            dy[1] = -dy[0] - dy[2];
        })
        .autonomous()
        .build()?;

    // Any registered method by name: rodas5p, radau5, bdf, ros3p, dopri5, ...
    let opts = SolveOptions::new(1e-8, 1e-12).output(Output::Times(vec![0.4, 4.0, 40.0]));
    let sol = ivp.solve("rodas5p", 40.0, &opts)?;
    for (i, t) in sol.output.t.iter().enumerate() {
        println!("t = {t:>4}: y = {:?}", sol.output.state(i));
    }
    println!("{} steps, {} LU decompositions", sol.stats.steps, sol.stats.lu_decomps);

    // y1(40) = 0.7158270687 (Hairer & Wanner, Solving ODEs II, the ROBER problem).
    assert!((sol.y_final()[0] - 0.7158270687).abs() < 1e-6);
    Ok(())
}
