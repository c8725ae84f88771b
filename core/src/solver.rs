//! A hybrid ODE solver: Dormand–Prince 5(4) with dense output on fixed-size vectors, event
//! functions located on the dense output, known breakpoints, and state resets at events.
//!
//! The numerics know nothing of harvesters: a [`HybridSystem`] gives the right-hand side of its
//! current mode and its guard functions, each with what it watches (its own
//! [`HybridSystem::Watch`]), and handles its own events, which come back as that watch. Its
//! optional hooks (breakpoints, a step limit, exact stretches) default to nothing. Observers
//! (peak tracking, time series) see every accepted step through [`HybridSystem::on_step`].
//! [`integrate`] says why it stopped ([`Stop`]): the system finished, or the end time came.

use crate::error::{CoreError, Result};
use nalgebra::SVector;
use serde::Serialize;
use std::fmt::Debug;

/// Most guard functions a system may have at once.
pub const MAX_GUARDS: usize = 32;

/// Most steps of one integration (accepted and rejected): a crossing takes about 140 at the
/// run's tolerance (docs/performance.md, instruction counts), so a million is a model gone
/// wrong, stopped in seconds rather than run for ever.
pub const MAX_STEPS: usize = 1_000_000;

/// Events are located to this width in time (s): every mode switch of docs/model.md §5 is an event.
pub const EVENT_TIME_TOLERANCE: f64 = 1e-10;

/// The guards of a mode, each a value with what it watches. A guard is positive while the mode
/// holds: an event is a guard falling through zero (write `−h` for an event where `h` rises
/// through zero). The solver keeps them in slots of a fixed array; the system sees only what
/// each guard watches.
#[derive(Debug, Clone)]
pub struct Guards<W> {
    values: [f64; MAX_GUARDS],
    watches: [Option<W>; MAX_GUARDS],
    len: usize,
}

impl<W: Copy> Default for Guards<W> {
    fn default() -> Self {
        Self {
            values: [0.0; MAX_GUARDS],
            watches: [None; MAX_GUARDS],
            len: 0,
        }
    }
}

impl<W: Copy + PartialEq + Debug> Guards<W> {
    /// Adds a guard of value `value` that watches `watch` (at most one guard per watch).
    pub fn push(&mut self, watch: W, value: f64) {
        debug_assert!(self.value_of(watch).is_none(), "two guards watch {watch:?}");
        if self.len < MAX_GUARDS {
            self.values[self.len] = value;
            self.watches[self.len] = Some(watch);
            self.len += 1;
        }
    }

    /// How many guards there are.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none (the mode has no event to watch for).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The guards in the order they were pushed, each as (what it watches, value).
    pub fn iter(&self) -> impl Iterator<Item = (W, f64)> + '_ {
        (0..self.len).filter_map(|slot| self.entry(slot))
    }

    /// The value of the guard that watches `watch`, if there is one.
    pub fn value_of(&self, watch: W) -> Option<f64> {
        self.iter().find(|&(w, _)| w == watch).map(|(_, g)| g)
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    fn value(&self, slot: usize) -> f64 {
        self.values[slot]
    }

    fn entry(&self, slot: usize) -> Option<(W, f64)> {
        Some((self.watches[slot]?, self.values[slot]))
    }
}

/// A system whose right-hand side depends on a discrete mode that changes at events.
///
/// Required: the right-hand side, the guards and what happens at an event. Everything else has
/// a default that does nothing: no breakpoints, no step limit, no observer, never finished
/// (integration runs to its end time), no exact stretches.
pub trait HybridSystem<const D: usize> {
    /// What a guard watches (a stop, a clutch, an axle's contact, ...): the solver hands it back
    /// to [`HybridSystem::on_event`] and [`HybridSystem::guard_value`]. The guards of a mode
    /// watch different things.
    type Watch: Copy + PartialEq + Debug;

