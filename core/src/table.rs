//! The crossing table: a crossing that starts with the cover at rest is a function of the speed
//! and of the generator speed u₀ it inherits alone (docs/model.md §5: once the cover is at rest, the
//! generator's speed is the only state carried to the next vehicle), for one vehicle, design,
//! tyre and solver tolerance. A [`Panel`] interpolates that function from exact crossings over
//! an eighth of an octave of speed and is checked against more exact crossings between its
//! nodes.
//!
//! - A *row* is the function of speed at one u₀. Where the crossing's event sequence changes
//!   (its number of events, the onset of bottoming out or of lift-off) the figures have a kink
//!   or a jump: the row locates each change by bisection and is cut there, so that no piece
//!   straddles one and the bottoming-out flag is never interpolated. Each piece is covered by
//!   leaves, one cubic each (4 equally spaced nodes), halved until the cubic meets a quarter of
//!   the tolerance at the midpoints between its nodes.
//! - Between rows, the polynomial in u₀ through up to 4 rows around u₀ that share the event
//!   sequence of the two rows bracketing it (where those two differ, the ODE serves). It is
//!   checked at the middle and the quarters of every cell between two rows, at the ends and the
//!   middle of every leaf of both, to half the tolerance; a row is added where a check fails or
//!   the bracketing rows differ, in sweeps of ever closer rows (`ROW_SHARES`) while the
//!   panel's budget of exact crossings lasts.
//! - What cannot be validated (a leaf at the narrowest width, the sliver around an event
//!   change, a spot that still fails at the closest row spacing, a panel out of its budget of
//!   exact crossings, spins above [`MAX_TABLE_U0`]) is [`Lookup::Exact`]: those crossings run
//!   the ODE.
//!
//! Every figure is a pure function of the inputs and the build is sequential in its decisions
//! (only the exact crossings of one step run in parallel), so a panel is the same whichever
//! thread built it.

use crate::crossing::{simulate_crossing, CrossingOptions, CrossingResult};
use crate::design::HarvesterDesign;
use crate::error::{CoreError, Result};
use crate::harvester::HarvesterState;
use crate::tyre::Tyre;
use crate::vehicle::Vehicle;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Panels over the crossing speeds: PANELS_PER_OCTAVE per octave from walking pace
/// ([`SLOWEST`]) to [`FASTEST`], the last one cut at FASTEST. Narrow panels keep the rows over
/// the inherited spin local: a row added where a check fails costs a few dozen crossings.
pub const PANELS_PER_OCTAVE: f64 = 8.0;
/// The table's slowest speed (m/s): the slowest crossing the batch simulates, walking pace
/// (docs/model.md §9).
pub const SLOWEST: f64 = 0.5;
/// The table's fastest speed (m/s): the fastest crossing the batch simulates (docs/model.md §9).
pub const FASTEST: f64 = 40.0;
/// Number of panels.
pub fn panels() -> usize {
    (PANELS_PER_OCTAVE * (FASTEST / SLOWEST).log2()).ceil() as usize
}

/// The speeds (m/s) panel `k` spans.
pub fn panel_bounds(k: usize) -> (f64, f64) {
    let at = |k: usize| (SLOWEST * (k as f64 / PANELS_PER_OCTAVE).exp2()).min(FASTEST);
    (at(k), at(k + 1))
}
/// Largest inherited generator speed a table covers (m/s at the rack): above every library
/// vehicle's carried spin on the thesis design (3.65 m/s after class-f at 16 m/s). Faster spins
/// run the ODE.
pub const MAX_TABLE_U0: f64 = 4.0;
/// The first rows over the spin (u₀, m/s) above the slowest spin that is not rest: denser
/// near rest, where most arrivals are (a spin decays by e^(−λt), λ = 0.64 /s on the thesis
/// design). The row from rest (u₀ = 0) stands apart: a generator that spins at all changes the
/// crossing's event sequence (the clutch engages at once), so no row interpolates across 0⁺.
const START_U0: [f64; 14] = [
    1.0 / 65536.0,
    1.0 / 8192.0,
    1.0 / 2048.0,
    1.0 / 512.0,
    1.0 / 256.0,
    1.0 / 128.0,
    1.0 / 64.0,
    1.0 / 32.0,
    1.0 / 16.0,
    0.125,
    0.25,
    0.5,
    1.0,
    2.0,
];
/// Generator energy under which a crossing counts as starting from rest (J, docs/model.md §5).
pub const REST_ENERGY_J: f64 = 1e-9;
/// Leaves a piece starts with.
const START_LEAVES: usize = 1;
/// Narrowest leaf, relative to its speed.
const MIN_LEAF_SHARE: f64 = 1e-3;
/// Speeds a row first samples for event changes (intervals).
const ROW_SAMPLES: usize = 4;
/// Width, relative to the speed, to which an event change is located.
const EVENT_CHANGE_SHARE: f64 = 1e-6;
/// Closest rows of each sweep, relative to the upper one's u₀, down to five halvings of an
/// octave (the budget decides how far a panel gets).
const ROW_SHARES: [f64; 4] = [1.0 / 4.0, 1.0 / 8.0, 1.0 / 16.0, 1.0 / 32.0];
/// Checks must meet this share of the tolerance, so that the interpolant keeps within it
/// between the check points too: between rows, and (tighter, since the rows' errors carry
/// into every interpolation between them) along a row.
const CHECK_SHARE: f64 = 0.5;
const LEAF_CHECK_SHARE: f64 = 0.25;
/// Exact crossings a panel from rest alone may spend (it needs 30–100).
const REST_BUDGET: usize = 2_000;

