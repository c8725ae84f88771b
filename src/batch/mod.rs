//! Stage 3, the batch: every (site, lane, day type, replication) is one time-ordered sequence of
//! crossings with the harvester carried between them (docs/model.md §5), run in parallel; results
//! go to the caller's sink in a fixed order, a window of units at a time, so they do not depend
//! on the thread count and memory is bounded by the window, not by the year.
//!
//! Every crossing is checked as it is made: its energy balance (docs/model.md §6) within
//! `balance_tol` of the work on the cover, and every figure finite. A crossing that fails the
//! check fails its unit, naming site, lane, day type, vehicle and time.

pub mod tables;

use crate::cancel::Cancel;
use crate::scenario::{Direction, Lane, Scenario, Site};
use crate::traffic::synthetic::stream_seed;
use crate::traffic::{RecordedCrossing, TrafficPlan};
use crate::units::{DAY_S, MAX_CROSSING_SPEED_MPS, MIN_CROSSING_SPEED_MPS};
use anyhow::{anyhow, Result};
use bumpyield_core::{
    CrossingResult, HarvesterDesign, Lookup, OdeReason, Panel, SiteState, TabulatedCrossing,
};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use tables::{simulated_panel, Combination, Tables};

/// One sequence of the batch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unit {
    pub site: usize,
    pub lane: usize,
    pub day_type: String,
    pub replication: u32,
}

/// Why a crossing was counted and not simulated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotSimulated {
    /// Too light to move the cover (a bicycle, a pedestrian: docs/model.md §3.1).
    TooLight,
    /// Slower than the model's crossing range: stopped on the bump (a queue).
    Stopped,
    /// Faster than the model's crossing range.
    TooFast,
}

/// One crossing of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossingRow {
    /// Seconds since midnight when the front axle reached x_0.
    pub time_s: f64,
    /// How long the vehicle waited for the previous one to clear the harvester (s).
    pub waited_s: f64,
    pub vehicle_id: String,
    /// The vehicle's label (its key in the scenario's vehicle set, or its vClass).
    pub vehicle: String,
    pub speed_mps: f64,
    pub energy_load_j: f64,
    pub energy_gen_j: f64,
    pub peak_power_load_w: f64,
    pub max_stroke_m: f64,
    pub bottomed_out: bool,
    pub peak_body_accel_g: f64,
    /// ISO 2631-1 comfort at the driver's seat: Wk-weighted peak (m/s²), MTVV (m/s²), VDV
    /// (m/s^1.75); 0 for a vehicle counted, not simulated.
    pub wk_peak_ms2: f64,
    pub mtvv_ms2: f64,
    pub vdv_ms175: f64,
    pub tyre_work_j: f64,
    /// Where the figures came from.
    pub source: Source,
}

/// Where a crossing row's figures came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A vehicle counted, not simulated, and why: no figures.
    Counted(NotSimulated),
    /// A crossing table.
    Table,
    /// The ODE, and why not a table.
    Ode(OdeReason),
}

impl CrossingRow {
    /// Why the vehicle was counted, not simulated (None for a crossing simulated).
    pub fn not_simulated(&self) -> Option<NotSimulated> {
        match self.source {
            Source::Counted(why) => Some(why),
            Source::Table | Source::Ode(_) => None,
        }
    }

    /// A vehicle that is counted but not simulated: no energy, no effect on the harvester.
    fn counted(arrival: &RecordedCrossing, why: NotSimulated) -> Self {
        Self {
            time_s: arrival.time_s,
            waited_s: 0.0,
            vehicle_id: arrival.vehicle_id.clone(),
            vehicle: arrival.label.clone(),
            speed_mps: arrival.speed_mps,
            energy_load_j: 0.0,
            energy_gen_j: 0.0,
            peak_power_load_w: 0.0,
            max_stroke_m: 0.0,
            bottomed_out: false,
            peak_body_accel_g: 0.0,
            wk_peak_ms2: 0.0,
            mtvv_ms2: 0.0,
            vdv_ms175: 0.0,
            tyre_work_j: 0.0,
            source: Source::Counted(why),
        }
    }