    /// dy/dt in the current mode.
    fn rhs(&self, t: f64, y: &SVector<f64, D>) -> SVector<f64, D>;
    /// Pushes the guards of the current mode onto `out` (empty), in a fixed order for a given
    /// mode (the first of two events at one instant is the earlier pushed).
    fn guards(&self, t: f64, y: &SVector<f64, D>, out: &mut Guards<Self::Watch>);
    /// The guard that watches `watch` alone, exactly as `guards` gives it (checked in debug
    /// builds): root finding asks for one guard many times, and a system may work it out
    /// without the others. Only asked for a watch of the current mode's guards.
    fn guard_value(&self, t: f64, y: &SVector<f64, D>, watch: Self::Watch) -> f64 {
        let mut out = Guards::default();
        self.guards(t, y, &mut out);
        out.value_of(watch).unwrap_or(0.0)
    }
    /// The guard watching `watch` has fallen through zero at (t, y): switch the mode and reset
    /// y as the physics says. Returns whether anything changed.
    fn on_event(&mut self, t: f64, y: &mut SVector<f64, D>, watch: Self::Watch) -> Result<bool>;
    /// The next time after `t` at which the right-hand side has a known kink, if any.
    fn next_breakpoint(&self, _t: f64) -> Option<f64> {
        None
    }
    /// Called when a breakpoint is reached, before integration restarts there.
    fn on_breakpoint(&mut self, _t: f64, _y: &mut SVector<f64, D>) -> Result<()> {
        Ok(())
    }
    /// The largest step allowed from `t`.
    fn max_step(&self, _t: f64) -> f64 {
        f64::INFINITY
    }
    /// Observes each accepted step.
    fn on_step(&mut self, _step: &Step<'_, D>) {}
    /// Whether the integration is over at (t, y), before its end time.
    fn finished(&self, _t: f64, _y: &SVector<f64, D>) -> bool {
        false
    }
    /// Where the system knows its exact solution from (t, y) over a stretch without events
    /// (a linear phase, say), it advances y over that stretch and returns the time it reached;
    /// integration restarts there as at a breakpoint. None: integrate numerically from t (with
    /// y left as it was).
    fn advance_exactly(&mut self, _t: f64, _y: &mut SVector<f64, D>) -> Result<Option<f64>> {
        Ok(None)
    }
}

/// Why an integration stopped (a failure is an error instead: too many switches, a step size
/// underflow, or the system's own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Stop {
    /// [`HybridSystem::finished`] said so.
    Finished,
    /// The end time was reached first.
    EndTime,
}

/// Where an integration stopped, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome<const D: usize> {
    /// Why it stopped.
    pub stop: Stop,
    /// The time it stopped at (the system's time unit; s for a crossing).
    pub t: f64,
    /// The state there.
    pub y: SVector<f64, D>,
}

/// Solver settings. The error on component i is held below rtol·(scale_i + |y_i|).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings<const D: usize> {
    /// Relative tolerance of the Dormand–Prince pair's local error.
    pub rtol: f64,
    /// Per component, a floor added to |y_i| in the tolerance, so that a component near 0 is
    /// held to rtol·scale_i; in that component's unit (a crossing's: 0.05 m for the stroke,
    /// 1 m/s for the cover and generator speeds).
    pub scale: SVector<f64, D>,
    /// The first step tried (time unit of the system); the error control adapts it.
    pub initial_step: f64,
    /// Most events (mode switches) in one integration.
    pub max_switches: usize,
}

/// What an integration did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SolverStats {
    /// Steps whose error was within tolerance.
    pub accepted_steps: usize,
    /// Steps retried smaller because their error was too large.
    pub rejected_steps: usize,
    /// Evaluations of the right-hand side (the cost measure: six per step, more at events).
    pub rhs_evaluations: usize,
    /// Events handled: mode switches, impacts, contact changes (docs/model.md §5).
    pub events: usize,
    /// Stretches the system advanced exactly (see [`HybridSystem::advance_exactly`]).
    pub exact_stretches: usize,
}

