//! A hybrid (multi-mode) driver over any [`Stepper`] with dense output.
//!
//! A [`HybridSystem`] is a problem whose right-hand side depends on a discrete mode
//! it holds. The current mode's guards are its [`EventSet`]; when one fires, the
//! system's [`transition`](HybridSystem::transition) picks the next mode and projects
//! the state onto it, and the driver restarts the integrator there (methods with
//! history restart at order one). Every switch is recorded, with the state after it.
//!
//! [`run_hybrid_observed`] also observes a [`Monitor`] on every step: its roots
//! (extrema, level crossings) are located on the dense output of the mode in force
//! and recorded, its integrands integrated, without changing the run.

use crate::error::{Result, SolverError};
use crate::events::{EventLocator, EventOptions, EventSet, Root};
use crate::integrate::Trajectory;
use crate::monitor::{Monitor, MonitorLocator, MonitorLog};
use crate::options::validate_interval;
use crate::problem::OdeProblem;
use crate::stepper::Stepper;

/// What a guard crossing leads to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition<M> {
    /// Continue in mode `to` from the projected state (may equal the old mode). For a
    /// system of several contacts `to` is the new mode of contact 0; the driver reads
    /// every contact's new mode from [`HybridSystem::contact_mode`].
    Switch(M),
    /// Nothing changes (a guard that only reports); integration goes on without restart.
    Continue,
    /// End the run here.
    Stop,
}

/// A problem with discrete modes; the guards of the current mode are its events.
pub trait HybridSystem: OdeProblem + EventSet {
    /// The discrete mode (of one contact).
    type Mode: Copy + PartialEq + std::fmt::Debug;

    /// The current mode (of contact 0, for a system of several contacts).
    fn mode(&self) -> Self::Mode;

    /// The number of contacts: parts of the system that switch independently, each
    /// with a mode of its own (a chain of blocks, each sticking or slipping). The
    /// discrete state is the vector of their modes; one for most systems.
    fn contact_count(&self) -> usize {
        1
    }

    /// The current mode of contact `k < contact_count()`.
    fn contact_mode(&self, k: usize) -> Self::Mode {
        debug_assert_eq!(k, 0, "a system of one contact");
        self.mode()
    }

    /// Chooses the mode consistent with the initial point and may project `y` onto it.
    ///
    /// # Errors
    /// An initial state that no mode accepts.
    fn initialize(&mut self, t: f64, y: &mut [f64]) -> Result<()>;

    /// Reacts to the guards `fired` at `(t, y)`: sets the new mode and projects `y`
    /// onto it (for stick: the sliding velocity exactly zero).
    ///
    /// # Errors
    /// A state from which no mode can continue.
    fn transition(&mut self, t: f64, y: &mut [f64], fired: &[usize]) -> Result<Transition<Self::Mode>>;

    /// The Jacobian of the current mode's vector field with every column exact, for
    /// the variational equation (`crate::variational`) into a zeroed `jac`. The
    /// Jacobian given to integrators may drop columns that only multiply zero stage
    /// increments (frozen components in stick), which a sensitivity does not allow;
    /// returns `false` if the system has none, and central differences are used.
    fn flow_jacobian(&self, t: f64, y: &[f64], jac: &mut crate::linalg::DenseMatrix) -> bool {
        let _ = (t, y, jac);
        false
    }
}

/// One recorded mode switch (of one contact: contacts that switch together at one
/// event are recorded one after the other, with the same time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeSwitch<M> {
    /// Time of the switch.
    pub t: f64,
    /// The contact that switched ([`HybridSystem::contact_mode`]; 0 for a system of
    /// one contact).
    pub contact: usize,
    /// Mode before.
    pub from: M,
    /// Mode after.
    pub to: M,
}

/// Options of the hybrid driver.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridOptions {
    /// Event location settings (including the Zeno guard).
    pub events: EventOptions,
    /// Also record the state just after every switch in the samples.
    pub sample_switches: bool,
    /// Record the state just after every switch ([`HybridRun::switch_states`]); a
    /// system of many contacts switches often and each record is a whole state, so
    /// such runs may leave it off (memory then stays linear in the size).
    pub switch_states: bool,
}