    fn simulated(
        arrival: &RecordedCrossing,
        time_s: f64,
        r: &CrossingResult,
        why: OdeReason,
    ) -> Self {
        Self {
            time_s,
            waited_s: time_s - arrival.time_s,
            vehicle_id: arrival.vehicle_id.clone(),
            vehicle: arrival.label.clone(),
            speed_mps: arrival.speed_mps,
            energy_load_j: r.energy_load_j,
            energy_gen_j: r.energy_gen_j,
            peak_power_load_w: r.peak_power_load_w,
            max_stroke_m: r.max_stroke_m,
            bottomed_out: r.bottomed_out,
            peak_body_accel_g: r.peak_body_accel_g,
            wk_peak_ms2: r.wk_peak_ms2,
            mtvv_ms2: r.mtvv_ms2,
            vdv_ms175: r.vdv_ms175,
            tyre_work_j: r.tyre_work_j,
            source: Source::Ode(why),
        }
    }

    /// Whether every figure of the row that reaches an output is finite.
    fn figures_finite(&self) -> bool {
        [
            self.energy_load_j,
            self.energy_gen_j,
            self.peak_power_load_w,
            self.max_stroke_m,
            self.peak_body_accel_g,
            self.wk_peak_ms2,
            self.mtvv_ms2,
            self.vdv_ms175,
            self.tyre_work_j,
            self.time_s,
        ]
        .iter()
        .all(|x| x.is_finite())
    }

    /// What is wrong with a row read back from a file (a shard's units): a figure not finite
    /// or negative where it cannot be, a simulated vehicle the scenario does not have, a
    /// counted one with figures, a name with control characters. None for a sound row.
    pub fn fault(&self, scenario: &Scenario) -> Option<String> {
        if !(self.figures_finite() && self.speed_mps.is_finite() && self.waited_s.is_finite()) {
            return Some("a figure that is not finite".into());
        }
        let names = [&self.vehicle, &self.vehicle_id];
        if names
            .iter()
            .any(|n| n.is_empty() || n.chars().any(char::is_control))
        {
            return Some("an empty name or one with control characters".into());
        }
        let negative = [
            self.speed_mps,
            self.waited_s,
            self.energy_load_j,
            self.energy_gen_j,
            self.max_stroke_m,
        ]
        .iter()
        .any(|x| *x < 0.0);
        if negative {
            return Some("a speed, wait, energy or stroke below zero".into());
        }
        match self.source {
            Source::Table | Source::Ode(_) if !scenario.vehicles.contains_key(&self.vehicle) => {
                Some(format!(
                    "vehicle `{}`, which the scenario does not have",
                    self.vehicle
                ))
            }
            Source::Counted(_) if self.energy_gen_j != 0.0 || self.tyre_work_j != 0.0 => {
                Some("a vehicle counted, not simulated, with energies".into())
            }
            Source::Table | Source::Ode(_)
                if !(MIN_CROSSING_SPEED_MPS..=MAX_CROSSING_SPEED_MPS).contains(&self.speed_mps) =>
            {
                Some(format!(
                    "a simulated crossing at {:e} m/s, outside the {MIN_CROSSING_SPEED_MPS} to {MAX_CROSSING_SPEED_MPS} m/s the model runs",
                    self.speed_mps
                ))
            }
            _ => None,
        }
    }

    fn tabulated(
        arrival: &RecordedCrossing,
        time_s: f64,
        t: &TabulatedCrossing,
        design: &HarvesterDesign,
    ) -> Self {
        let share = design.load_share();
        Self {
            time_s,
            waited_s: time_s - arrival.time_s,
            vehicle_id: arrival.vehicle_id.clone(),
            vehicle: arrival.label.clone(),
            speed_mps: arrival.speed_mps,
            energy_load_j: t.energy_gen_j * share,
            energy_gen_j: t.energy_gen_j,
            peak_power_load_w: t.peak_power_gen_w * share,
            max_stroke_m: t.max_stroke_m,
            bottomed_out: t.bottomed_out,
            peak_body_accel_g: t.peak_body_accel_g,
            wk_peak_ms2: t.wk_peak_ms2,
            mtvv_ms2: t.mtvv_ms2,
            vdv_ms175: t.vdv_ms175,
            tyre_work_j: t.tyre_work_j,
            source: Source::Table,
        }
    }
}