/// One accepted step [t0, t0 + h] and its continuous extension.
pub struct Step<'a, const D: usize> {
    /// Start of the step.
    pub t0: f64,
    /// Its length (up to an event where it was cut there).
    pub h: f64,
    /// The span the continuous extension was built over (h, or more for a step cut at an event).
    dense_h: f64,
    dense: &'a DenseOutput<D>,
}

impl<const D: usize> Step<'_, D> {
    /// End of the step, t0 + h.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }
    /// The state at t in [t0, t0 + h] (4th-order interpolant).
    pub fn state_at(&self, t: f64) -> SVector<f64, D> {
        self.dense.eval((t - self.t0) / self.dense_h)
    }
    /// The continuous extension of the read-out w·y over the step: w·state_at(t), at the cost
    /// of one component.
    pub fn read_out(&self, w: &SVector<f64, D>) -> ReadOut {
        ReadOut {
            t0: self.t0,
            per_h: 1.0 / self.dense_h,
            r: self.dense.r.each_ref().map(|r| w.dot(r)),
        }
    }
}

/// A linear read-out of the state over one step (see [`Step::read_out`]).
pub struct ReadOut {
    t0: f64,
    per_h: f64,
    r: [f64; 5],
}

impl ReadOut {
    /// The read-out at t in [t0, t0 + h].
    pub fn at(&self, t: f64) -> f64 {
        let theta = (t - self.t0) * self.per_h;
        let th1 = 1.0 - theta;
        let r = &self.r;
        r[0] + (r[1] + (r[2] + (r[3] + r[4] * th1) * theta) * th1) * theta
    }
}

/// Hairer's continuous extension of DOPRI5.
struct DenseOutput<const D: usize> {
    r: [SVector<f64, D>; 5],
}

impl<const D: usize> DenseOutput<D> {
    fn eval(&self, theta: f64) -> SVector<f64, D> {
        let th1 = 1.0 - theta;
        let r = &self.r;
        r[0] + (r[1] + (r[2] + (r[3] + r[4] * th1) * theta) * th1) * theta
    }
}

// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
const DENSE: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// One step attempt: the stages, the 5th-order result, the error estimate and the continuous
/// extension, written in place (a kilobyte or so: not worth copying every step).
struct Attempt<const D: usize> {
    k: [SVector<f64, D>; 7],
    y1: SVector<f64, D>,
    error: f64,
    dense: DenseOutput<D>,
}

impl<const D: usize> Attempt<D> {
    fn new() -> Self {
        let zero = SVector::<f64, D>::zeros();
        Self {
            k: [zero; 7],
            y1: zero,
            error: 0.0,
            dense: DenseOutput { r: [zero; 5] },
        }
    }

    /// Takes the step of length h from (t, y) whose first stage is k1.
    fn take<S: HybridSystem<D>>(
        &mut self,
        sys: &S,
        settings: &SolverSettings<D>,
        t: f64,
        y: &SVector<f64, D>,
        k1: &SVector<f64, D>,
        h: f64,
    ) {
        let k = &mut self.k;
        k[0] = *k1;
        for i in 1..7 {
            let mut yi = *y;
            for j in 0..i {
                if A[i][j] != 0.0 {
                    yi += k[j] * (h * A[i][j]);
                }
            }
            k[i] = sys.rhs(t + C[i] * h, &yi);
        }
        let mut y1 = *y;
        let mut err_vec = SVector::<f64, D>::zeros();
        let mut dense4 = SVector::<f64, D>::zeros();
        for i in 0..7 {
            if A[6].get(i).is_some_and(|&a| a != 0.0) {
                y1 += k[i] * (h * A[6][i]);
            }
            err_vec += k[i] * (h * E[i]);
            if DENSE[i] != 0.0 {
                dense4 += k[i] * (h * DENSE[i]);
            }
        }
        let mut error: f64 = 0.0;
        for i in 0..D {
            let tol = settings.rtol * (settings.scale[i] + y[i].abs().max(y1[i].abs()));
            error = error.max(err_vec[i].abs() / tol);
        }
        let r1 = y1 - y;
        let r2 = k[0] * h - r1;
        let r3 = r1 - k[6] * h - r2;
        self.dense.r = [*y, r1, r2, r3, dense4];
        self.y1 = y1;
        self.error = error;
    }
}

