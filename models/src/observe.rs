//! What a run of a catalog model records besides its samples, located on the dense
//! output and so independent of the output grid: the extrema of the sliding
//! velocity (roots of its derivative, the acceleration the RHS gives), crossings of
//! chosen velocity levels, the state at chosen times, the state after every switch,
//! and the energy account.
//!
//! [`RunObserver`] is the `stickslip_solvers::Monitor` that collects them; [`run`]
//! drives a stepper with it and returns the [`Observed`] record, from which the
//! cycle summary (`crate::contact::cycle_summary`) and the classification of the
//! motion (`crate::motion`) are computed.

use crate::contact::{ContactMode, Model, SlidingBody};
use crate::energy::Energy;
use stickslip_solvers::{
    run_hybrid_observed, Direction, Extrema, HybridOptions, HybridRun, Monitor, MonitorLog, Result as SolverResult,
    Stepper, Trajectory,
};

/// The monitor of a catalog-model run. Root functions, in order: the maximum and
/// minimum of the sliding velocity (if the model has a sliding body), then
/// `v - level` for each level, then `t - mark` for each mark time. Integrands: the
/// input and the dissipated power (if the model has an energy account).
#[derive(Debug, Clone)]
pub struct RunObserver {
    body: Option<SlidingBody>,
    extrema: Option<Extrema>,
    levels: Vec<f64>,
    marks: Vec<f64>,
    energy: bool,
    start: Option<(f64, Vec<f64>, ContactMode, f64)>,
}

impl RunObserver {
    /// The observer for `model`, recording crossings of the sliding velocity through
    /// `levels` and the state at the times `marks` (each strictly inside the run).
    ///
    /// # Errors
    /// A sliding velocity whose derivative the RHS does not give (not expected for
    /// a catalog model).
    pub fn new<M: Model + ?Sized>(model: &M, levels: &[f64], marks: &[f64]) -> SolverResult<Self> {
        let body = model.sliding_body();
        let extrema = body.map(|b| Extrema::new(model, &[b.velocity])).transpose()?;
        let levels = if body.is_some() { levels.to_vec() } else { Vec::new() };
        Ok(Self { body, extrema, levels, marks: marks.to_vec(), energy: model.energy_account().is_some(), start: None })
    }

    /// An observer that records nothing (no extrema, crossings, marks or energy): for
    /// runs whose summary is not wanted, such as the timed repetitions of
    /// `work-precision`, whose summary figures are output and not timed. The steps of a
    /// run do not depend on its observer.
    #[must_use]
    pub fn silent() -> Self {
        Self { body: None, extrema: None, levels: Vec::new(), marks: Vec::new(), energy: false, start: None }
    }

    fn n_extrema(&self) -> usize {
        if self.extrema.is_some() {
            2
        } else {
            0
        }
    }

    /// The record of a finished run: `run` and `log` from the driver, the model as
    /// it is at the end and the final state.
    #[must_use]
    pub fn finish<M: Model + ?Sized>(
        self,
        run: &HybridRun<ContactMode>,
        log: &MonitorLog,
        model: &M,
        y_end: &[f64],
    ) -> Observed {
        let n = y_end.len();
        let ne = self.n_extrema();
        let (t0, y0, mode0, e0) = self.start.unwrap_or((run.t_final, y_end.to_vec(), model.mode(), 0.0));
        let t_end = run.t_final;
        let pick = |lo: usize, hi: usize| {
            let mut tr = Trajectory::new(n);
            let mut which = Vec::new();
            for k in 0..log.which.len() {
                if (lo..hi).contains(&log.which[k]) {
                    tr.push(log.roots.t[k], log.roots.state(k));
                    which.push(log.which[k] - lo);
                }
            }
            (tr, which)
        };
        let (maxima, _) = pick(0, ne.min(1));
        let (minima, _) = pick(ne.min(1), ne);
        let nl = self.levels.len();
        let (crossings, level_of) = pick(ne, ne + nl);
        let (marks, _) = pick(ne + nl, ne + nl + self.marks.len());
        let energy = model
            .energy_account()
            .filter(|_| self.energy)
            .map(|acc| Energy::new(log.integrals[0], log.integrals[1], e0, acc.stored(t_end, y_end)));
        Observed {
            body: self.body,
            t0,
            y0,
            mode0,
            t_end,
            y_end: y_end.to_vec(),
            switches: run.switches.iter().map(|s| (s.t, s.from, s.to)).collect(),
            switch_states: run.switch_states.clone(),
            maxima,
            minima,
            levels: self.levels,
            crossings,
            level_of,
            marks,
            energy,
        }
    }
}

