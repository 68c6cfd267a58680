//! Method names (as used on the command line) to constructors: the one list of the
//! methods, made from the families' tables (`rosenbrock::TABLEAUS`,
//! `erk::TABLEAUS`) and the methods that are not tableaus (radau5, bdf, the diffsol
//! adapters). A tableau-based method is one line in its family's table.

use crate::error::{Result, SolverError};
use crate::methods::bdf::{Bdf, BDF_INFO};
#[cfg(feature = "diffsol")]
use crate::methods::diffsol::{self, DiffsolMethod};
use crate::methods::erk::{self, Erk, ErkTableau};
use crate::methods::radau5::{Radau5, RADAU5_INFO};
use crate::methods::rosenbrock::{self, Rosenbrock, RosenbrockTableau};
use crate::options::Options;
use crate::problem::OdeProblem;
use crate::stepper::Stepper;
use std::sync::OnceLock;

pub use crate::methods::info::MethodInfo;

enum Kind {
    Bdf,
    Radau5,
    Rosenbrock(&'static RosenbrockTableau),
    Erk(&'static ErkTableau),
    #[cfg(feature = "diffsol")]
    Diffsol(DiffsolMethod),
}

struct Entry {
    info: MethodInfo,
    kind: Kind,
}

const fn rosenbrock(tab: &'static RosenbrockTableau, summary: &'static str) -> Entry {
    Entry {
        info: MethodInfo {
            name: tab.name,
            family: "rosenbrock",
            order: tab.order,
            dense_order: tab.dense_order,
            dae: true,
            summary,
        },
        kind: Kind::Rosenbrock(tab),
    }
}

const fn erk(tab: &'static ErkTableau, summary: &'static str) -> Entry {
    Entry {
        info: MethodInfo {
            name: tab.name,
            family: "erk",
            order: tab.order,
            dense_order: tab.dense_order,
            dae: false,
            summary,
        },
        kind: Kind::Erk(tab),
    }
}

#[cfg(feature = "diffsol")]
const fn diffsol(method: DiffsolMethod, summary: &'static str) -> Entry {
    Entry {
        info: MethodInfo {
            name: method.name(),
            family: "diffsol",
            order: method.order(),
            dense_order: method.dense_order(),
            dae: true,
            summary,
        },
        kind: Kind::Diffsol(method),
    }
}

/// The methods in listing order: Rosenbrock, Radau, BDF, explicit, diffsol.
fn entries() -> &'static [Entry] {
    static METHODS: OnceLock<Vec<Entry>> = OnceLock::new();
    METHODS.get_or_init(|| {
        let mut all: Vec<Entry> = rosenbrock::TABLEAUS.iter().map(|&(tab, summary)| rosenbrock(tab, summary)).collect();
        all.push(Entry { info: RADAU5_INFO, kind: Kind::Radau5 });
        all.push(Entry { info: BDF_INFO, kind: Kind::Bdf });
        all.extend(erk::TABLEAUS.iter().map(|&(tab, summary)| erk(tab, summary)));
        #[cfg(feature = "diffsol")]
        all.extend([
            diffsol(
                DiffsolMethod::Bdf,
                "diffsol's variable-order BDF (adapter over the diffsol crate; backend nalgebra, or faer with --solver diffsol.backend=faer)",
            ),
            diffsol(
                DiffsolMethod::Esdirk34,
                "diffsol's ESDIRK34 (adapter over the diffsol crate; backend nalgebra, or faer with --solver diffsol.backend=faer)",
            ),
            diffsol(
                DiffsolMethod::TrBdf2,
                "diffsol's TR-BDF2 (adapter over the diffsol crate; backend nalgebra, or faer with --solver diffsol.backend=faer)",
            ),
        ]);
        all
    })
}

/// All registered methods, in listing order.
pub fn methods() -> impl Iterator<Item = &'static MethodInfo> {
    entries().iter().map(|e| &e.info)
}

/// The registered method called `name`.
///
/// # Errors
/// [`SolverError::UnknownMethod`].
pub fn method_info(name: &str) -> Result<&'static MethodInfo> {
    find(name).map(|e| &e.info)
}

fn find(name: &str) -> Result<&'static Entry> {
    entries().iter().find(|e| e.info.name == name).ok_or_else(|| SolverError::UnknownMethod {
        name: name.to_string(),
        known: entries().iter().map(|e| e.info.name).collect::<Vec<_>>().join(", "),
    })
}

/// Builds the method `name` for `problem` at `(t0, y0)`.
///
/// ```
/// use stickslip_solvers::{registry, integrate_to, OdeProblem, Options, Stepper};
/// /// y' = -y², y(0) = 1: exact solution 1/(1+t).
/// struct Riccati;
/// impl OdeProblem for Riccati {
///     fn dim(&self) -> usize { 1 }
///     fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = -y[0] * y[0]; }
///     fn is_autonomous(&self) -> bool { true }
/// }
/// let mut s = registry::build("ros3p", Riccati, 0.0, &[1.0], Options::new(1e-8, 1e-10)).unwrap();
/// integrate_to(&mut s, 1.0).unwrap();
/// assert!((s.y()[0] - 0.5).abs() < 1e-6);
/// ```
///
/// # Errors
/// An unknown name, invalid options or initial state.
pub fn build<P: OdeProblem + 'static>(
    name: &str,
    problem: P,
    t0: f64,
    y0: &[f64],
    opts: Options,
) -> Result<Box<dyn Stepper<Problem = P>>> {
    let entry = find(name)?;
    Ok(match entry.kind {
        Kind::Rosenbrock(tab) => Box::new(Rosenbrock::new(problem, tab, t0, y0, opts)?),
        Kind::Erk(tab) => Box::new(Erk::new(problem, tab, t0, y0, opts)?),
        Kind::Radau5 => Box::new(Radau5::new(problem, t0, y0, opts)?),
        Kind::Bdf => Box::new(Bdf::new(problem, t0, y0, opts)?),
        #[cfg(feature = "diffsol")]
        Kind::Diffsol(method) => diffsol::build(problem, method, t0, y0, opts)?,
    })
}