/// Integrates `sys` from (t0, y0) until `sys.finished` or the end time `t_end` (which the last
/// step lands on; `f64::INFINITY` for none). Returns where it stopped and why.
pub fn integrate<const D: usize, S: HybridSystem<D>>(
    sys: &mut S,
    settings: &SolverSettings<D>,
    t0: f64,
    y0: SVector<f64, D>,
    t_end: f64,
    stats: &mut SolverStats,
) -> Result<Outcome<D>> {
    let (mut t, mut y) = (t0, y0);
    // Two guard buffers: one holds the guards at the step start, the other the probes within
    // the step; they swap roles when a step is accepted.
    let mut buffers = [Guards::default(), Guards::default()];
    let mut start = 0;
    resolve(sys, t, &mut y, stats, settings, &mut buffers[start])?;
    // Whether buffers[start] holds the guards at (t, y) in the current mode: resolve leaves
    // them there, and an accepted step's last probe is the next step's start.
    let mut start_current = true;
    let mut k1 = sys.rhs(t, &y);
    stats.rhs_evaluations += 1;
    let mut h = settings.initial_step;
    let mut step = Attempt::new();
    let stop = loop {
        if sys.finished(t, &y) {
            break Stop::Finished;
        }
        if t >= t_end {
            break Stop::EndTime;
        }
        if let Some(t_reached) = sys.advance_exactly(t, &mut y)? {
            stats.exact_stretches += 1;
            t = t_reached;
            sys.on_breakpoint(t, &mut y)?;
            resolve(sys, t, &mut y, stats, settings, &mut buffers[start])?;
            start_current = true;
            k1 = sys.rhs(t, &y);
            stats.rhs_evaluations += 1;
            continue;
        }
        // The step lands on the next breakpoint, or on the end time if that comes first,
        // where it would reach it.
        let breakpoint = sys.next_breakpoint(t).filter(|&b| b <= t_end);
        let landing = breakpoint.unwrap_or(t_end);
        h = h.min(sys.max_step(t));
        let hits_landing = t + h * (1.0 + 1e-9) >= landing;
        if hits_landing {
            h = landing - t;
        }
        if stats.accepted_steps + stats.rejected_steps >= MAX_STEPS {
            return Err(CoreError::TooManySteps { cap: MAX_STEPS, t });
        }
        step.take(sys, settings, t, &y, &k1, h);
        stats.rhs_evaluations += 6;
        if step.error > 1.0 {
            stats.rejected_steps += 1;
            h *= (0.9 * step.error.powf(-0.2)).max(0.2);
            if h < 1e-14 * t.abs().max(1.0) {
                return Err(CoreError::StepSizeUnderflow { t, h });
            }
            continue;
        }
        stats.accepted_steps += 1;
        let h_next = h * (0.9 * step.error.max(1e-10).powf(-0.2)).min(5.0);
        let [first, second] = &mut buffers;
        let (g0, probe) = if start == 0 {
            (first, second)
        } else {
            (second, first)
        };
        if !start_current {
            g0.clear();
            sys.guards(t, &y, g0);
        }
        if let Some((t_event, watch)) = first_event(sys, &step, t, h, g0, probe) {
            // The state at the event from the step's continuous extension (4th order).
            sys.on_step(&Step {
                t0: t,
                h: t_event - t,
                dense_h: h,
                dense: &step.dense,
            });
            y = step.dense.eval((t_event - t) / h);
            t = t_event;
            stats.events += 1;
            sys.on_event(t, &mut y, watch)?;
            resolve(sys, t, &mut y, stats, settings, g0)?;
            start_current = true;
            k1 = sys.rhs(t, &y);
            stats.rhs_evaluations += 1;
            h = h_next.min(h);
            continue;
        }
        sys.on_step(&Step {
            t0: t,
            h,
            dense_h: h,
            dense: &step.dense,
        });
        t += h;
        y = step.y1;
        k1 = step.k[6];
        // first_event probed the step's end last: those are the next step's start guards.
        start = 1 - start;
        start_current = true;
        if hits_landing {
            t = landing;
            if breakpoint.is_some() {
                sys.on_breakpoint(t, &mut y)?;
                resolve(sys, t, &mut y, stats, settings, &mut buffers[start])?;
                k1 = sys.rhs(t, &y);
                stats.rhs_evaluations += 1;
            }
        }
        h = h_next;
    };
    Ok(Outcome { stop, t, y })
}

