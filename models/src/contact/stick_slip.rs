//! One frictional contact with exact stick: the rest rules, the guards and the
//! friction force of its stick and slip modes, written once for every model (the
//! belt's block, the grinder's table, each block of the Burridge–Knopoff chain).
//!
//! A contact is described by two numbers of its model's state: the *sliding
//! velocity* `w`, the body's velocity relative to the surface it slides on, and the
//! *holding force* `g`, every force on the body along the surface except friction
//! (the force the contact must hold while stuck). The body obeys `m w' = g - F`,
//! where `F` is the friction force in the mode, positive when it resists sliding in
//! `+`:
//!
//! | mode | `F` | guards (index: function, direction → next mode) |
//! |---|---|---|
//! | `stick` | `g` (`w` is exactly zero, frozen) | 0: `g - Fs` rising → `slip+`; 1: `g + Fs` falling → `slip-` |
//! | `slip±` (`s = ±1`) | `s S(s w)`, the curve continued past zero ([`FrictionLaw::branch`]) | 0: `w` through zero towards `-s` → rest rules |
//!
//! Rest rules at `w = 0` (after the model has projected `w` onto exactly zero):
//! `|g| <= Fs` → `stick`, `g > Fs` → `slip+`, `g < -Fs` → `slip-`.
//!
//! `slip+` means sliding forwards relative to the surface in every model. (The
//! belt used to name its modes by the sign of the friction force, the opposite
//! convention; it now follows this one.)

use crate::contact::friction::FrictionLaw;
use crate::contact::ContactMode;
use stickslip_solvers::Direction;

/// A stick/slip contact with a memoryless friction law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickSlip {
    /// The friction law.
    pub law: FrictionLaw,
}

/// The sign of the sliding direction of `mode`: `1.0` for the `+` modes, `-1.0` for
/// the `-` modes, `0.0` for stick and smooth.
#[must_use]
pub fn mode_sign(mode: ContactMode) -> f64 {
    match mode {
        ContactMode::SlipPlus | ContactMode::SlipPlusHeld | ContactMode::PlateauPlus => 1.0,
        ContactMode::SlipMinus | ContactMode::SlipMinusHeld | ContactMode::PlateauMinus => -1.0,
        ContactMode::Stick | ContactMode::Smooth => 0.0,
    }
}

/// `dir` for a `+` mode, mirrored for a `-` mode (`s < 0`).
#[must_use]
pub fn oriented(dir: Direction, s: f64) -> Direction {
    match (dir, s < 0.0) {
        (Direction::Rising, true) => Direction::Falling,
        (Direction::Falling, true) => Direction::Rising,
        (d, _) => d,
    }
}

impl StickSlip {
    /// Guards per contact in every mode (slip modes leave the second one constant).
    pub const GUARDS: usize = 2;

    /// A contact with friction law `law`.
    #[must_use]
    pub fn new(law: FrictionLaw) -> Self {
        Self { law }
    }

    /// The static limit `Fs`.
    #[must_use]
    pub fn static_limit(&self) -> f64 {
        self.law.static_limit()
    }

    /// The rest rules: the mode at `w = 0` under holding force `g`.
    #[must_use]
    pub fn at_rest(&self, g: f64) -> ContactMode {
        let fs = self.static_limit();
        if g > fs {
            ContactMode::SlipPlus
        } else if g < -fs {
            ContactMode::SlipMinus
        } else {
            ContactMode::Stick
        }
    }

    /// The mode at an initial point: sliding by the sign of `w`, the rest rules at
    /// `w = 0`.
    #[must_use]
    pub fn initial_mode(&self, w: f64, g: f64) -> ContactMode {
        if w > 0.0 {
            ContactMode::SlipPlus
        } else if w < 0.0 {
            ContactMode::SlipMinus
        } else {
            self.at_rest(g)
        }
    }

    /// The slip force `s S(s w)` of a slip mode of sign `s` and its derivative in `w`.
    #[must_use]
    pub fn slip_force(&self, s: f64, w: f64) -> (f64, f64) {
        let (f, df) = self.law.branch(s * w);
        (s * f, df)
    }