/// What a tabulated crossing gives: what a run reports and carries.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TabulatedCrossing {
    /// Energy generated, tail included, inherited tail excluded, as [`CrossingResult`] (J).
    pub energy_gen_j: f64,
    /// Work of the tyres on the cover, ∫F_cov·v dt (J).
    pub tyre_work_j: f64,
    /// Largest electrical power generated (W).
    pub peak_power_gen_w: f64,
    /// Deepest stroke (m, down from the top stop).
    pub max_stroke_m: f64,
    /// Largest |z̈| of the body at its centre of gravity (g).
    pub peak_body_accel_g: f64,
    /// Largest Wk-weighted acceleration at the driver's seat (m/s², ISO 2631-1, docs/model.md
    /// §6.1), as [`CrossingResult::wk_peak_ms2`].
    pub wk_peak_ms2: f64,
    /// Maximum transient vibration value at the seat (m/s²).
    pub mtvv_ms2: f64,
    /// Vibration dose value at the seat (m/s^1.75).
    pub vdv_ms175: f64,
    /// Generator speed at the moment the harvester is clear (m/s).
    pub u_clear_mps: f64,
    /// As [`CrossingResult::clear_s`] (s).
    pub clear_s: f64,
    /// Whether the cover hit the bottom stop.
    pub bottomed_out: bool,
}

/// The interpolated figures, in [`Node::fig`]'s order: name, share of `table_tol` the figure
/// is held to, and the magnitude under which its error counts as absolute.
const FIGURES: [(&str, f64, f64); 10] = [
    ("energy_gen_j", 1.0, 1e-3),
    ("tyre_work_j", 1.0, 1e-3),
    ("peak_power_gen_w", 10.0, 1e-2),
    ("max_stroke_m", 10.0, 1e-6),
    ("peak_body_accel_g", 10.0, 1e-4),
    ("u_clear_mps", 1.0, 1e-4),
    ("clear_s", 1.0, 1e-4),
    ("wk_peak_ms2", 10.0, 1e-3),
    ("mtvv_ms2", 10.0, 1e-3),
    ("vdv_ms175", 10.0, 1e-3),
];
const N_FIG: usize = FIGURES.len();

/// What must not change inside a piece: the number of events and the flags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
struct Signature {
    events: usize,
    bottomed: bool,
    liftoff: bool,
}

/// One exact crossing as the table keeps it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Node {
    fig: [f64; N_FIG],
    sig: Signature,
}

impl Node {
    fn of(r: &CrossingResult, design: &HarvesterDesign) -> Self {
        // The generator decays analytically from the clear time to the end (docs/model.md §2.3).
        let u_clear = if design.mmr {
            r.end_state.u * (design.spin_down_rate() * (r.duration_s - r.clear_s)).exp()
        } else {
            0.0
        };
        Self {
            fig: [
                r.energy_gen_j,
                r.tyre_work_j,
                r.peak_power_gen_w,
                r.max_stroke_m,
                r.peak_body_accel_g,
                u_clear,
                r.clear_s,
                r.wk_peak_ms2,
                r.mtvv_ms2,
                r.vdv_ms175,
            ],
            sig: Signature {
                events: r.solver.events,
                bottomed: r.bottomed_out,
                liftoff: r.liftoff,
            },
        }
    }

    fn crossing(&self) -> TabulatedCrossing {
        let f = &self.fig;
        TabulatedCrossing {
            energy_gen_j: f[0],
            tyre_work_j: f[1],
            peak_power_gen_w: f[2],
            max_stroke_m: f[3],
            peak_body_accel_g: f[4],
            u_clear_mps: f[5],
            clear_s: f[6],
            wk_peak_ms2: f[7],
            mtvv_ms2: f[8],
            vdv_ms175: f[9],
            bottomed_out: self.sig.bottomed,
        }
    }
}

