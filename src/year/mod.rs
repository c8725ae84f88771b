//! Stage 4, the year: site-days, years with P50/P90 over the replications, and the tallies
//! the report draws (per vehicle, per hour, per speed), accumulated as each unit's crossings
//! arrive from the batch, so they are computed once, for every writer, and memory holds only
//! these sums.

use crate::batch::{past_midnight, CrossingRow, NotSimulated, Unit};
use crate::scenario::comfort::{comfort_band, Comfort, COMFORT_BANDS};
use crate::scenario::{Scenario, ALL_VEHICLES};
use serde::Serialize;
use std::collections::BTreeMap;

pub const J_PER_KWH: f64 = 3.6e6;

/// Totals of one site on one day type and replication, for one vehicle class or all ("all").
#[derive(Debug, Clone, Default)]
pub struct DayTotals {
    pub vehicles: usize,
    pub energy_load_j: f64,
    pub energy_gen_j: f64,
    /// The work the tyres did on the cover: the energy taken from the vehicles.
    pub tyre_work_j: f64,
    pub over_comfort: usize,
}

impl DayTotals {
    fn add(&mut self, row: &CrossingRow, comfort: &Comfort) {
        self.vehicles += 1;
        self.energy_load_j += row.energy_load_j;
        self.energy_gen_j += row.energy_gen_j;
        self.tyre_work_j += row.tyre_work_j;
        self.over_comfort += usize::from(comfort.exceeded_by(row));
    }
}

/// (site, day type, replication) → class ("all" first) → totals, all lanes of a site together.
type DayTable = BTreeMap<(usize, String, u32), BTreeMap<String, DayTotals>>;

/// Weighted tallies over the year of one vehicle class: each simulated crossing of day type d
/// stands for weighted_days(d) / replications crossings.
#[derive(Debug, Clone, Default)]
pub struct Tally {
    pub crossings: f64,
    pub energy_j: f64,
    pub over_comfort: f64,
    /// Simulated crossings per ISO 2631-1 Annex C band of their MTVV
    /// ([`crate::scenario::comfort::COMFORT_BANDS`]).
    pub comfort_bands: [f64; COMFORT_BANDS.len()],
}

/// Counted vehicles that were not simulated, by reason, over the whole run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct NotSimulatedCounts {
    /// Bicycles, pedestrians: too light to move the cover.
    pub too_light: usize,
    /// Slower than the model's crossing range at the bump: stopped on it (a queue).
    pub stopped_on_the_bump: usize,
    /// Faster than the model's crossing range.
    pub too_fast: usize,
}

/// Simulated crossings faster than the model's validated range
/// ([`crate::units::VALIDATED_MAX_SPEED_MPS`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct BeyondValidated {
    pub crossings: usize,
    /// The fastest of them (m/s).
    pub fastest_mps: f64,
}

impl NotSimulatedCounts {
    pub fn total(&self) -> usize {
        self.too_light + self.stopped_on_the_bump + self.too_fast
    }
}

/// Everything the writers need, summed as the crossings go by.
pub struct YearAccumulator<'s> {
    scenario: &'s Scenario,
    weights: BTreeMap<String, crate::scenario::calendar::DayTypeWeight>,
    days: DayTable,
    classes: BTreeMap<String, Tally>,
    /// Per hour of the mean day: (crossings, energy to the load in J).
    hourly: [(f64, f64); 24],
    /// Crossings per year by speed bin, in the scenario's speed unit.
    speeds: BTreeMap<i64, f64>,
    rows: usize,
    not_simulated: NotSimulatedCounts,
    beyond_validated: BeyondValidated,
    /// Vehicles per (site, lane, day type), over the replications.
    lane_vehicles: BTreeMap<(usize, usize, String), usize>,
    /// Vehicles past midnight per (site, lane, day type).
    spilled: BTreeMap<(usize, usize, String), usize>,
}

impl<'s> YearAccumulator<'s> {
    pub fn new(scenario: &'s Scenario) -> Self {
        Self {
            scenario,
            weights: scenario.calendar.weights(),
            days: DayTable::new(),
            classes: BTreeMap::new(),
            hourly: [(0.0, 0.0); 24],
            speeds: BTreeMap::new(),
            rows: 0,
            not_simulated: NotSimulatedCounts::default(),
            beyond_validated: BeyondValidated::default(),
            lane_vehicles: BTreeMap::new(),
            spilled: BTreeMap::new(),
        }
    }

