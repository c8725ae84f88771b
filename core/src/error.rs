//! Errors of the physics crate.

use thiserror::Error;

/// Everything that can go wrong in `bumpyield-core`: bad parameters (named after the
/// docs/model.md key that is wrong) or a crossing the solver could not finish.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CoreError {
    /// A parameter is out of its physical range.
    #[error("invalid {what} parameter `{key}` = {}: expected {expected}", shown(*value))]
    InvalidParameter {
        /// Whose parameter: `design`, `vehicle` or `profile`.
        what: &'static str,
        /// Its docs/model.md name in lower case (`k_b`, `r_o`, `m_s`, `l1`, ...).
        key: String,
        /// The value given, in the key's SI unit.
        value: f64,
        /// The range it must be in, in words (`a tyre radius from 0.1 to 1.5 m`).
        expected: &'static str,
    },
    /// A named design or vehicle that is not in the library.
    #[error("unknown {what} `{name}`: expected one of {known}")]
    UnknownName {
        /// `design` or `vehicle`.
        what: &'static str,
        /// The name asked for.
        name: String,
        /// The library's names, listed for the message.
        known: String,
    },
    /// The vehicle has no axles, or more than the solver's fixed state holds.
    #[error("vehicle `{name}` has {count} axles: expected 1 to {max}")]
    AxleCount {
        /// The vehicle's name.
        name: String,
        /// How many axles it has.
        count: usize,
        /// The most the solver's state holds ([`crate::MAX_AXLES`]).
        max: usize,
    },
    /// Crossing speed must be positive and finite.
    #[error("crossing speed {0} m/s: expected a finite speed above 0")]
    InvalidSpeed(f64),
    /// The harvester state handed to a crossing is not one the harvester can be in.
    #[error("invalid harvester state: {0}")]
    InvalidHarvesterState(String),
    /// The hybrid solver switched modes more often than its cap allows (a chattering model).
    #[error("more than {cap} mode switches in one crossing (at t = {t:.6} s): the model chatters")]
    TooManySwitches {
        /// The cap ([`crate::CrossingOptions::max_switches`]).
        cap: usize,
        /// Crossing time when it was reached (s from the front axle at x_0).
        t: f64,
    },
    /// The solver took more steps than any crossing needs (a stiff or degenerate model):
    /// stopped rather than run for ever.
    #[error("more than {cap} solver steps in one crossing (at t = {t:.6} s): the model is too stiff to simulate")]
    TooManySteps {
        /// The solver's step cap.
        cap: usize,
        /// Crossing time when it was reached (s from the front axle at x_0).
        t: f64,
    },
    /// The step size collapsed below the smallest step the solver accepts.
    #[error("step size underflow at t = {t:.9} s (h = {h:e} s)")]
    StepSizeUnderflow {
        /// Crossing time where it happened (s from the front axle at x_0).
        t: f64,
        /// The step size the error control had cut to (s; below 1e-14·max(|t|, 1 s)).
        h: f64,
    },
    /// The cover did not come to rest after the vehicle left (e.g. no damping at all).
    #[error("the cover did not settle within {limit_s} s after the vehicle left")]
    CoverNeverSettles {
        /// How long the cover was given after the vehicle had gone and been watched (s).
        limit_s: f64,
    },
    /// A site's next vehicle reaches the harvester before the previous one has cleared it.
    #[error(
        "vehicle arrives at t = {arrival_s:.3} s, before the previous crossing cleared the harvester at t = {clear_s:.3} s"
    )]
    HarvesterBusy {
        /// When the next vehicle arrives (s, on the site's clock).
        arrival_s: f64,
        /// When the previous crossing cleared the harvester (s, same clock).
        clear_s: f64,
    },
    /// The caller asked the work to stop (an interrupted run).
    #[error("stopped: the run was interrupted")]
    Stopped,
}

/// A result whose error is a [`CoreError`].
pub type Result<T> = std::result::Result<T, CoreError>;

/// A value as a person reads it: 1e300, not three hundred digits.
fn shown(value: f64) -> String {
    if value != 0.0 && !(1e-4..1e7).contains(&value.abs()) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}