/// Why a unit gave no rows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UnitFailure {
    /// A crossing failed (the solver, a bad vehicle): the message says which.
    Failed(String),
    /// A crossing's energy balance or one of its figures failed the check.
    CheckFailed(String),
    /// The run was interrupted before the unit ran.
    Interrupted,
}

impl std::fmt::Display for UnitFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UnitFailure::Failed(m) | UnitFailure::CheckFailed(m) => f.write_str(m),
            UnitFailure::Interrupted => f.write_str("interrupted"),
        }
    }
}

/// A unit's crossings, or why it has none.
pub type UnitOutcome = std::result::Result<Vec<CrossingRow>, UnitFailure>;

/// What a batch run needs besides the scenario and its traffic.
pub struct BatchSettings<'a> {
    /// Largest energy-balance residual accepted, relative to the work on the cover.
    pub balance_tol: f64,
    pub cancel: &'a Cancel,
    /// Called with the number of units done so far.
    pub progress: &'a (dyn Fn(usize) + Sync),
    /// The run's crossing tables (none with `--exact`).
    pub tables: &'a Tables,
}

/// Runs `work` on a pool of `threads` workers (the global pool, all cores, when None); results
/// never depend on the count, because every parallel collect keeps its input order.
pub fn on_threads<T: Send>(threads: Option<usize>, work: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| anyhow!("--threads {n}: {e}"))?
            .install(work)),
        None => Ok(work()),
    }
}

/// Every unit of a scenario, in output order: site, lane, day type, replication.
pub fn units(scenario: &Scenario) -> Vec<Unit> {
    let day_types: Vec<String> = scenario.calendar.weights().keys().cloned().collect();
    let mut out = Vec::new();
    for (site, s) in scenario.sites.iter().enumerate() {
        for lane in 0..s.lanes.len() {
            for day_type in &day_types {
                for replication in 0..scenario.replications {
                    out.push(Unit {
                        site,
                        lane,
                        day_type: day_type.clone(),
                        replication,
                    });
                }
            }
        }
    }
    out
}

/// Arrivals at least this far apart (s) split a unit into stretches that run at the same time,
/// each from a harvester at rest: docs/model.md §5 makes a crossing independent of the earlier ones
/// once the cover is at rest and the generator holds under 1e-9 J, which a minute of spin-down
/// gives almost always (the thesis design needs about 22 s from a generator at 2 m/s: §2.3's
/// λ = C_e/M_e = 0.65 /s). Each such gap is
/// checked once its stretch has run; where it did not hold, the next stretch runs again from
/// the harvester the earlier one left. The split depends on the arrivals only, so results do
/// not depend on the thread count.
const STRETCH_GAP_S: f64 = 60.0;
/// Generator energy under which the next crossing is independent of the earlier ones (J, §5).
const INDEPENDENT_ENERGY_J: f64 = 1e-9;
/// Units in flight per worker thread: enough to keep every core busy across uneven units,
/// few enough that memory holds a handful of lane-days, not a year.
const UNITS_IN_FLIGHT_PER_THREAD: usize = 4;

/// A vehicle of a unit as the tables know it: its class and the mass it was scaled to.
type VehicleKey = (String, Option<u64>);

/// One unit's arrivals and the harvester it runs on, split into stretches at long gaps.
struct UnitPlan<'s> {
    site: &'s Site,
    lane: &'s Lane,
    design: HarvesterDesign,
    stretches: Vec<Vec<RecordedCrossing>>,
    /// Per vehicle of the unit, its tables by panel of speed.
    tables: BTreeMap<VehicleKey, Vec<Option<Arc<Panel>>>>,
    /// Why the unit's traffic could not be read back (module `traffic::spool`), if so.
    unreadable: Option<String>,
}

/// What one stretch gave: its rows and the harvester it left.
type StretchRun = std::result::Result<(Vec<CrossingRow>, SiteState), UnitFailure>;