impl<M: Model + ?Sized> Monitor<M> for RunObserver {
    fn root_count(&self) -> usize {
        self.n_extrema() + self.levels.len() + self.marks.len()
    }

    fn eval_roots(&mut self, model: &M, t: f64, y: &[f64], g: &mut [f64]) {
        let ne = self.n_extrema();
        if let Some(ex) = &mut self.extrema {
            ex.eval_roots(model, t, y, &mut g[..ne]);
        }
        let (gl, gm) = g[ne..].split_at_mut(self.levels.len());
        if let Some(b) = self.body {
            for (gi, level) in gl.iter_mut().zip(&self.levels) {
                *gi = y[b.velocity] - level;
            }
        }
        for (gi, mark) in gm.iter_mut().zip(&self.marks) {
            *gi = t - mark;
        }
    }

    fn root_direction(&self, i: usize) -> Direction {
        let ne = self.n_extrema();
        if i < ne {
            if i == 0 {
                Direction::Falling
            } else {
                Direction::Rising
            }
        } else if i < ne + self.levels.len() {
            Direction::Both
        } else {
            Direction::Rising
        }
    }

    fn integrand_count(&self) -> usize {
        if self.energy {
            2
        } else {
            0
        }
    }

    fn eval_integrands(&mut self, model: &M, t: f64, y: &[f64], q: &mut [f64]) {
        if let Some(acc) = model.energy_account() {
            let p = acc.power(t, y);
            q[0] = p.input;
            q[1] = p.dissipated;
        }
    }

    fn begin(&mut self, model: &M, t: f64, y: &[f64]) {
        let e0 = model.energy_account().map_or(0.0, |a| a.stored(t, y));
        self.start = Some((t, y.to_vec(), model.mode(), e0));
    }
}

/// Everything located during a run of a catalog model.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// The sliding body's components (None for models without friction contact).
    pub body: Option<SlidingBody>,
    /// Initial time.
    pub t0: f64,
    /// Initial state, after the model chose its initial mode and projected onto it.
    pub y0: Vec<f64>,
    /// The initial mode.
    pub mode0: ContactMode,
    /// Time reached.
    pub t_end: f64,
    /// The state there.
    pub y_end: Vec<f64>,
    /// Every switch: time, mode before, mode after.
    pub switches: Vec<(f64, ContactMode, ContactMode)>,
    /// The state after each switch.
    pub switch_states: Trajectory,
    /// Located maxima of the sliding velocity (time and state).
    pub maxima: Trajectory,
    /// Located minima of the sliding velocity.
    pub minima: Trajectory,
    /// The velocity levels whose crossings were located.
    pub levels: Vec<f64>,
    /// Located crossings of the levels, in time order ...
    pub crossings: Trajectory,
    /// ... and the index into `levels` of each.
    pub level_of: Vec<usize>,
    /// The state at each mark time reached.
    pub marks: Trajectory,
    /// The energy account (None for models without one).
    pub energy: Option<Energy>,
}

impl Observed {
    /// The state at `t` if it is the start, the end, or (to a few ulps, as located)
    /// a mark or a switch time.
    #[must_use]
    pub fn state_at(&self, t: f64) -> Option<&[f64]> {
        if t == self.t0 {
            return Some(&self.y0);
        }
        if t == self.t_end {
            return Some(&self.y_end);
        }
        let tol = 32.0 * f64::EPSILON * t.abs();
        let find = |tr: &'_ Trajectory| tr.t.iter().rposition(|&x| (x - t).abs() <= tol);
        if let Some(k) = find(&self.marks) {
            return Some(self.marks.state(k));
        }
        find(&self.switch_states).map(|k| self.switch_states.state(k))
    }