/// One cubic in speed over [lo, hi], nodes at lo + k·(hi − lo)/3; `exact` when it failed at
/// the narrowest width.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Leaf {
    lo: f64,
    hi: f64,
    nodes: [Node; 4],
    exact: bool,
}

impl Leaf {
    fn speeds(lo: f64, hi: f64) -> [f64; 4] {
        let h = (hi - lo) / 3.0;
        [lo, lo + h, lo + 2.0 * h, hi]
    }

    fn value(&self, speed: f64) -> Node {
        let xs = Leaf::speeds(self.lo, self.hi);
        let mut node = self.nodes[0];
        for (q, v) in node.fig.iter_mut().enumerate() {
            *v = lagrange(&xs, &self.nodes.map(|n| n.fig[q]), speed);
        }
        node
    }
}

/// The figures at one u₀ over the panel: leaves in speed order, gaps between them (around an
/// event change) left to the ODE.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Row {
    u0: f64,
    leaves: Vec<Leaf>,
}

impl Row {
    /// The row's figures at `speed`; None in a gap or an exact leaf.
    fn at(&self, speed: f64) -> Option<Node> {
        let i = self.leaves.partition_point(|l| l.hi < speed);
        let leaf = self.leaves.get(i)?;
        (leaf.lo <= speed && !leaf.exact).then(|| leaf.value(speed))
    }
}

/// One panel of speeds, built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Panel {
    rows: Vec<Row>,
    /// Per cell between rows j and j + 1: speed ranges left to the ODE where checks failed at
    /// the closest row spacing ...
    exact_ranges: Vec<Vec<(f64, f64)>>,
    /// ... and whether the cell was left to the ODE whole, not refined to the end for want
    /// of budget.
    unrefined: Vec<bool>,
    /// What building it cost and how close its checks came.
    pub stats: PanelStats,
}

/// What building a panel spent and found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PanelStats {
    /// Exact crossings run (nodes and checks).
    pub exact_crossings: usize,
    /// Largest relative error of an accepted check in the energies, the tyre work and what is
    /// carried (the generator speed and the clear time; held to table_tol).
    pub worst_energy_error: f64,
    /// Largest relative error of an accepted check in the peaks (power, stroke, body
    /// acceleration; held to 10 × table_tol).
    pub worst_peak_error: f64,
    /// Largest energy-balance residual of the exact crossings, relative to the cover work.
    pub worst_balance: f64,
}

/// Where a crossing's figures come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lookup {
    /// Interpolated from the table, within its tolerance.
    Served(TabulatedCrossing),
    /// Out of the table's range, or in a spot left to the ODE, and which.
    Exact(OdeReason),
}

/// Why a crossing that starts with the cover at rest runs the ODE, not a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdeReason {
    /// No panel was built for its vehicle, design, tyre and speed: too few crossings there to
    /// pay for one, or `--exact` (the run's choice, not the panel's).
    NoTable,
    /// The panel has its row from rest only and the generator still spins.
    NoSpinRows,
    /// The generator spins faster than the panel's top row ([`MAX_TABLE_U0`]).
    SpinAboveTable,
    /// A row bracketing the crossing has no validated leaf at its speed: the sliver around an
    /// event change, or a leaf that failed at the narrowest width.
    RowNotValidated,
    /// The rows bracketing its spin differ in their event sequence at its speed.
    EventsDiffer,
    /// The checks between the rows failed there at the closest row spacing.
    CheckFailed,
    /// Its cell between two rows was not refined to the end: the panel's budget ran out.
    OutOfBudget,
}

impl OdeReason {
    /// Every reason, in a fixed order: counts and codes per reason are indexed by it
    /// ([`OdeReason::index`]).
    pub const ALL: [OdeReason; 7] = [
        OdeReason::NoTable,
        OdeReason::NoSpinRows,
        OdeReason::SpinAboveTable,
        OdeReason::RowNotValidated,
        OdeReason::EventsDiffer,
        OdeReason::CheckFailed,
        OdeReason::OutOfBudget,
    ];

    /// Its place in [`OdeReason::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name summary.json uses.
    pub fn name(self) -> &'static str {
        match self {
            OdeReason::NoTable => "no_table",
            OdeReason::NoSpinRows => "no_spin_rows",
            OdeReason::SpinAboveTable => "spin_above_table",
            OdeReason::RowNotValidated => "row_not_validated",
            OdeReason::EventsDiffer => "events_differ",
            OdeReason::CheckFailed => "check_failed",
            OdeReason::OutOfBudget => "out_of_budget",
        }
    }
}