/// The context every stretch of a run shares.
struct Batch<'a> {
    scenario: &'a Scenario,
    plan: &'a TrafficPlan,
    settings: &'a BatchSettings<'a>,
    /// The calendar's day types in order: a day type's index seeds its streams.
    day_types: Vec<String>,
}

/// Runs `units` on the current rayon pool, a window of units at a time (every stretch of the
/// window at once, see [`STRETCH_GAP_S`]), and hands each unit's outcome to `sink` in unit
/// order. `design_for(site)` picks each site's design (the scenario's own, or a candidate's in
/// `compare`). A unit that fails does not stop the others; an error of `sink` stops the run.
pub fn run(
    scenario: &Scenario,
    plan: &TrafficPlan,
    units: &[Unit],
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
    settings: &BatchSettings<'_>,
    sink: &mut dyn FnMut(&Unit, UnitOutcome) -> Result<()>,
) -> Result<()> {
    let batch = Batch {
        scenario,
        plan,
        settings,
        day_types: scenario.calendar.weights().into_keys().collect(),
    };
    let window = (UNITS_IN_FLIGHT_PER_THREAD * rayon::current_num_threads()).max(1);
    let done = AtomicUsize::new(0);
    for chunk in units.chunks(window) {
        for (unit, outcome) in chunk.iter().zip(batch.run_window(chunk, design_for, &done)) {
            if let Ok(rows) = &outcome {
                settings.tables.tally(rows);
            }
            sink(unit, outcome)?;
        }
    }
    Ok(())
}