/// Brings the mode in line with the state: handles every guard that is already negative
/// (a force that jumped at an event, two events at one instant) until none is left that
/// changes anything. Leaves in `guards` the guards at (t, y) of the mode it settles in.
fn resolve<const D: usize, S: HybridSystem<D>>(
    sys: &mut S,
    t: f64,
    y: &mut SVector<f64, D>,
    stats: &mut SolverStats,
    settings: &SolverSettings<D>,
    guards: &mut Guards<S::Watch>,
) -> Result<()> {
    // Slots whose event changed nothing: passed over until something changes.
    let mut ignored: u64 = 0;
    loop {
        if stats.events > settings.max_switches {
            return Err(CoreError::TooManySwitches {
                cap: settings.max_switches,
                t,
            });
        }
        guards.clear();
        sys.guards(t, y, guards);
        let negative = (0..guards.len())
            .find(|&slot| guards.value(slot) < 0.0 && ignored & (1 << slot) == 0)
            .and_then(|slot| Some((slot, guards.entry(slot)?.0)));
        let Some((slot, watch)) = negative else {
            return Ok(());
        };
        if sys.on_event(t, y, watch)? {
            stats.events += 1;
            ignored = 0;
        } else {
            ignored |= 1 << slot;
        }
    }
}

/// The earliest guard that falls through zero within the step, located on the dense output,
/// and what it watches. `g0` holds the guards at the step start; `probe` is left holding them
/// at the step's end where no guard falls.
fn first_event<const D: usize, S: HybridSystem<D>>(
    sys: &S,
    step: &Attempt<D>,
    t: f64,
    h: f64,
    g0: &Guards<S::Watch>,
    probe: &mut Guards<S::Watch>,
) -> Option<(f64, S::Watch)> {
    // Probe the middle and the end of the step, so a guard that dips and recovers within one
    // step is caught too.
    let mut bracket_lo = t;
    for theta in [0.5, 1.0] {
        let ts = t + theta * h;
        let ys = if theta == 1.0 {
            step.y1
        } else {
            step.dense.eval(theta)
        };
        probe.clear();
        sys.guards(ts, &ys, probe);
        let Some(mut first) =
            earliest_root(sys, step, (t, h), g0, probe, bracket_lo, (ts, &ys), None)
        else {
            bracket_lo = ts;
            continue;
        };
        // A guard that dipped below zero and recovered between the probes (a grazing clutch
        // engagement, say) is still negative at the event found: it fell through zero first, so
        // its event comes first. Handled late, at the other event, it would act on a state past
        // its own root (a clutch snapping u to −v there makes energy from nothing).
        for _ in 0..MAX_GUARDS {
            let (t_event, watch) = first;
            let y_event = step.dense.eval((t_event - t) / h);
            probe.clear();
            sys.guards(t_event, &y_event, probe);
            let at = (t_event, &y_event);
            match earliest_root(sys, step, (t, h), g0, probe, bracket_lo, at, Some(watch)) {
                Some(earlier) if earlier.0 < t_event => first = earlier,
                _ => break,
            }
        }
        return Some(first);
    }
    None
}