/// The exact crossings a table is built from: one vehicle, design, tyre and tolerance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableInputs {
    /// The harvester design.
    pub design: HarvesterDesign,
    /// The vehicle model (docs/model.md §3).
    pub vehicle: Vehicle,
    /// The tyre's ground input (docs/model.md §4).
    pub tyre: Tyre,
    /// The exact crossings' solver settings.
    pub options: CrossingOptions,
    /// Relative error allowed for energies and tyre work; 10 × for peaks.
    pub table_tol: f64,
}

/// The panel a speed falls in (None outside the range).
pub fn panel_of(speed: f64) -> Option<usize> {
    if !(SLOWEST..=FASTEST).contains(&speed) {
        return None;
    }
    let k = ((PANELS_PER_OCTAVE * (speed / SLOWEST).log2()).floor() as usize).min(panels() - 1);
    // The rounding of log2 can put a speed at a boundary one panel off: correct it.
    Some(match panel_bounds(k) {
        (lo, _) if speed < lo => k - 1,
        (_, hi) if speed >= hi && k + 1 < panels() => k + 1,
        _ => k,
    })
}

impl TableInputs {
    /// The exact crossing at `speed` from the cover at rest with the generator at `u0`
    /// (direct drive has no free generator: u₀ is 0).
    pub fn exact(&self, speed: f64, u0: f64) -> Result<CrossingResult> {
        let mut start = HarvesterState::at_rest(&self.design);
        if self.design.mmr {
            start.u = u0;
        }
        simulate_crossing(
            &self.design,
            &self.vehicle,
            speed,
            self.tyre,
            &start,
            &self.options,
        )
    }

    /// Builds panel `k` (see [`panel_bounds`]): with `spin_budget`, for every inherited
    /// generator speed up to [`MAX_TABLE_U0`], spending at most about that many exact crossings
    /// (past it, what still fails runs the ODE; a busy panel is worth more); else for crossings
    /// from rest only (one row, 30–100 exact crossings).
    pub fn build_panel(&self, k: usize, spin_budget: Option<usize>) -> Result<Panel> {
        self.build_panel_until(k, spin_budget, &|| false)
    }

    /// As [`TableInputs::build_panel`], asking `stop` before each exact crossing: once it says
    /// true, the build ends with [`CoreError::Stopped`] (a panel costs up to minutes of exact
    /// crossings; an interrupted run must not wait for it).
    pub fn build_panel_until(
        &self,
        k: usize,
        spin_budget: Option<usize>,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Panel> {
        let mut b = Builder {
            inputs: self,
            stop,
            lo: panel_bounds(k).0,
            hi: panel_bounds(k).1,
            memo: BTreeMap::new(),
            stats: PanelStats::default(),
            budget: spin_budget.unwrap_or(REST_BUDGET),
        };
        let with_spin = spin_budget.is_some();
        let mut start = vec![0.0];
        if self.design.mmr && with_spin {
            let slowest = (2.0 * REST_ENERGY_J / self.design.generator_mass()).sqrt();
            start.push(slowest);
            start.extend(START_U0.iter().filter(|&&u| u > slowest));
            start.push(MAX_TABLE_U0);
        }
        let mut rows = Vec::new();
        for &u0 in &start {
            rows.push(b.row(u0)?);
        }
        let cells = rows.len().saturating_sub(1);
        let mut panel = Panel {
            exact_ranges: vec![Vec::new(); cells],
            unrefined: vec![false; cells],
            rows,
            stats: PanelStats::default(),
        };
        b.check_between_rows(&mut panel)?;
        panel.stats = b.stats;
        Ok(panel)
    }
}

impl Panel {
    /// Whether the panel is one [`TableInputs::build_panel`] could have made for panel `k`:
    /// rows from rest upward in order, each covering the panel with ordered leaves of finite
    /// figures, and a list of ODE ranges per cell (a panel read back from a file is checked
    /// before it serves).
    pub fn is_consistent(&self, k: usize) -> bool {
        let Some(first) = self.rows.first() else {
            return false;
        };
        let (lo, hi) = panel_bounds(k);
        let slack = 1e-9 * hi;
        let rows_ordered = self.rows.windows(2).all(|w| w[0].u0 < w[1].u0);
        let leaves_ok = self.rows.iter().all(|r| {
            !r.leaves.is_empty()
                && r.leaves.windows(2).all(|w| w[0].hi <= w[1].lo)
                && r.leaves.iter().all(|l| {
                    lo - slack <= l.lo
                        && l.lo < l.hi
                        && l.hi <= hi + slack
                        && l.nodes.iter().all(|n| n.fig.iter().all(|x| x.is_finite()))
                })
        });
        first.u0 == 0.0
            && self
                .rows
                .iter()
                .all(|r| (0.0..=MAX_TABLE_U0).contains(&r.u0))
            && rows_ordered
            && leaves_ok
            && self.exact_ranges.len() + 1 == self.rows.len()
            && self.unrefined.len() == self.exact_ranges.len()
    }