    /// Adds one unit's crossings (units in the batch's order).
    pub fn add_unit(&mut self, unit: &Unit, rows: &[CrossingRow]) {
        let comfort = &self.scenario.comfort;
        let day = self
            .days
            .entry((unit.site, unit.day_type.clone(), unit.replication))
            .or_default();
        day.entry(ALL_VEHICLES.into()).or_default();
        for row in rows {
            day.entry(ALL_VEHICLES.into())
                .or_default()
                .add(row, comfort);
            day.entry(row.vehicle.clone())
                .or_default()
                .add(row, comfort);
        }
        let lane_day = (unit.site, unit.lane, unit.day_type.clone());
        *self.lane_vehicles.entry(lane_day.clone()).or_default() += rows.len();
        let spilled = past_midnight(rows);
        if spilled > 0 {
            *self.spilled.entry(lane_day).or_default() += spilled;
        }
        self.rows += rows.len();
        let w = self
            .weights
            .get(&unit.day_type)
            .map_or(0.0, |w| w.weighted_days)
            / f64::from(self.scenario.replications);
        for r in rows {
            match r.not_simulated() {
                Some(NotSimulated::TooLight) => self.not_simulated.too_light += 1,
                Some(NotSimulated::Stopped) => self.not_simulated.stopped_on_the_bump += 1,
                Some(NotSimulated::TooFast) => self.not_simulated.too_fast += 1,
                None if r.speed_mps > crate::units::VALIDATED_MAX_SPEED_MPS => {
                    let b = &mut self.beyond_validated;
                    b.crossings += 1;
                    b.fastest_mps = b.fastest_mps.max(r.speed_mps);
                }
                None => {}
            }
            let c = self.classes.entry(r.vehicle.clone()).or_default();
            c.crossings += w;
            c.energy_j += w * r.energy_load_j;
            c.over_comfort += w * f64::from(u8::from(comfort.exceeded_by(r)));
            if r.not_simulated().is_none() {
                c.comfort_bands[comfort_band(r.mtvv_ms2)] += w;
            }
            let hour = ((r.time_s / 3600.0).floor() as usize).min(23);
            self.hourly[hour].0 += w / 365.0;
            self.hourly[hour].1 += w * r.energy_load_j / 365.0;
            let unit = self.scenario.speed_unit;
            *self
                .speeds
                .entry((r.speed_mps / unit.mps() / unit.bin()).floor() as i64)
                .or_default() += w;
        }
    }

    /// The year, and the warnings the traffic earned.
    pub fn finish(self) -> Year {
        let site_years = site_years(self.scenario, &self.days);
        let all_sites = all_sites_by_replication(self.scenario, &self.days);
        let mut warnings = Vec::new();
        for ((s, l, day_type), n) in &self.lane_vehicles {
            let lane = &self.scenario.sites[*s].lanes[*l];
            if let (0, Some(source)) = (*n, lane.sources.get(day_type)) {
                warnings.push(format!(
                    "site `{}` lane `{}` has no vehicles on {day_type} from its source, {source}",
                    self.scenario.sites[*s].id, lane.id
                ));
            }
        }
        for ((s, l, day_type), n) in &self.spilled {
            warnings.push(format!(
                "site `{}` lane `{}` on {day_type}: {} over the replications reach the bump after midnight (the day's traffic does not fit its day at this headway); they are counted in that day",
                self.scenario.sites[*s].id,
                self.scenario.sites[*s].lanes[*l].id,
                crate::output::count(*n as u64, "vehicle")
            ));
        }
        let n = &self.not_simulated;
        if n.stopped_on_the_bump > 0 {
            warnings.push(format!(
                "{} slower than {} m/s counted as stopped on the bump, not simulated",
                crate::output::count(n.stopped_on_the_bump as u64, "crossing"),
                crate::units::MIN_CROSSING_SPEED_MPS
            ));
        }
        if n.too_fast > 0 {
            warnings.push(format!(
                "{} faster than {} m/s counted, not simulated",
                crate::output::count(n.too_fast as u64, "crossing"),
                crate::units::MAX_CROSSING_SPEED_MPS
            ));
        }
        if let Some(w) = beyond_validated_warning(self.scenario, self.beyond_validated) {
            warnings.push(w);
        }
        let reps = self.scenario.replications;
        Year {
            site_years,
            all_sites_kwh_p50: (reps > 1).then(|| percentile(&all_sites, 0.5)),
            all_sites_kwh_p90: (reps > 1).then(|| percentile(&all_sites, 0.1)),
            days: self.days,
            classes: self.classes,
            hourly: self.hourly,
            speeds: self.speeds,
            rows: self.rows,
            not_simulated: self.not_simulated,
            warnings,
            worth: None,
        }
    }
}

