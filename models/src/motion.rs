//! The motion of a sliding body over a window at the end of a run: steady sliding,
//! stick–slip, or an oscillation without sticking (the classification behind
//! `paper-repro critical-velocity`), from located quantities only: stick time from
//! the switches (or, for a smooth friction law, from the located crossings of
//! `|v| = NEAR_REST v0`), the velocity range from the located extrema, the mean as
//! the displacement over the window. Nothing depends on an output grid.
//!
//! A run to be classified is observed with [`observer`], which asks for the state
//! at the window's start and middle and for the near-rest crossings.

use crate::contact::{ContactMode, Model};
use crate::observe::{Observed, RunObserver};
use serde::Serialize;
use stickslip_solvers::Result as SolverResult;

/// An oscillation of the velocity below this fraction of `v0` (half peak to peak)
/// counts as steady.
pub const AMP_TOL: f64 = 0.01;
/// Without sticking, an oscillation whose amplitude in the second half of the
/// window is below this fraction of that in the first half is decaying: steady.
pub const DECAY_RATIO: f64 = 0.8;
/// Without exact stick modes (a smooth friction law), the body counts as stuck
/// while `|v|` is at most this fraction of `v0`.
pub const NEAR_REST: f64 = 0.02;

/// The motion over the classification window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Class {
    /// Steady sliding (or an oscillation decaying towards it).
    Steady,
    /// The body sticks within the window.
    StickSlip,
    /// A sustained or growing oscillation without sticking.
    Oscillating,
}

impl Class {
    /// The name in outputs.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Class::Steady => "steady",
            Class::StickSlip => "stick-slip",
            Class::Oscillating => "oscillating",
        }
    }
}

/// What the classifier measured over the window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Classification {
    /// The verdict.
    pub class: Class,
    /// Half the peak-to-peak range of the velocity over the window (m/s).
    pub amplitude: f64,
    /// Smallest velocity in the window (m/s).
    pub v_min: f64,
    /// Largest velocity in the window (m/s).
    pub v_max: f64,
    /// Mean velocity over the window: displacement over duration (m/s).
    pub v_mean: f64,
    /// Fraction of the window stuck.
    pub stick_fraction: f64,
    /// Amplitude in the second half of the window over that in the first half.
    pub decay_ratio: f64,
    /// Whether sticking was read from exact stick modes (else from `|v|` near rest).
    pub exact_stick: bool,
    /// Switches into stick within the window.
    pub stick_events: usize,
}

/// The observer for a run of `model` to `t_end` to be classified over
/// `[window_start, t_end]` at feed velocity `v0`.
///
/// # Errors
/// As [`RunObserver::new`].
pub fn observer<M: Model + ?Sized>(model: &M, v0: f64, window_start: f64, t_end: f64) -> SolverResult<RunObserver> {
    let rest = NEAR_REST * v0.abs();
    RunObserver::new(model, &[rest, -rest], &[window_start, 0.5 * (window_start + t_end)])
}