    /// Rows, leaves, leaves left to the ODE, and ranges between rows left to the ODE (a cell
    /// left whole counts as one).
    pub fn shape(&self) -> [usize; 4] {
        let leaves = self.rows.iter().map(|r| r.leaves.len()).sum();
        let exact = self
            .rows
            .iter()
            .flat_map(|r| &r.leaves)
            .filter(|l| l.exact)
            .count();
        let ranges = self.exact_ranges.iter().map(Vec::len).sum::<usize>()
            + self.unrefined.iter().filter(|&&u| u).count();
        [self.rows.len(), leaves, exact, ranges]
    }

    /// The tabulated crossing at `speed` (inside this panel) from rest with `u0` at the rack.
    pub fn lookup(&self, speed: f64, u0: f64, design: &HarvesterDesign) -> Lookup {
        match self.node(speed, u0, design) {
            Ok(n) => Lookup::Served(n.crossing()),
            Err(why) => Lookup::Exact(why),
        }
    }

    /// As [`Panel::lookup`], with the figures as the panel keeps them.
    fn node(
        &self,
        speed: f64,
        u0: f64,
        design: &HarvesterDesign,
    ) -> std::result::Result<Node, OdeReason> {
        let at_rest = 0.5 * design.generator_mass() * u0 * u0 < REST_ENERGY_J;
        if at_rest {
            return self.rows[0].at(speed).ok_or(OdeReason::RowNotValidated);
        }
        if self.rows.len() == 1 {
            return Err(OdeReason::NoSpinRows);
        }
        self.between_rows(speed, u0)
    }

    /// Whether the panel's figures at `speed` and `u0` are within `inputs.table_tol` of the
    /// exact crossing there (peaks within 10 ×), with its event sequence; None where the panel
    /// does not serve that crossing. A panel read back from a file is checked so before it
    /// serves.
    pub fn agrees_with_exact(
        &self,
        inputs: &TableInputs,
        speed: f64,
        u0: f64,
    ) -> Result<Option<bool>> {
        let Ok(got) = self.node(speed, u0, &inputs.design) else {
            return Ok(None);
        };
        let exact = Node::of(&inputs.exact(speed, u0)?, &inputs.design);
        Ok(Some(
            error(&got, &exact).is_some_and(|e| within(&e, inputs.table_tol)),
        ))
    }

    /// The cell of `u0` between two rows, if inside the table.
    fn cell(&self, u0: f64) -> Option<usize> {
        let last = self.rows.last()?.u0;
        if !(0.0..=last).contains(&u0) {
            return None;
        }
        Some(
            self.rows
                .partition_point(|r| r.u0 <= u0)
                .clamp(1, self.rows.len() - 1)
                - 1,
        )
    }

    /// The polynomial in u₀ through up to 4 rows around cell j at `speed` that share the
    /// event sequence of the two rows bracketing u₀ (why not, when those two differ or the
    /// spot is left to the ODE).
    fn between_rows(&self, speed: f64, u0: f64) -> std::result::Result<Node, OdeReason> {
        // Never between rest and the slowest spin (see START_U0), which lookup sends to the
        // row from rest.
        let j = self
            .cell(u0)
            .filter(|&j| j > 0)
            .ok_or(OdeReason::SpinAboveTable)?;
        if self.unrefined[j] {
            return Err(OdeReason::OutOfBudget);
        }
        if self.exact_ranges[j]
            .iter()
            .any(|&(a, b)| (a..=b).contains(&speed))
        {
            return Err(OdeReason::CheckFailed);
        }
        let row = |i: usize| self.rows[i].at(speed).ok_or(OdeReason::RowNotValidated);
        let (lo, hi) = (row(j)?, row(j + 1)?);
        if lo.sig != hi.sig {
            return Err(OdeReason::EventsDiffer);
        }
        let same = |i: usize| self.rows[i].at(speed).filter(|n| n.sig == lo.sig);
        let mut picked = vec![(self.rows[j].u0, lo), (self.rows[j + 1].u0, hi)];
        let (mut left, mut right) = (j, j + 1);
        while picked.len() < 4 {
            // Never down to the row from rest (see START_U0).
            if let Some(n) = left.checked_sub(1).filter(|&i| i > 0).and_then(same) {
                left -= 1;
                picked.push((self.rows[left].u0, n));
            } else if let Some(n) = (right + 1 < self.rows.len())
                .then(|| same(right + 1))
                .flatten()
            {
                right += 1;
                picked.push((self.rows[right].u0, n));
            } else {
                break;
            }
        }
        let ws: Vec<f64> = picked.iter().map(|p| p.0).collect();
        let mut out = lo;
        for (q, v) in out.fig.iter_mut().enumerate() {
            let ys: Vec<f64> = picked.iter().map(|p| p.1.fig[q]).collect();
            *v = lagrange(&ws, &ys, u0);
        }
        Ok(out)
    }