/// The one warning of a run whose simulated crossings go faster than the model's validated
/// range: how many, and the fastest, in the scenario's unit.
fn beyond_validated_warning(scenario: &Scenario, beyond: BeyondValidated) -> Option<String> {
    if beyond.crossings == 0 {
        return None;
    }
    let unit = scenario.speed_unit;
    Some(format!(
        "{} faster than {} {} (the fastest {:.1} {}), beyond the speeds the model is validated for (the thesis studies 2 to 20 mph: docs/model.md §9); their figures are extrapolated",
        crate::output::count(beyond.crossings as u64, "simulated crossing"),
        crate::output::num(round_to(crate::units::VALIDATED_MAX_SPEED_MPS / unit.mps(), 2)),
        unit.label(),
        beyond.fastest_mps / unit.mps(),
        unit.label(),
    ))
}

/// `x` to `digits` decimals.
fn round_to(x: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    (x * f).round() / f
}

/// A scenario's year, as every writer reads it.
pub struct Year {
    pub site_years: Vec<SiteYear>,
    /// All sites together: the median yearly energy over the replications and the one exceeded
    /// in 90 % of them (kWh; with more than one replication).
    pub all_sites_kwh_p50: Option<f64>,
    pub all_sites_kwh_p90: Option<f64>,
    pub days: BTreeMap<(usize, String, u32), BTreeMap<String, DayTotals>>,
    pub classes: BTreeMap<String, Tally>,
    pub hourly: [(f64, f64); 24],
    pub speeds: BTreeMap<i64, f64>,
    /// Crossings written (simulated and counted).
    pub rows: usize,
    pub not_simulated: NotSimulatedCounts,
    pub warnings: Vec<String>,
    /// The worth stage's figures beyond the sites' (None without a baseline or economics).
    pub worth: Option<crate::worth::Worth>,
}

impl Year {
    /// This year as a candidate of a design ranking: all its sites together.
    pub fn as_candidate(&self, name: &str) -> Candidate {
        let years = &self.site_years;
        let vehicles: f64 = years.iter().map(|y| y.vehicles_per_year).sum();
        let over: f64 = years
            .iter()
            .map(|y| y.share_over_comfort * y.vehicles_per_year)
            .sum();
        Candidate {
            name: name.to_string(),
            yearly_kwh: years.iter().map(|y| y.yearly_kwh_mean).sum(),
            share_over_comfort: if vehicles > 0.0 { over / vehicles } else { 0.0 },
            vehicles_per_year: vehicles,
            yearly_kwh_p50: self.all_sites_kwh_p50,
            yearly_kwh_p90: self.all_sites_kwh_p90,
        }
    }
}

/// A site's year.
#[derive(Debug, Clone, Serialize)]
pub struct SiteYear {
    pub site: String,
    pub name: String,
    pub design: String,
    pub lanes: usize,
    pub vehicles_per_year: f64,
    /// Mean over the replications of the yearly energy to the load (kWh).
    pub yearly_kwh_mean: f64,
    /// Median and the yearly energy exceeded in 90 % of the replications (with more than one;
    /// left out of summary.json otherwise, so that a null there never stands for a number).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yearly_kwh_p50: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yearly_kwh_p90: Option<f64>,
    pub kwh_per_1000_vehicles: f64,
    /// The energy the vehicles put into the cover (the tyres' work on it, kWh/yr, mean over
    /// the replications): what the harvester takes from them, of which `yearly_kwh_mean`
    /// reaches the load.
    pub energy_from_vehicles_kwh_per_year: f64,
    /// Share of the year's crossings whose peak body acceleration is above the threshold.
    pub share_over_comfort: f64,
    /// Mean kWh per day, by day type.
    pub kwh_per_day: BTreeMap<String, f64>,
    pub vehicles_per_day: BTreeMap<String, f64>,
    /// What the site costs traffic and is worth, when the run has a baseline or
    /// `[economics]` (the worth stage fills it).
    #[serde(flatten)]
    pub worth: Option<crate::worth::SiteWorth>,
}