impl Batch<'_> {
    fn run_window(
        &self,
        units: &[Unit],
        design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
        done: &AtomicUsize,
    ) -> Vec<UnitOutcome> {
        let progress = self.settings.progress;
        let plans: Vec<UnitPlan<'_>> = units
            .par_iter()
            .map(|unit| self.plan_unit(unit, design_for(unit.site)))
            .collect();
        let jobs: Vec<(usize, usize)> = plans
            .iter()
            .enumerate()
            .flat_map(|(u, p)| (0..p.stretches.len()).map(move |k| (u, k)))
            .collect();
        let left: Vec<AtomicUsize> = plans
            .iter()
            .map(|p| AtomicUsize::new(p.stretches.len()))
            .collect();
        let runs: Vec<StretchRun> = jobs
            .par_iter()
            .map(|&(u, k)| {
                let plan = &plans[u];
                let start = SiteState::new(plan.design.clone());
                let run = self.run_stretch(&units[u], plan, &plan.stretches[k], start);
                if left[u].fetch_sub(1, Ordering::Relaxed) == 1 {
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
                run
            })
            .collect();
        let mut runs = runs.into_iter();
        units
            .iter()
            .zip(&plans)
            .map(|(unit, plan)| {
                if plan.stretches.is_empty() {
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
                let ran: Vec<StretchRun> = runs.by_ref().take(plan.stretches.len()).collect();
                self.join_stretches(unit, plan, ran)
            })
            .collect()
    }

    /// A unit's rows from its stretches, in order: a stretch that did not start after an
    /// independent gap runs again from the harvester the one before it left.
    fn join_stretches(
        &self,
        unit: &Unit,
        plan: &UnitPlan<'_>,
        ran: Vec<StretchRun>,
    ) -> UnitOutcome {
        if let Some(e) = &plan.unreadable {
            return Err(UnitFailure::Failed(format!("{}: {e}", where_(plan, unit))));
        }
        let mut rows = Vec::new();
        let mut carried: Option<SiteState> = None;
        for (k, mut run) in ran.into_iter().enumerate() {
            if let Some(before) = carried.take() {
                let first = plan.stretches[k][0].time_s;
                let independent = before.clear_s() <= first
                    && before
                        .generator_energy_at(first)
                        .map_err(|e| UnitFailure::Failed(format!("{}: {e}", where_(plan, unit))))?
                        < INDEPENDENT_ENERGY_J;
                if !independent {
                    run = self.run_stretch(unit, plan, &plan.stretches[k], before);
                }
            }
            let (stretch_rows, after) = run?;
            rows.extend(stretch_rows);
            carried = Some(after);
        }
        Ok(rows)
    }

    /// The unit's arrivals, split at gaps of STRETCH_GAP_S or more.
    fn plan_unit<'s>(&'s self, unit: &Unit, design: HarvesterDesign) -> UnitPlan<'s> {
        let scenario = self.scenario;
        let site = &scenario.sites[unit.site];
        let lane = &site.lanes[unit.lane];
        let design = match lane.direction {
            Direction::Forward => design,
            Direction::Reverse => design.mirrored(),
        };
        let arrivals: Result<Vec<RecordedCrossing>> = self
            .plan
            .lane_day(unit.site, unit.lane, &unit.day_type)
            .map_or(Ok(Vec::new()), |traffic| {
                let seed = stream_seed(
                    scenario.seed,
                    &[
                        unit.site as u64,
                        unit.lane as u64,
                        self.day_index(&unit.day_type),
                        u64::from(unit.replication),
                    ],
                );
                traffic.arrivals(seed, &format!("{}/{}", site.id, lane.id), unit.replication)
            });
        let (arrivals, unreadable) = match arrivals {
            Ok(arrivals) => (arrivals, None),
            Err(e) => (Vec::new(), Some(crate::error_text(&e))),
        };
        let mut stretches: Vec<Vec<RecordedCrossing>> = Vec::new();
        let mut last_time = f64::NEG_INFINITY;
        for arrival in arrivals {
            let gap = arrival.time_s - last_time;
            last_time = arrival.time_s;
            match stretches.last_mut() {
                Some(stretch) if gap < STRETCH_GAP_S => stretch.push(arrival),
                _ => stretches.push(vec![arrival]),
            }
        }
        let group = tables::group_of(scenario, unit);
        let tables = self.unit_tables(&group, &design, site, &stretches);
        UnitPlan {
            site,
            lane,
            design,
            stretches,
            tables,
            unreadable,
        }
    }

    /// The tables of every vehicle the unit simulates, as its traffic group decided them.
    fn unit_tables(
        &self,
        group: &tables::TrafficGroup,
        design: &HarvesterDesign,
        site: &Site,
        stretches: &[Vec<RecordedCrossing>],
    ) -> BTreeMap<VehicleKey, Vec<Option<Arc<Panel>>>> {
        let mut out = BTreeMap::new();
        if self.settings.tables.is_empty() {
            return out;
        }
        for a in stretches.iter().flatten() {
            let Some(class) = &a.vehicle else { continue };
            let key = (class.clone(), a.mass_kg.map(f64::to_bits));
            if out.contains_key(&key) {
                continue;
            }
            let vehicle = &self.scenario.vehicles[class];
            let scaled = a.mass_kg.and_then(|m| vehicle.with_total_mass(m).ok());
            if let Some(combo) =
                Combination::of(design, scaled.as_ref().unwrap_or(vehicle), site.tyre)
            {
                out.insert(key, self.settings.tables.of(group, &combo));
            }
        }
        out
    }

    /// The table that serves `arrival`, if one was built for its vehicle and speed.
    fn table_for<'p>(plan: &'p UnitPlan<'_>, arrival: &RecordedCrossing) -> Option<&'p Panel> {
        let class = arrival.vehicle.as_ref()?;
        let panels = plan
            .tables
            .get(&(class.clone(), arrival.mass_kg.map(f64::to_bits)))?;
        panels.get(simulated_panel(arrival.speed_mps)?)?.as_deref()
    }

    /// Crosses the arrivals in time order from `harvester`, carrying it from one to the next.
    fn run_stretch(
        &self,
        unit: &Unit,
        plan: &UnitPlan<'_>,
        arrivals: &[RecordedCrossing],
        mut harvester: SiteState,
    ) -> StretchRun {
        let scenario = self.scenario;
        let mut rows = Vec::with_capacity(arrivals.len());
        for arrival in arrivals {
            if self.settings.cancel.is_cancelled() {
                return Err(UnitFailure::Interrupted);
            }
            let Some(class) = &arrival.vehicle else {
                rows.push(CrossingRow::counted(arrival, NotSimulated::TooLight));
                continue;
            };
            if arrival.speed_mps < MIN_CROSSING_SPEED_MPS {
                rows.push(CrossingRow::counted(arrival, NotSimulated::Stopped));
                continue;
            }
            if arrival.speed_mps > MAX_CROSSING_SPEED_MPS {
                rows.push(CrossingRow::counted(arrival, NotSimulated::TooFast));
                continue;
            }
            let failed = |e: String| {
                UnitFailure::Failed(format!(
                    "{}, vehicle {} ({class} at {:.2} m/s): {e}",
                    where_(plan, unit),
                    arrival.vehicle_id,
                    arrival.speed_mps
                ))
            };
            let vehicle = match arrival.mass_kg {
                Some(mass) => scenario.vehicles[class]
                    .with_total_mass(mass)
                    .map_err(|e| failed(e.to_string()))?,
                None => scenario.vehicles[class].clone(),
            };
            // A vehicle cannot drive through the one ahead: it reaches the bump once that one
            // is clear.
            let time_s = arrival.time_s.max(harvester.clear_s());
            let mut why = OdeReason::NoTable;
            if let Some(panel) = Self::table_for(plan, arrival) {
                let u0 = harvester
                    .state_at(time_s)
                    .map_err(|e| failed(e.to_string()))?
                    .u;
                match panel.lookup(arrival.speed_mps, u0, &plan.design) {
                    Lookup::Served(t) => {
                        harvester.carry_tabulated(time_s, &t);
                        let row = CrossingRow::tabulated(arrival, time_s, &t, &plan.design);
                        self.check_tabulated(&row, unit, plan)?;
                        rows.push(row);
                        continue;
                    }
                    Lookup::Exact(reason) => why = reason,
                }
            }
            let r = harvester
                .cross(
                    time_s,
                    &vehicle,
                    arrival.speed_mps,
                    plan.site.tyre,
                    &scenario.options,
                )
                .map_err(|e| failed(e.to_string()))?;
            let row = CrossingRow::simulated(arrival, time_s, &r, why);
            self.check(&r, &row, unit, plan)?;
            rows.push(row);
        }
        Ok((rows, harvester))
    }

    /// The crossing's energy balance (docs/model.md §6) within the tolerance of the work on the
    /// cover, and every figure that reaches an output finite.
    fn check(
        &self,
        r: &CrossingResult,
        row: &CrossingRow,
        unit: &Unit,
        plan: &UnitPlan<'_>,
    ) -> std::result::Result<(), UnitFailure> {
        let cover_work = r.tyre_work_j + r.gravity_work_j;
        let residual = r.balance_residual_j / cover_work.abs().max(1.0);
        let tol = self.settings.balance_tol;
        if residual.abs() <= tol && row.figures_finite() {
            return Ok(());
        }
        Err(UnitFailure::CheckFailed(format!(
            "{}, vehicle {} ({} at {:.3} m/s) at {} s: energy balance residual {residual:.2e} of the cover work (--balance-tol {tol:e}), energy to the load {} J",
            where_(plan, unit),
            row.vehicle_id,
            row.vehicle,
            row.speed_mps,
            row.time_s,
            r.energy_load_j
        )))
    }
}