    /// Whether the rows bracketing u₀ differ in their event sequence at `speed`.
    fn rows_differ(&self, speed: f64, u0: f64) -> bool {
        let Some(j) = self.cell(u0) else {
            return false;
        };
        match (self.rows[j].at(speed), self.rows[j + 1].at(speed)) {
            (Some(a), Some(b)) => a.sig != b.sig,
            _ => false,
        }
    }
}

/// The polynomial through (xs, ys) at x.
fn lagrange(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let mut sum = 0.0;
    for (i, (&xi, &yi)) in xs.iter().zip(ys).enumerate() {
        let mut w = 1.0;
        for (m, &xm) in xs.iter().enumerate() {
            if m != i {
                w *= (x - xm) / (xi - xm);
            }
        }
        sum += w * yi;
    }
    sum
}

/// The errors of `got` against `exact` per figure, relative to the exact figure (or to the
/// figure's floor under it); None when the event sequence differs or an error is not finite.
fn error(got: &Node, exact: &Node) -> Option<Errors> {
    if got.sig != exact.sig {
        return None;
    }
    let mut errors = [0.0; N_FIG];
    for (q, (err, &(_, _, floor))) in errors.iter_mut().zip(&FIGURES).enumerate() {
        let e = exact.fig[q];
        *err = (got.fig[q] - e).abs() / e.abs().max(floor);
        if !err.is_finite() {
            return None;
        }
    }
    Some(errors)
}

/// Relative errors per figure.
type Errors = [f64; N_FIG];

/// Whether every error is within `tol` (times the figure's share of it).
fn within(errors: &Errors, tol: f64) -> bool {
    errors.iter().zip(&FIGURES).all(|(e, f)| *e <= f.1 * tol)
}

/// The larger of two sets of errors, figure by figure.
fn worse(a: Errors, b: &Errors) -> Errors {
    let mut out = a;
    for (o, e) in out.iter_mut().zip(b) {
        *o = o.max(*e);
    }
    out
}

/// What the checks of one cell between rows found.
struct CellCheck {
    /// The speeds checked, in order.
    speeds: Vec<f64>,
    /// Indices of `speeds` where a check failed.
    failed: Vec<usize>,
    /// The bracketing rows differ in their event sequence somewhere.
    differ: bool,
}

impl CellCheck {
    fn passed(&self) -> bool {
        self.failed.is_empty() && !self.differ
    }
}

/// Builds one panel: the exact crossings met so far, and the tally.
struct Builder<'a> {
    inputs: &'a TableInputs,
    /// Asked before each exact crossing: true ends the build.
    stop: &'a (dyn Fn() -> bool + Sync),
    lo: f64,
    hi: f64,
    /// Exact crossings by (speed, u₀) bits: a point met twice runs once.
    memo: BTreeMap<(u64, u64), Node>,
    stats: PanelStats,
    /// Most exact crossings to spend.
    budget: usize,
}