/// Yearly figures per site: each day type's days (weighted by the monthly factors) times that
/// day type's energy, one yearly total per replication, then their mean and percentiles.
fn site_years(scenario: &Scenario, table: &DayTable) -> Vec<SiteYear> {
    let weights = scenario.calendar.weights();
    let reps = scenario.replications;
    scenario
        .sites
        .iter()
        .enumerate()
        .map(|(s, site)| {
            let all = |dt: &str, r: u32| all_vehicles(table, s, dt, r);
            let yearly = yearly_by_replication(scenario, table, s);
            let mean_over = |f: &dyn Fn(&DayTotals) -> f64, dt: &str| {
                (0..reps).map(|r| f(&all(dt, r))).sum::<f64>() / f64::from(reps)
            };
            let vehicles_per_year: f64 = weights
                .iter()
                .map(|(dt, w)| w.weighted_days * mean_over(&|d| d.vehicles as f64, dt))
                .sum();
            let over: f64 = weights
                .iter()
                .map(|(dt, w)| w.weighted_days * mean_over(&|d| d.over_comfort as f64, dt))
                .sum();
            let yearly_kwh_mean = yearly.iter().sum::<f64>() / f64::from(reps);
            let energy_from_vehicles_kwh_per_year: f64 = weights
                .iter()
                .map(|(dt, w)| w.weighted_days * mean_over(&|d| d.tyre_work_j / J_PER_KWH, dt))
                .sum();
            SiteYear {
                site: site.id.clone(),
                name: site.name.clone(),
                design: site.design.clone(),
                lanes: site.lanes.len(),
                vehicles_per_year,
                yearly_kwh_mean,
                yearly_kwh_p50: (reps > 1).then(|| percentile(&yearly, 0.5)),
                yearly_kwh_p90: (reps > 1).then(|| percentile(&yearly, 0.1)),
                kwh_per_1000_vehicles: if vehicles_per_year > 0.0 {
                    1000.0 * yearly_kwh_mean / vehicles_per_year
                } else {
                    0.0
                },
                energy_from_vehicles_kwh_per_year,
                share_over_comfort: if vehicles_per_year > 0.0 {
                    over / vehicles_per_year
                } else {
                    0.0
                },
                worth: None,
                kwh_per_day: weights
                    .keys()
                    .map(|dt| (dt.clone(), mean_over(&|d| d.energy_load_j / J_PER_KWH, dt)))
                    .collect(),
                vehicles_per_day: weights
                    .keys()
                    .map(|dt| (dt.clone(), mean_over(&|d| d.vehicles as f64, dt)))
                    .collect(),
            }
        })
        .collect()
}

/// The totals of all vehicles of site `s` on day type `dt` in replication `r`.
fn all_vehicles(table: &DayTable, s: usize, dt: &str, r: u32) -> DayTotals {
    table
        .get(&(s, dt.to_string(), r))
        .and_then(|d| d.get(ALL_VEHICLES))
        .cloned()
        .unwrap_or_default()
}

/// Site `s`'s yearly energy to the load (kWh) in each replication: every day type's weighted
/// days times its energy in that replication.
fn yearly_by_replication(scenario: &Scenario, table: &DayTable, s: usize) -> Vec<f64> {
    let weights = scenario.calendar.weights();
    (0..scenario.replications)
        .map(|r| {
            weights
                .iter()
                .map(|(dt, w)| {
                    w.weighted_days * all_vehicles(table, s, dt, r).energy_load_j / J_PER_KWH
                })
                .sum()
        })
        .collect()
}

/// All sites' yearly energy (kWh) in each replication: replication r of every site summed
/// (one draw of the whole scenario's year; with SUMO the sites of a replication share its run).
fn all_sites_by_replication(scenario: &Scenario, table: &DayTable) -> Vec<f64> {
    let mut total = vec![0.0; scenario.replications as usize];
    for s in 0..scenario.sites.len() {
        for (t, y) in total
            .iter_mut()
            .zip(yearly_by_replication(scenario, table, s))
        {
            *t += y;
        }
    }
    total
}

/// The q-quantile with linear interpolation between order statistics.
pub fn percentile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// One candidate of a ranking: a site as placed, or a design on every site.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub name: String,
    pub yearly_kwh: f64,
    pub share_over_comfort: f64,
    pub vehicles_per_year: f64,
    /// The median yearly energy over the replications and the one exceeded in 90 % of them
    /// (with more than one replication).
    pub yearly_kwh_p50: Option<f64>,
    pub yearly_kwh_p90: Option<f64>,
}

/// Best first; ties by name.
pub fn ranked(mut candidates: Vec<Candidate>) -> Vec<Candidate> {
    candidates.sort_by(|a, b| {
        b.yearly_kwh
            .total_cmp(&a.yearly_kwh)
            .then_with(|| a.name.cmp(&b.name))
    });
    candidates
}

#[cfg(test)]
mod tests {
    use super::percentile;

    #[test]
    fn p90_is_the_value_exceeded_in_90_percent_of_replications() {
        let yearly = [10.0, 14.0, 11.0, 13.0, 12.0];
        assert_eq!(percentile(&yearly, 0.5), 12.0);
        // 10th percentile of 10..14: 10 + 0.4·(11 − 10).
        assert!((percentile(&yearly, 0.1) - 10.4).abs() < 1e-12);
        assert_eq!(percentile(&[7.0], 0.1), 7.0);
        assert!(percentile(&[], 0.5).is_nan());
    }
}