/// The earliest root on [lo, hi] of the guards that were ≥ 0 at the step start (`g0`) and are
/// negative in `probe` (the guards at `hi`, state `y_hi`), but `skip`. The step is [t, t + h].
#[allow(clippy::too_many_arguments)]
fn earliest_root<const D: usize, S: HybridSystem<D>>(
    sys: &S,
    step: &Attempt<D>,
    (t, h): (f64, f64),
    g0: &Guards<S::Watch>,
    probe: &Guards<S::Watch>,
    lo: f64,
    (hi, y_hi): (f64, &SVector<f64, D>),
    skip: Option<S::Watch>,
) -> Option<(f64, S::Watch)> {
    (0..probe.len().min(g0.len()))
        .filter(|&slot| g0.value(slot) >= 0.0 && probe.value(slot) < 0.0)
        .filter_map(|slot| probe.entry(slot))
        .filter(|(watch, _)| Some(*watch) != skip)
        .map(|(watch, _value)| {
            debug_assert_eq!(
                sys.guard_value(hi, y_hi, watch).to_bits(),
                _value.to_bits(),
                "guard_value({watch:?}) differs from guards"
            );
            (locate_root(sys, step, t, h, watch, lo, hi), watch)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Illinois root finding for the guard watching `watch` on [lo, hi] (guard ≥ 0 at lo, < 0 at
/// hi); returns a time on the negative side within EVENT_TIME_TOLERANCE of the root.
fn locate_root<const D: usize, S: HybridSystem<D>>(
    sys: &S,
    step: &Attempt<D>,
    t: f64,
    h: f64,
    watch: S::Watch,
    lo: f64,
    hi: f64,
) -> f64 {
    let value = |ts: f64| sys.guard_value(ts, &step.dense.eval((ts - t) / h), watch);
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (value(a), value(b));
    if fa < 0.0 {
        // The guard was already below zero at the probe's start: search from the step start.
        a = t;
        fa = value(a).max(0.0);
    }
    let mut side = 0;
    for _ in 0..200 {
        if b - a <= EVENT_TIME_TOLERANCE {
            break;
        }
        let secant = if fa - fb > 0.0 {
            b - fb * (b - a) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        let c = if secant > a && secant < b {
            secant
        } else {
            0.5 * (a + b)
        };
        let c = c.clamp(
            a + 0.25 * EVENT_TIME_TOLERANCE,
            b - 0.25 * EVENT_TIME_TOLERANCE,
        );
        let fc = value(c);
        if fc < 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::convert::Infallible;

    /// A ball dropped from 1 m bouncing with restitution 0.5: state (height, velocity).
    struct Ball {
        bounces: Vec<f64>,
        /// Free fall from the start is advanced in closed form up to this time (s).
        exact_to: f64,
    }

    /// What the ball's one guard watches.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Floor;

    impl HybridSystem<2> for Ball {
        type Watch = Floor;

        fn rhs(&self, _t: f64, y: &SVector<f64, 2>) -> SVector<f64, 2> {
            SVector::<f64, 2>::new(y[1], -9.81)
        }
        fn guards(&self, _t: f64, y: &SVector<f64, 2>, out: &mut Guards<Floor>) {
            out.push(Floor, y[0]);
        }
        fn on_event(&mut self, t: f64, y: &mut SVector<f64, 2>, Floor: Floor) -> Result<bool> {
            if y[1] >= 0.0 {
                return Ok(false);
            }
            self.bounces.push(t);
            y[0] = 0.0;
            y[1] *= -0.5;
            Ok(true)
        }
        fn max_step(&self, _t: f64) -> f64 {
            0.5
        }
        fn advance_exactly(&mut self, t: f64, y: &mut SVector<f64, 2>) -> Result<Option<f64>> {
            if t >= self.exact_to {
                return Ok(None);
            }
            let dt = self.exact_to - t;
            *y = SVector::<f64, 2>::new(y[0] + y[1] * dt - 4.905 * dt * dt, y[1] - 9.81 * dt);
            Ok(Some(self.exact_to))
        }
    }

    /// y = t; one guard dips below zero on (0.69, 0.81) only, the other falls through zero at
    /// 0.8: with one step over [0, 1] both probes (0.5 and 1) see the dipping guard positive.
    struct Graze {
        fired: Vec<(f64, GrazeWatch)>,
    }

    #[derive(Debug, Clone, Copy, PartialEq)]
    enum GrazeWatch {
        Dip,
        Fall,
    }

    impl HybridSystem<1> for Graze {
        type Watch = GrazeWatch;

        fn rhs(&self, _t: f64, _y: &SVector<f64, 1>) -> SVector<f64, 1> {
            SVector::<f64, 1>::new(1.0)
        }
        fn guards(&self, _t: f64, y: &SVector<f64, 1>, out: &mut Guards<GrazeWatch>) {
            out.push(GrazeWatch::Dip, (y[0] - 0.75).powi(2) - 0.06 * 0.06);
            out.push(GrazeWatch::Fall, 0.8 - y[0]);
        }
        fn on_event(&mut self, t: f64, _y: &mut SVector<f64, 1>, w: GrazeWatch) -> Result<bool> {
            if self.fired.iter().any(|&(_, f)| f == w) {
                return Ok(false);
            }
            self.fired.push((t, w));
            Ok(true)
        }
        fn max_step(&self, _t: f64) -> f64 {
            1.0
        }
    }

    #[test]
    fn a_grazing_guard_seen_only_at_a_later_event_fires_first() {
        let mut graze = Graze { fired: vec![] };
        let settings = SolverSettings {
            rtol: 1e-6,
            scale: SVector::<f64, 1>::new(1.0),
            initial_step: 1.0,
            max_switches: 10,
        };
        let mut stats = SolverStats::default();
        integrate(
            &mut graze,
            &settings,
            0.0,
            SVector::<f64, 1>::zeros(),
            1.5,
            &mut stats,
        )
        .expect("integrates");
        let fired = &graze.fired;
        assert_eq!(fired.len(), 2, "{fired:?}");
        assert_eq!(
            fired[0].1,
            GrazeWatch::Dip,
            "the grazing guard fires first: {fired:?}"
        );
        assert!((fired[0].0 - 0.69).abs() < 1e-9, "{fired:?}");
        assert!(
            fired[1].1 == GrazeWatch::Fall && (fired[1].0 - 0.8).abs() < 1e-9,
            "{fired:?}"
        );
    }

    /// Drops the ball from 1 m and integrates until `end` (s).
    fn drop_ball(end: f64, exact_to: f64) -> (Ball, SolverStats, Result<Outcome<2>>) {
        let mut ball = Ball {
            bounces: vec![],
            exact_to,
        };
        let settings = SolverSettings {
            rtol: 1e-10,
            scale: SVector::<f64, 2>::new(1.0, 1.0),
            initial_step: 1e-3,
            max_switches: 100,
        };
        let mut stats = SolverStats::default();
        let y0 = SVector::<f64, 2>::new(1.0, 0.0);
        let result = integrate(&mut ball, &settings, 0.0, y0, end, &mut stats);
        (ball, stats, result)
    }

    #[test]
    fn bouncing_ball_impacts_are_located_to_the_event_tolerance() {
        // Integrated throughout, and with the first 0.3 s of free fall advanced in closed form.
        for exact_to in [0.0, 0.3] {
            let (ball, stats, result) = drop_ball(1.2, exact_to);
            let outcome = result.expect("integrates");
            assert_eq!(outcome.stop, Stop::EndTime);
            assert_eq!(outcome.t, 1.2);
            assert_eq!(stats.exact_stretches, usize::from(exact_to > 0.0));
            let t1 = (2.0 / 9.81f64).sqrt();
            let v1 = 9.81 * t1;
            let t2 = t1 + 2.0 * 0.5 * v1 / 9.81;
            assert!(
                (ball.bounces[0] - t1).abs() < 1e-9,
                "{} vs {t1}",
                ball.bounces[0]
            );
            assert!(
                (ball.bounces[1] - t2).abs() < 1e-9,
                "{} vs {t2}",
                ball.bounces[1]
            );
        }
    }

    #[test]
    fn zeno_ball_hits_the_switch_cap_instead_of_hanging() {
        // Bounces with restitution 0.5 accumulate at t = 3·sqrt(2/g) ≈ 1.355 s.
        let (_, _, result) = drop_ball(2.0, 0.0);
        let err = result.expect_err("a Zeno system cannot finish");
        match err {
            CoreError::TooManySwitches { cap: 100, t } => {
                assert!((t - 3.0 * (2.0 / 9.81f64).sqrt()).abs() < 1e-3)
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    /// Harmonic oscillator: the dense output must be accurate between steps, not only at them.
    /// It has no guards, a breakpoint at 3.3 and finishes at 10 by itself.
    struct Oscillator {
        worst: f64,
        breakpoints_reached: usize,
    }

    impl HybridSystem<2> for Oscillator {
        type Watch = Infallible;

        fn rhs(&self, _t: f64, y: &SVector<f64, 2>) -> SVector<f64, 2> {
            SVector::<f64, 2>::new(y[1], -y[0])
        }
        fn guards(&self, _t: f64, _y: &SVector<f64, 2>, _out: &mut Guards<Infallible>) {}
        fn on_event(&mut self, _t: f64, _y: &mut SVector<f64, 2>, w: Infallible) -> Result<bool> {
            match w {}
        }
        fn next_breakpoint(&self, t: f64) -> Option<f64> {
            (t < 3.3).then_some(3.3)
        }
        fn on_breakpoint(&mut self, t: f64, _y: &mut SVector<f64, 2>) -> Result<()> {
            assert_eq!(t, 3.3);
            self.breakpoints_reached += 1;
            Ok(())
        }
        fn max_step(&self, _t: f64) -> f64 {
            1.0
        }
        fn on_step(&mut self, step: &Step<'_, 2>) {
            for i in 1..10 {
                let t = step.t0 + step.h * i as f64 / 10.0;
                self.worst = self.worst.max((step.state_at(t)[0] - t.cos()).abs());
            }
        }
        fn finished(&self, t: f64, _y: &SVector<f64, 2>) -> bool {
            t >= 10.0
        }
    }

    #[test]
    fn dense_output_follows_the_solution_between_steps() {
        let mut osc = Oscillator {
            worst: 0.0,
            breakpoints_reached: 0,
        };
        let settings = SolverSettings {
            rtol: 1e-8,
            scale: SVector::<f64, 2>::new(1.0, 1.0),
            initial_step: 1e-3,
            max_switches: 10,
        };
        let mut stats = SolverStats::default();
        let y0 = SVector::<f64, 2>::new(1.0, 0.0);
        let end =
            integrate(&mut osc, &settings, 0.0, y0, f64::INFINITY, &mut stats).expect("integrates");
        assert_eq!(end.stop, Stop::Finished);
        assert!(end.t >= 10.0);
        assert_eq!(osc.breakpoints_reached, 1);
        assert!((end.y[0] - end.t.cos()).abs() < 1e-6);
        assert!(osc.worst < 1e-6, "dense output error {}", osc.worst);
    }

    /// Guards are found by what they watch, whatever their slot (the ball's root finding uses
    /// the default `guard_value`, which does this).
    #[test]
    fn guards_are_found_by_what_they_watch() {
        let mut guards = Guards::default();
        guards.push('a', 1.0);
        guards.push('b', -2.0);
        assert_eq!(guards.value_of('b'), Some(-2.0));
        assert_eq!(guards.value_of('c'), None);
        assert_eq!(guards.iter().collect::<Vec<_>>(), [('a', 1.0), ('b', -2.0)]);
    }
}