/// Classifies the motion of the sliding body over `[window_start, obs.t_end]` of a
/// run observed with [`observer`] at feed velocity `v0`. `None` without a sliding
/// body or when the window's start was not reached.
#[must_use]
pub fn classify(obs: &Observed, v0: f64, window_start: f64) -> Option<Classification> {
    let body = obs.body?;
    let (a, b) = (window_start.max(obs.t0), obs.t_end);
    let mid = 0.5 * (window_start + b);
    let xa = obs.state_at(a)?[body.position];
    let span = b - a;
    let exact_stick = obs.mode0 == ContactMode::Stick || obs.switches.iter().any(|s| s.2 == ContactMode::Stick);
    let stuck = if exact_stick { obs.time_in(ContactMode::Stick, a, b) } else { obs.time_within(0, 1, a, b)? };
    let stick_events = obs.switches.iter().filter(|s| s.0 >= a && s.0 <= b && s.2 == ContactMode::Stick).count();
    let (v_min, v_max) = obs.velocity_range(a, b)?;
    let amplitude = 0.5 * (v_max - v_min);
    let (a1, a2) = (obs.velocity_amplitude(a, mid), obs.velocity_amplitude(mid, b));
    let decay_ratio = if a1 > 0.0 { a2 / a1 } else { 0.0 };
    let v_mean = if span > 0.0 { (obs.y_end[body.position] - xa) / span } else { obs.y_end[body.velocity] };
    let stick_fraction = if span > 0.0 { stuck / span } else { 0.0 };
    let class = if stuck > 0.0 || stick_events > 0 {
        Class::StickSlip
    } else if amplitude < AMP_TOL * v0.abs() || decay_ratio < DECAY_RATIO {
        Class::Steady
    } else {
        Class::Oscillating
    };
    Some(Classification {
        class,
        amplitude,
        v_min,
        v_max,
        v_mean,
        stick_fraction,
        decay_ratio,
        exact_stick,
        stick_events,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::SlidingBody;
    use stickslip_solvers::Trajectory;

    /// A smooth (no stick modes) record on `[0, 1]`, position `v0 t`, velocity
    /// extrema `v0 ± amp(t)` every 0.05 s, marks at 0.5 and 0.75 and the near-rest
    /// levels; `crossings` as `(t, level index)`.
    fn smooth(v0: f64, amp: impl Fn(f64) -> f64, crossings: &[(f64, usize)]) -> Observed {
        let mut maxima = Trajectory::new(2);
        let mut minima = Trajectory::new(2);
        for k in 1..20 {
            let t = 0.05 * k as f64;
            let tr = if k % 2 == 0 { &mut maxima } else { &mut minima };
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            tr.push(t, &[v0 * t, v0 + s * amp(t)]);
        }
        let mut marks = Trajectory::new(2);
        marks.push(0.5, &[0.5 * v0, v0]);
        marks.push(0.75, &[0.75 * v0, v0]);
        let mut cr = Trajectory::new(2);
        for &(t, _) in crossings {
            cr.push(t, &[v0 * t, 0.0]);
        }
        Observed {
            body: Some(SlidingBody { position: 0, velocity: 1, surface_speed: 0.0 }),
            t0: 0.0,
            y0: vec![0.0, v0],
            mode0: ContactMode::Smooth,
            t_end: 1.0,
            y_end: vec![v0, v0],
            switches: Vec::new(),
            switch_states: Trajectory::new(2),
            maxima,
            minima,
            levels: vec![NEAR_REST * v0, -NEAR_REST * v0],
            crossings: cr,
            level_of: crossings.iter().map(|c| c.1).collect(),
            marks,
            energy: None,
        }
    }

    /// Synthetic records with known answers: a sustained oscillation, a decaying one
    /// (amplitude ratio of the halves `e^{-2.5}` < 0.8), a tiny one (< 1% of v0), and
    /// one that dips into the near-rest band between two located crossings.
    #[test]
    fn classes_of_synthetic_records() {
        let v0 = 1e-3;
        let c = classify(&smooth(v0, |_| 0.5 * v0, &[]), v0, 0.5).unwrap();
        assert_eq!((c.class, c.exact_stick), (Class::Oscillating, false));
        assert!((c.amplitude - 0.5 * v0).abs() < 1e-15 && (c.decay_ratio - 1.0).abs() < 1e-12, "{c:?}");
        assert!((c.v_mean - v0).abs() < 1e-15 && (c.v_min - 0.5 * v0).abs() < 1e-15);
        let c = classify(&smooth(v0, |t| 0.5 * v0 * (-10.0 * t).exp(), &[]), v0, 0.5).unwrap();
        assert_eq!(c.class, Class::Steady);
        assert!(c.decay_ratio < DECAY_RATIO);
        assert_eq!(classify(&smooth(v0, |_| 1e-3 * v0, &[]), v0, 0.5).unwrap().class, Class::Steady);
        // Below the top level from 0.6 to 0.65: stuck for 0.05 s of the window [0.5, 1].
        let c = classify(&smooth(v0, |_| 0.5 * v0, &[(0.6, 0), (0.65, 0)]), v0, 0.5).unwrap();
        assert_eq!(c.class, Class::StickSlip);
        assert!((c.stick_fraction - 0.1).abs() < 1e-12, "{c:?}");
    }

    /// Exact stick: the stick fraction is the time between the located switches.
    #[test]
    fn stick_time_from_the_switches() {
        use ContactMode::{SlipPlus, Stick};
        let v0 = 1e-3;
        let mut obs = smooth(v0, |_| 0.5 * v0, &[]);
        obs.mode0 = Stick;
        obs.switches = vec![(0.1, Stick, SlipPlus), (0.55, SlipPlus, Stick), (0.7, Stick, SlipPlus)];
        for &(t, ..) in &obs.switches {
            obs.switch_states.push(t, &[v0 * t, 0.0]);
        }
        let c = classify(&obs, v0, 0.5).unwrap();
        assert_eq!((c.class, c.exact_stick, c.stick_events, c.v_min), (Class::StickSlip, true, 1, 0.0));
        assert!((c.stick_fraction - 0.3).abs() < 1e-12, "{c:?}");
    }
}