    /// The mode in force just after time `t`.
    #[must_use]
    pub fn mode_after(&self, t: f64) -> ContactMode {
        self.switches.iter().rev().find(|s| s.0 <= t).map_or(self.mode0, |s| s.2)
    }

    /// Smallest and largest sliding velocity over `[a, b]`: over the located extrema,
    /// the states after switches, the marks and the ends that lie in it (the
    /// velocity is monotonic between consecutive ones of these). `None` without a
    /// sliding body or a located point in `[a, b]`.
    #[must_use]
    pub fn velocity_range(&self, a: f64, b: f64) -> Option<(f64, f64)> {
        let iv = self.body?.velocity;
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let mut see = |t: f64, y: &[f64]| {
            if t >= a && t <= b {
                lo = lo.min(y[iv]);
                hi = hi.max(y[iv]);
            }
        };
        for tr in [&self.maxima, &self.minima, &self.switch_states, &self.marks] {
            for k in 0..tr.len() {
                see(tr.t[k], tr.state(k));
            }
        }
        see(self.t0, &self.y0);
        see(self.t_end, &self.y_end);
        lo.is_finite().then_some((lo, hi))
    }

    /// Half the peak-to-peak range of the sliding velocity over `[a, b]`
    /// ([`velocity_range`](Observed::velocity_range)); 0 where that has none.
    #[must_use]
    pub fn velocity_amplitude(&self, a: f64, b: f64) -> f64 {
        self.velocity_range(a, b).map_or(0.0, |(lo, hi)| 0.5 * (hi - lo))
    }

    /// Time spent in `mode` within `[a, b]`, from the switch times.
    #[must_use]
    pub fn time_in(&self, mode: ContactMode, a: f64, b: f64) -> f64 {
        let mut total = 0.0;
        let mut from = self.t0;
        let mut current = self.mode0;
        for &(t, _, to) in self.switches.iter().chain(std::iter::once(&(self.t_end, self.mode0, self.mode0))) {
            if current == mode {
                total += (t.min(b) - from.max(a)).max(0.0);
            }
            from = t;
            current = to;
        }
        total
    }

    /// Time within `[a, b]` during which `|v| <= level`, where `levels` holds
    /// `level` and `-level` (indices `up` and `down`): from the located crossings and
    /// the velocity at `a` (which must be a located point, see [`Observed::state_at`]).
    #[must_use]
    pub fn time_within(&self, up: usize, down: usize, a: f64, b: f64) -> Option<f64> {
        let iv = self.body?.velocity;
        let v = self.state_at(a)?[iv];
        let (top, bottom) = (self.levels[up], self.levels[down]);
        let (mut below_top, mut above_bottom) = (v <= top, v >= bottom);
        let mut total = 0.0;
        let mut from = a;
        let crossings = (0..self.crossings.len()).filter(|&k| self.crossings.t[k] > a && self.crossings.t[k] <= b);
        for k in crossings.chain(std::iter::once(usize::MAX)) {
            let t = if k == usize::MAX { b } else { self.crossings.t[k] };
            if below_top && above_bottom {
                total += t - from;
            }
            from = t;
            if k != usize::MAX {
                if self.level_of[k] == up {
                    below_top = !below_top;
                } else if self.level_of[k] == down {
                    above_bottom = !above_bottom;
                }
            }
        }
        Some(total)
    }
}

/// Runs `stepper` to `t_end` through the hybrid driver, sampling at `sample_times`
/// and observing with `observer`; returns the driver's run and the record.
///
/// # Errors
/// The driver's errors (solver failures with the time reached).
pub fn run<S>(
    stepper: &mut S,
    t_end: f64,
    sample_times: &[f64],
    opts: &HybridOptions,
    mut observer: RunObserver,
) -> SolverResult<(HybridRun<ContactMode>, Observed)>
where
    S: Stepper + ?Sized,
    S::Problem: Model,
{
    let (run, log) = run_hybrid_observed(stepper, t_end, sample_times, opts, &mut observer)?;
    let obs = observer.finish(&run, &log, stepper.problem(), stepper.y());
    Ok((run, obs))
}