impl Default for HybridOptions {
    fn default() -> Self {
        Self { events: EventOptions::default(), sample_switches: true, switch_states: true }
    }
}

/// The result of a hybrid run.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridRun<M> {
    /// States at the requested sample times (and at switches if asked for).
    pub samples: Trajectory,
    /// The mode in force at each sample.
    pub sample_modes: Vec<M>,
    /// Every mode switch, in time order (a restart in the same modes is recorded as a
    /// switch of the contact of the first guard that fired, with `from == to`).
    pub switches: Vec<ModeSwitch<M>>,
    /// The state just after each switch (projected onto the new mode), in the order
    /// of `switches` (repeated for contacts that switched at the same event); empty
    /// unless [`HybridOptions::switch_states`].
    pub switch_states: Trajectory,
    /// Time reached (`t_end`, or earlier if a transition stopped the run).
    pub t_final: f64,
    /// Evaluations of the guard functions (each evaluates the whole set of the
    /// current mode; CVODE's `nge`): the event locator's, plus the method's own
    /// checks of rejected steps ([`Stats::guard_evals`](crate::Stats)).
    pub event_evals: usize,
}

/// Integrates a hybrid system from the stepper's current point to `t_end`, sampling
/// the dense output at the increasing `sample_times` (those before the start are
/// skipped). Works with every method that has dense output.
///
/// # Errors
/// [`SolverError::NoDenseOutput`], an invalid interval, solver failures (with the
/// time reached) and [`SolverError::Zeno`].
pub fn run_hybrid<S>(
    stepper: &mut S,
    t_end: f64,
    sample_times: &[f64],
    opts: &HybridOptions,
) -> Result<HybridRun<<S::Problem as HybridSystem>::Mode>>
where
    S: Stepper + ?Sized,
    S::Problem: HybridSystem,
{
    run_hybrid_observed(stepper, t_end, sample_times, opts, &mut ()).map(|(run, _)| run)
}