impl Batch<'_> {
    /// A tabulated crossing's figures finite (its table's exact crossings passed the balance
    /// check when it was built).
    fn check_tabulated(
        &self,
        row: &CrossingRow,
        unit: &Unit,
        plan: &UnitPlan<'_>,
    ) -> std::result::Result<(), UnitFailure> {
        if row.figures_finite() {
            return Ok(());
        }
        Err(UnitFailure::CheckFailed(format!(
            "{}, vehicle {} ({} at {:.3} m/s) at {} s: the crossing table gave a figure that is not finite",
            where_(plan, unit),
            row.vehicle_id,
            row.vehicle,
            row.speed_mps,
            row.time_s
        )))
    }

    fn day_index(&self, day_type: &str) -> u64 {
        self.day_types
            .iter()
            .position(|d| d == day_type)
            .unwrap_or(0) as u64
    }
}

/// "site `S` lane `L`, DAY replication R".
fn where_(plan: &UnitPlan<'_>, unit: &Unit) -> String {
    format!(
        "site `{}` lane `{}`, {} replication {}",
        plan.site.id, plan.lane.id, unit.day_type, unit.replication
    )
}

/// Arrivals past midnight (a day's traffic that does not fit its day): their number.
pub fn past_midnight(rows: &[CrossingRow]) -> usize {
    rows.iter().filter(|r| r.time_s >= DAY_S).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use bumpyield_core::{Tyre, Vehicle};

    /// class-d at 5 mph at these times on one lane (the last one a minute and more after the
    /// one before: a stretch of its own), on the thesis design with load resistance `r_o`.
    const TIMES: [f64; 3] = [28_800.0, 28_803.0, 28_864.0];

    fn scenario(dir: &std::path::Path, r_o: f64) -> Scenario {
        let toml = format!(
            "[scenario]\nname = \"stretches\"\nrtol = 1e-9\n[calendar]\nyear = 2027\n\
             [designs.d]\nr_o = {r_o:?}\n[[site]]\nid = \"gate\"\ndesign = \"d\"\n\
             lanes = [{{ id = \"in\" }}]\n[[recorded]]\nfile = \"c.csv\"\nday_type = \"weekday\"\n"
        );
        let mut csv = String::from("time_s,site,lane,vehicle_id,vehicle,speed_mps\n");
        for (i, t) in TIMES.iter().enumerate() {
            csv.push_str(&format!("{t},gate,in,car{i},class-d,2.2352\n"));
        }
        std::fs::write(dir.join("scenario.toml"), toml).expect("write");
        std::fs::write(dir.join("c.csv"), csv).expect("write");
        Scenario::load(dir, None).expect("scenario")
    }

    /// The batch's energies, and those of crossing the arrivals with the harvester carried
    /// throughout.
    fn batch_and_carried(scenario: &Scenario) -> (Vec<f64>, Vec<f64>) {
        let design = scenario.designs["d"].clone();
        let all = units(scenario);
        let weekday: Vec<Unit> = all
            .into_iter()
            .filter(|u| u.day_type == "weekday")
            .collect();
        let plan = crate::traffic::materialize(scenario, &Cancel::default()).expect("traffic");
        let tables = Tables::none("exact", 1e-4);
        let settings = BatchSettings {
            balance_tol: 1e-6,
            cancel: &Cancel::default(),
            progress: &|_| {},
            tables: &tables,
        };
        let mut outcomes = Vec::new();
        run(
            scenario,
            &plan,
            &weekday,
            &|_| design.clone(),
            &settings,
            &mut |_, o| {
                outcomes.push(o);
                Ok(())
            },
        )
        .expect("batch");
        let rows = outcomes.remove(0).expect("the weekday runs");
        let vehicle = Vehicle::named("class-d").expect("library vehicle");
        let mut site = SiteState::new(design);
        let carried = TIMES
            .iter()
            .map(|&t| {
                let t = t.max(site.clear_s());
                site.cross(t, &vehicle, 2.2352, Tyre::Disc, &scenario.options)
                    .expect("crossing")
                    .energy_load_j
            })
            .collect();
        (rows.iter().map(|r| r.energy_load_j).collect(), carried)
    }

    #[test]
    fn a_stretch_after_a_long_gap_matches_carrying_the_harvester_throughout() {
        let dir = tempfile::tempdir().expect("temp dir");
        // The thesis load: a minute later the generator holds far less than 1e-9 J, so the last
        // stretch runs from rest, as docs/model.md §5 allows.
        let (batch, carried) = batch_and_carried(&scenario(dir.path(), 103.0));
        for (b, c) in batch.iter().zip(&carried) {
            assert!((b - c).abs() < 1e-9, "{b} vs {c} J");
        }
        // An almost open circuit: the generator is still spinning a minute later, so the gap
        // is not independent and the stretch runs again from the carried harvester.
        let (batch, carried) = batch_and_carried(&scenario(dir.path(), 1e6));
        assert_eq!(batch, carried);
        assert!(
            carried[2] != carried[0],
            "the carried spin changes the last crossing"
        );
    }
}