    /// The friction force `F` in `mode` (stick or slip) and `dF/dw` (zero in stick,
    /// where `w` is frozen).
    #[must_use]
    pub fn force(&self, mode: ContactMode, w: f64, g: f64) -> (f64, f64) {
        match mode {
            ContactMode::Stick => (g, 0.0),
            _ => self.slip_force(mode_sign(mode), w),
        }
    }

    /// The values of the guards of `mode` at `(w, g)`.
    #[must_use]
    pub fn guards(&self, mode: ContactMode, w: f64, g: f64) -> [f64; Self::GUARDS] {
        let fs = self.static_limit();
        match mode {
            ContactMode::Stick => [g - fs, g + fs],
            _ => [w, 1.0],
        }
    }

    /// The direction of guard `k` of `mode`.
    #[must_use]
    pub fn direction(mode: ContactMode, k: usize) -> Direction {
        match (mode, k) {
            (ContactMode::Stick, 0) => Direction::Rising,
            (ContactMode::Stick, _) => Direction::Falling,
            _ => oriented(Direction::Falling, mode_sign(mode)),
        }
    }

    /// The mode after guard `k` of `mode` fired with holding force `g` there (for a
    /// slip mode the model projects `w` onto zero first).
    #[must_use]
    pub fn after(&self, mode: ContactMode, k: usize, g: f64) -> ContactMode {
        match (mode, k) {
            (ContactMode::Stick, 0) => ContactMode::SlipPlus,
            (ContactMode::Stick, _) => ContactMode::SlipMinus,
            _ => self.at_rest(g),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ContactMode::{SlipMinus, SlipPlus, Stick};

    /// The rules of the module table, for a contact with `Fs = 2`: each guard is zero
    /// exactly where its rule says the mode ends, and leads where the table says.
    #[test]
    fn rest_rules_guards_and_forces_follow_the_table() {
        let c = StickSlip::new(FrictionLaw::coulomb(2.0, 1.0));
        assert_eq!(
            (c.at_rest(1.5), c.at_rest(2.5), c.at_rest(-2.5), c.at_rest(-2.0)),
            (Stick, SlipPlus, SlipMinus, Stick)
        );
        assert_eq!(
            (c.initial_mode(1e-9, 0.0), c.initial_mode(-1e-9, 9.0), c.initial_mode(0.0, 1.0)),
            (SlipPlus, SlipMinus, Stick)
        );
        // Stick holds the holding force and breaks away at +-Fs.
        assert_eq!(c.force(Stick, 0.0, 1.7), (1.7, 0.0));
        assert_eq!(c.guards(Stick, 0.0, 2.0), [0.0, 4.0]);
        assert_eq!(c.guards(Stick, 0.0, -2.0), [-4.0, 0.0]);
        assert_eq!(
            (StickSlip::direction(Stick, 0), StickSlip::direction(Stick, 1)),
            (Direction::Rising, Direction::Falling)
        );
        assert_eq!((c.after(Stick, 0, 2.0), c.after(Stick, 1, -2.0)), (SlipPlus, SlipMinus));
        // Slip resists the sliding direction with the kinetic force and ends at w = 0.
        assert_eq!((c.force(SlipPlus, 0.3, 9.0), c.force(SlipMinus, -0.3, 9.0)), ((1.0, 0.0), (-1.0, 0.0)));
        assert_eq!(c.guards(SlipPlus, 0.25, 0.0)[0], 0.25);
        assert_eq!(
            (StickSlip::direction(SlipPlus, 0), StickSlip::direction(SlipMinus, 0)),
            (Direction::Falling, Direction::Rising)
        );
        assert_eq!((c.after(SlipPlus, 0, 1.0), c.after(SlipPlus, 0, -3.0)), (Stick, SlipMinus));
        // A falling law: the slope of the curve, mirrored for slip-.
        let f = StickSlip::new(FrictionLaw::falling(2.0, 3.0));
        let (fp, dp) = f.force(SlipPlus, 0.1, 0.0);
        let (fm, dm) = f.force(SlipMinus, -0.1, 0.0);
        assert!((fp - 2.0 / 1.3).abs() < 1e-15 && fm == -fp && dm == dp && dp < 0.0);
    }
}