/// [`run_hybrid`] observing `monitor` on every step (from the initial point, after
/// the system's [`initialize`](HybridSystem::initialize), to the end): its roots are
/// located and its integrands integrated on the dense output, piece by piece
/// between switches, in the mode in force there; the run itself is the same as
/// without the monitor (a monitor with no functions costs nothing).
///
/// # Errors
/// As [`run_hybrid`].
pub fn run_hybrid_observed<S, Mon>(
    stepper: &mut S,
    t_end: f64,
    sample_times: &[f64],
    opts: &HybridOptions,
    monitor: &mut Mon,
) -> Result<(HybridRun<<S::Problem as HybridSystem>::Mode>, MonitorLog)>
where
    S: Stepper + ?Sized,
    S::Problem: HybridSystem,
    Mon: Monitor<S::Problem> + ?Sized,
{
    if !stepper.has_dense_output() {
        return Err(SolverError::NoDenseOutput(stepper.method_name()));
    }
    let t0 = stepper.t();
    validate_interval(t0, t_end)?;
    let n = stepper.y().len();
    let mut y = stepper.y().to_vec();
    let mode_before = stepper.problem().mode();
    stepper.problem_mut().initialize(t0, &mut y)?;
    // Restart only if the initial mode or state changed (keeps smooth runs identical
    // to plain integration, statistics included).
    if stepper.problem().mode() != mode_before || y.as_slice() != stepper.y() {
        stepper.reinit(t0, &y)?;
    }
    stepper.set_stop_time(Some(t_end));
    let mut locator = EventLocator::new(stepper.problem().event_count(), n, opts.events.clone())?;
    locator.start(stepper.problem(), t0, stepper.y());
    let mut watch = MonitorLocator::new(monitor.root_count(), monitor.integrand_count(), n, &opts.events)?;
    monitor.begin(stepper.problem(), t0, stepper.y());
    watch.start(monitor, stepper.problem(), t0, stepper.y());

    let mut run = HybridRun {
        samples: Trajectory::new(n),
        sample_modes: Vec::new(),
        switches: Vec::new(),
        switch_states: Trajectory::new(n),
        t_final: t0,
        event_evals: 0,
    };
    let guard_evals_before = stepper.stats().guard_evals;
    let mut next = sample_times.partition_point(|&t| t < t0);
    let mut buf = vec![0.0; n];
    let mut modes_before = Vec::new();
    while stepper.t() < t_end {
        stepper.step()?;
        loop {
            let root = locator.check(&*stepper, stepper.problem())?;
            let t_hi = root.as_ref().map_or(stepper.t(), |r| r.t);
            watch.observe(&*stepper, monitor, t_hi)?;
            // Samples inside this (possibly cut) step, from the current mode's dense output.
            while next < sample_times.len() && sample_times[next] <= t_hi {
                let ts = sample_times[next];
                if ts == stepper.t() {
                    buf.copy_from_slice(stepper.y());
                } else {
                    stepper.interpolate(ts, &mut buf)?;
                }
                run.samples.push(ts, &buf);
                run.sample_modes.push(stepper.problem().mode());
                next += 1;
            }
            let Some(Root { t, fired, mut y }) = root else { break };
            let from = stepper.problem().mode();
            let contacts = stepper.problem().contact_count();
            let first_contact = fired.first().map_or(0, |&i| stepper.problem().event_contact(i));
            if contacts > 1 {
                modes_before.clear();
                modes_before.extend((0..contacts).map(|k| stepper.problem().contact_mode(k)));
            }
            match stepper.problem_mut().transition(t, &mut y, &fired)? {
                Transition::Continue => continue,
                Transition::Stop => {
                    run.t_final = t;
                    run.event_evals = locator.evaluations() + (stepper.stats().guard_evals - guard_evals_before);
                    return Ok((run, watch.into_log()));
                }
                Transition::Switch(to) => {
                    let before = run.switches.len();
                    if contacts > 1 {
                        for (k, &was) in modes_before.iter().enumerate() {
                            let now = stepper.problem().contact_mode(k);
                            if now != was {
                                run.switches.push(ModeSwitch { t, contact: k, from: was, to: now });
                            }
                        }
                    }
                    if run.switches.len() == before {
                        let from = if contacts > 1 { modes_before[first_contact] } else { from };
                        let to = if contacts > 1 { stepper.problem().contact_mode(first_contact) } else { to };
                        run.switches.push(ModeSwitch { t, contact: first_contact, from, to });
                    }
                    if opts.switch_states {
                        for _ in before..run.switches.len() {
                            run.switch_states.push(t, &y);
                        }
                    }
                    stepper.reinit(t, &y)?;
                    stepper.set_stop_time(Some(t_end));
                    locator.start(stepper.problem(), t, &y);
                    watch.start(monitor, stepper.problem(), t, &y);
                    if opts.sample_switches {
                        run.samples.push(t, &y);
                        run.sample_modes.push(to);
                    }
                    break;
                }
            }
        }
    }
    run.t_final = stepper.t();
    run.event_evals = locator.evaluations() + (stepper.stats().guard_evals - guard_evals_before);
    Ok((run, watch.into_log()))
}

impl<H: HybridSystem + ?Sized> HybridSystem for Box<H> {
    type Mode = H::Mode;
    fn mode(&self) -> Self::Mode {
        (**self).mode()
    }
    fn contact_count(&self) -> usize {
        (**self).contact_count()
    }
    fn contact_mode(&self, k: usize) -> Self::Mode {
        (**self).contact_mode(k)
    }
    fn initialize(&mut self, t: f64, y: &mut [f64]) -> Result<()> {
        (**self).initialize(t, y)
    }
    fn transition(&mut self, t: f64, y: &mut [f64], fired: &[usize]) -> Result<Transition<Self::Mode>> {
        (**self).transition(t, y, fired)
    }
    fn flow_jacobian(&self, t: f64, y: &[f64], jac: &mut crate::linalg::DenseMatrix) -> bool {
        (**self).flow_jacobian(t, y, jac)
    }
}
