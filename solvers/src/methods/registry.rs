//! Method names (as used on the command line) to constructors: the one place
//! that lists the methods. Adding a tableau-based method is one line here.

use crate::error::{Result, SolverError};
use crate::methods::bdf::{Bdf, BDF_INFO};
#[cfg(feature = "diffsol")]
use crate::methods::diffsol::{self, DiffsolMethod};
use crate::methods::erk::{dopri5::DOPRI5, tsit5::TSIT5, Erk, ErkTableau};
use crate::methods::radau5::{Radau5, RADAU5_INFO};
use crate::methods::rosenbrock::{rodas4::RODAS4, rodas5p::RODAS5P, ros3p::ROS3P, Rosenbrock, RosenbrockTableau};
use crate::options::Options;
use crate::problem::OdeProblem;
use crate::stepper::Stepper;

/// What a registered method is, for listings and for choosing a driver.
#[derive(Debug, Clone, Copy)]
pub struct MethodInfo {
    /// Registered name.
    pub name: &'static str,
    /// Family ("rosenbrock", "erk", "bdf", ...).
    pub family: &'static str,
    /// Classical order.
    pub order: usize,
    /// Dense output order (0 = none).
    pub dense_order: usize,
    /// Accepts a singular mass matrix (index-1 DAE).
    pub dae: bool,
    /// One line on what it is.
    pub summary: &'static str,
}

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

static METHODS: &[Entry] = &[
    rosenbrock(&ROS3P, "ROS3P, A-stable Rosenbrock 3(2) (Lang & Verwer)"),
    rosenbrock(&RODAS4, "RODAS4 (Hairer-Wanner), stiffly accurate, L-stable Rosenbrock 4(3)"),
    rosenbrock(&RODAS5P, "Rodas5P (Steinebach 2023), stiffly accurate, L-stable Rosenbrock 5(4)"),
    Entry { info: RADAU5_INFO, kind: Kind::Radau5 },
    Entry { info: BDF_INFO, kind: Kind::Bdf },
    erk(&DOPRI5, "Dormand-Prince 5(4), FSAL, non-stiff reference"),
    erk(&TSIT5, "Tsitouras 5(4), FSAL"),
    #[cfg(feature = "diffsol")]
    diffsol(
        DiffsolMethod::Bdf,
        "diffsol's variable-order BDF (adapter over the diffsol crate; backend nalgebra, or faer with --solver diffsol.backend=faer)",
    ),
    #[cfg(feature = "diffsol")]
    diffsol(
        DiffsolMethod::Esdirk34,
        "diffsol's ESDIRK34 (adapter over the diffsol crate; backend nalgebra, or faer with --solver diffsol.backend=faer)",
    ),
    #[cfg(feature = "diffsol")]
    diffsol(
        DiffsolMethod::TrBdf2,
        "diffsol's TR-BDF2 (adapter over the diffsol crate; backend nalgebra, or faer with --solver diffsol.backend=faer)",
    ),
];

/// All registered methods, in listing order.
pub fn methods() -> impl Iterator<Item = &'static MethodInfo> {
    METHODS.iter().map(|e| &e.info)
}

/// The registered method called `name`.
///
/// # Errors
/// [`SolverError::UnknownMethod`].
pub fn method_info(name: &str) -> Result<&'static MethodInfo> {
    find(name).map(|e| &e.info)
}

fn find(name: &str) -> Result<&'static Entry> {
    METHODS.iter().find(|e| e.info.name == name).ok_or_else(|| SolverError::UnknownMethod {
        name: name.to_string(),
        known: METHODS.iter().map(|e| e.info.name).collect::<Vec<_>>().join(", "),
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