impl Builder<'_> {
    /// Exact crossings at `points`, in parallel, into the memo.
    fn run(&mut self, points: &[(f64, f64)]) -> Result<()> {
        let mut missing: Vec<(f64, f64)> = points
            .iter()
            .copied()
            .filter(|&(v, u)| !self.memo.contains_key(&(v.to_bits(), u.to_bits())))
            .collect();
        missing.dedup();
        let results: Vec<Result<CrossingResult>> = missing
            .par_iter()
            .map(|&(v, u)| {
                if (self.stop)() {
                    return Err(CoreError::Stopped);
                }
                self.inputs.exact(v, u)
            })
            .collect();
        for (&(v, u), r) in missing.iter().zip(results) {
            let r = r?;
            let cover_work = (r.tyre_work_j + r.gravity_work_j).abs().max(1.0);
            let balance = (r.balance_residual_j / cover_work).abs();
            self.stats.worst_balance = self.stats.worst_balance.max(balance);
            self.stats.exact_crossings += 1;
            let node = Node::of(&r, &self.inputs.design);
            self.memo.insert((v.to_bits(), u.to_bits()), node);
        }
        Ok(())
    }

    fn node(&mut self, v: f64, u: f64) -> Result<Node> {
        self.run(&[(v, u)])?;
        Ok(self.memo[&(v.to_bits(), u.to_bits())])
    }

    fn budget_left(&self) -> bool {
        self.stats.exact_crossings < self.budget
    }

    /// The row at `u0`: cut at every event change found, each piece covered by leaves.
    fn row(&mut self, u0: f64) -> Result<Row> {
        let n = ROW_SAMPLES;
        let speeds: Vec<f64> = (0..=n)
            .map(|i| self.lo + (self.hi - self.lo) * i as f64 / n as f64)
            .collect();
        let points: Vec<(f64, f64)> = speeds.iter().map(|&v| (v, u0)).collect();
        self.run(&points)?;
        let mut leaves = Vec::new();
        let mut piece_lo = self.lo;
        for pair in speeds.windows(2) {
            let (mut a, b) = (pair[0], pair[1]);
            while self.node(a, u0)?.sig != self.node(b, u0)?.sig {
                let (left, right) = self.event_change(a, b, u0)?;
                self.cover(piece_lo, left, u0, &mut leaves)?;
                piece_lo = right;
                a = right;
            }
        }
        self.cover(piece_lo, self.hi, u0, &mut leaves)?;
        Ok(Row { u0, leaves })
    }

    /// Bisects [a, b] (signatures differ at its ends) to the first change: the last speed
    /// with a's signature and the first without it, EVENT_CHANGE_SHARE apart.
    fn event_change(&mut self, mut a: f64, mut b: f64, u0: f64) -> Result<(f64, f64)> {
        let sig = self.node(a, u0)?.sig;
        while b - a > EVENT_CHANGE_SHARE * a {
            let mid = 0.5 * (a + b);
            if self.node(mid, u0)?.sig == sig {
                a = mid;
            } else {
                b = mid;
            }
        }
        Ok((a, b))
    }

    /// Leaves over one piece [a, b] of a row.
    fn cover(&mut self, a: f64, b: f64, u0: f64, out: &mut Vec<Leaf>) -> Result<()> {
        if b <= a {
            return Ok(());
        }
        let w = (b - a) / START_LEAVES as f64;
        for i in 0..START_LEAVES {
            let lo = a + w * i as f64;
            let hi = if i + 1 == START_LEAVES { b } else { lo + w };
            self.leaf(lo, hi, u0, out)?;
        }
        Ok(())
    }

    /// One leaf over [lo, hi], halved until its cubic meets the tolerance at the midpoints
    /// between its nodes with the same event sequence throughout.
    fn leaf(&mut self, lo: f64, hi: f64, u0: f64, out: &mut Vec<Leaf>) -> Result<()> {
        let xs = Leaf::speeds(lo, hi);
        let mids = [
            0.5 * (xs[0] + xs[1]),
            0.5 * (xs[1] + xs[2]),
            0.5 * (xs[2] + xs[3]),
        ];
        let points: Vec<(f64, f64)> = xs.iter().chain(&mids).map(|&v| (v, u0)).collect();
        self.run(&points)?;
        let mut nodes = [self.node(xs[0], u0)?; 4];
        for (n, &v) in nodes.iter_mut().zip(&xs) {
            *n = self.node(v, u0)?;
        }
        let mut leaf = Leaf {
            lo,
            hi,
            nodes,
            exact: false,
        };
        let same_sig = nodes.iter().all(|n| n.sig == nodes[0].sig);
        let mut worst = [0.0; N_FIG];
        let mut passed = same_sig;
        for &v in &mids {
            let exact = self.node(v, u0)?;
            match error(&leaf.value(v), &exact) {
                Some(e) if within(&e, LEAF_CHECK_SHARE * self.inputs.table_tol) => {
                    worst = worse(worst, &e)
                }
                _ => passed = false,
            }
        }
        if passed {
            self.note_worst(&worst);
            out.push(leaf);
            return Ok(());
        }
        if hi - lo > MIN_LEAF_SHARE * lo && self.budget_left() {
            let mid = 0.5 * (lo + hi);
            self.leaf(lo, mid, u0, out)?;
            return self.leaf(mid, hi, u0, out);
        }
        leaf.exact = true;
        out.push(leaf);
        Ok(())
    }

    /// Checks the polynomial in u₀ between neighbouring rows (see [`Builder::cell_check`]) and
    /// adds a row where a check fails, in sweeps of ever closer rows ([`ROW_SHARES`]) so that a
    /// budget is spent across the whole range of spins, not on the first hard cell; then marks
    /// what still fails for the ODE.
    fn check_between_rows(&mut self, panel: &mut Panel) -> Result<()> {
        for &share in &ROW_SHARES {
            if !self.budget_left() {
                break;
            }
            // Cell 0, between rest and the slowest spin, is never interpolated (START_U0).
            let mut j = 1;
            while j + 1 < panel.rows.len() && self.budget_left() {
                let (u_lo, u_hi) = (panel.rows[j].u0, panel.rows[j + 1].u0);
                if u_hi - u_lo > share * u_hi && !self.cell_check(panel, j)?.passed() {
                    let u = 0.5 * (u_lo + u_hi);
                    let row = self.row(u)?;
                    panel.rows.insert(j + 1, row);
                    panel.exact_ranges.insert(j + 1, Vec::new());
                    panel.unrefined.insert(j + 1, false);
                    // The new row changes the stencils of the cells around it: look again
                    // from the cell before.
                    j = (j - 1).max(1);
                    continue;
                }
                j += 1;
            }
        }
        let finest = ROW_SHARES[ROW_SHARES.len() - 1];
        for j in 1..panel.rows.len() - 1 {
            let check = self.cell_check(panel, j)?;
            let (u_lo, u_hi) = (panel.rows[j].u0, panel.rows[j + 1].u0);
            if check.failed.is_empty() {
                continue;
            }
            if u_hi - u_lo > finest * u_hi {
                // Not refined to the end (out of budget): none of the cell is trusted.
                panel.unrefined[j] = true;
                continue;
            }
            for &i in &check.failed {
                let a = if i == 0 { self.lo } else { check.speeds[i - 1] };
                let b = check.speeds.get(i + 1).copied().unwrap_or(self.hi);
                panel.exact_ranges[j].push((a, b));
            }
        }
        Ok(())
    }

    /// The checks of cell j (between rows j and j + 1): at the middle and the quarters of the
    /// cell (a kink in u₀ can hide from one point), at the ends and middle of every leaf of
    /// either row.
    fn cell_check(&mut self, panel: &Panel, j: usize) -> Result<CellCheck> {
        let (u_lo, u_hi) = (panel.rows[j].u0, panel.rows[j + 1].u0);
        let u = 0.5 * (u_lo + u_hi);
        let mut speeds: Vec<f64> = panel.rows[j]
            .leaves
            .iter()
            .chain(&panel.rows[j + 1].leaves)
            .flat_map(|l| [l.lo, 0.5 * (l.lo + l.hi), l.hi])
            .collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        let checks = [u, 0.5 * (u_lo + u), 0.5 * (u + u_hi)];
        let points: Vec<(f64, f64)> = checks
            .iter()
            .flat_map(|&u| speeds.iter().map(move |&v| (v, u)))
            .collect();
        self.run(&points)?;
        let mut check = CellCheck {
            speeds,
            failed: Vec::new(),
            differ: false,
        };
        for &u in &checks {
            let (f, d) = self.failing_speeds(panel, &check.speeds, u)?;
            check.failed.extend(f);
            check.differ |= d;
        }
        check.failed.sort_unstable();
        check.failed.dedup();
        Ok(check)
    }

    /// Indices of `speeds` where the panel, at u, serves a crossing outside the tolerance;
    /// and whether the bracketing rows differ in their event sequence somewhere (a row
    /// between them narrows the change down).
    fn failing_speeds(
        &mut self,
        panel: &Panel,
        speeds: &[f64],
        u: f64,
    ) -> Result<(Vec<usize>, bool)> {
        let mut failed = Vec::new();
        let mut worst = [0.0; N_FIG];
        let differ = speeds.iter().any(|&v| panel.rows_differ(v, u));
        for (i, &v) in speeds.iter().enumerate() {
            let Ok(got) = panel.between_rows(v, u) else {
                continue;
            };
            let exact = self.node(v, u)?;
            match error(&got, &exact) {
                Some(e) if within(&e, CHECK_SHARE * self.inputs.table_tol) => {
                    worst = worse(worst, &e)
                }
                _ => failed.push(i),
            }
        }
        if failed.is_empty() {
            self.note_worst(&worst);
        }
        Ok((failed, differ))
    }

    /// Keeps the largest errors of accepted checks, for energies and for peaks.
    fn note_worst(&mut self, errors: &Errors) {
        for (e, &(_, share, _)) in errors.iter().zip(&FIGURES) {
            let worst = if share > 1.0 {
                &mut self.stats.worst_peak_error
            } else {
                &mut self.stats.worst_energy_error
            };
            *worst = worst.max(*e);
        }
    }
}
