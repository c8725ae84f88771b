//! `bumpyield run` and `bumpyield compare`: a scenario's year, from its crossings to kWh per
//! site and day type, and per year with P50/P90 over the replications.

use crate::batch::{on_threads, run_units, units, CrossingRow, Unit};
use crate::output::{csv_bytes, num, write_atomic};
use crate::scenario::Scenario;
use anyhow::{Context, Result};
use bumpyield_core::HarvesterDesign;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::Path;

const J_PER_KWH: f64 = 3.6e6;

/// The crossings of every unit, in unit order.
pub struct RunResults {
    pub units: Vec<Unit>,
    /// Empty for a unit that failed.
    pub rows: Vec<Vec<CrossingRow>>,
    /// What failed, one line per failed unit.
    pub failures: Vec<String>,
}

/// Runs the scenario's batch on `threads` workers (all cores if None), with a progress bar on a
/// terminal and plain lines otherwise. `design_for(site)` gives each site's design.
pub fn run_batch(
    scenario: &Scenario,
    threads: Option<usize>,
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
) -> Result<RunResults> {
    let units = units(scenario);
    let total = units.len();
    let bar = std::io::stderr()
        .is_terminal()
        .then(|| indicatif::ProgressBar::new(total as u64));
    let progress = |done: usize| match &bar {
        Some(b) => b.set_position(done as u64),
        None if done * 10 / total.max(1) != (done - 1) * 10 / total.max(1) || done == total => {
            eprintln!("progress: {done}/{total} site-days");
        }
        None => {}
    };
    let work = || run_units(scenario, &units, design_for, &progress);
    let outcomes = on_threads(threads, work)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut failures = scenario.traffic_failures.clone();
    let rows = outcomes
        .into_iter()
        .map(|r| {
            r.unwrap_or_else(|e| {
                failures.push(format!("{e:#}"));
                Vec::new()
            })
        })
        .collect();
    Ok(RunResults {
        units,
        rows,
        failures,
    })
}

/// Totals of one site on one day type and replication, for one vehicle class or all ("all").
#[derive(Debug, Clone, Default)]
struct DayTotals {
    vehicles: usize,
    energy_load_j: f64,
    energy_gen_j: f64,
    over_comfort: usize,
}

impl DayTotals {
    fn add(&mut self, row: &CrossingRow, threshold_g: f64) {
        self.vehicles += 1;
        self.energy_load_j += row.energy_load_j;
        self.energy_gen_j += row.energy_gen_j;
        self.over_comfort += usize::from(row.peak_body_accel_g > threshold_g);
    }
}

/// (site, day type, replication) → class ("all" first) → totals, all lanes of a site together.
type DayTable = BTreeMap<(usize, String, u32), BTreeMap<String, DayTotals>>;

fn day_table(scenario: &Scenario, results: &RunResults) -> DayTable {
    let mut table = DayTable::new();
    for (unit, rows) in results.units.iter().zip(&results.rows) {
        let day = table
            .entry((unit.site, unit.day_type.clone(), unit.replication))
            .or_default();
        day.entry("all".into()).or_default();
        for row in rows {
            day.entry("all".into())
                .or_default()
                .add(row, scenario.comfort_threshold_g);
            day.entry(row.vehicle.clone())
                .or_default()
                .add(row, scenario.comfort_threshold_g);
        }
    }
    table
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
    /// Median and the yearly energy exceeded in 90 % of the replications (with more than one).
    pub yearly_kwh_p50: Option<f64>,
    pub yearly_kwh_p90: Option<f64>,
    pub kwh_per_1000_vehicles: f64,
    /// Share of the year's crossings whose peak body acceleration is above the threshold.
    pub share_over_comfort: f64,
    /// Mean kWh per day, by day type.
    pub kwh_per_day: BTreeMap<String, f64>,
    pub vehicles_per_day: BTreeMap<String, f64>,
}

/// Yearly figures per site: each day type's days (weighted by the monthly factors) times that
/// day type's energy, one yearly total per replication, then their mean and percentiles.
pub fn site_years(scenario: &Scenario, results: &RunResults) -> Vec<SiteYear> {
    let table = day_table(scenario, results);
    let weights = scenario.calendar.weights();
    let reps = scenario.replications;
    scenario
        .sites
        .iter()
        .enumerate()
        .map(|(s, site)| {
            let all = |dt: &str, r: u32| {
                table
                    .get(&(s, dt.to_string(), r))
                    .and_then(|d| d.get("all"))
                    .cloned()
                    .unwrap_or_default()
            };
            let yearly: Vec<f64> = (0..reps)
                .map(|r| {
                    weights
                        .iter()
                        .map(|(dt, w)| w.weighted_days * all(dt, r).energy_load_j / J_PER_KWH)
                        .sum()
                })
                .collect();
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
                share_over_comfort: if vehicles_per_year > 0.0 {
                    over / vehicles_per_year
                } else {
                    0.0
                },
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

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// Writes crossings.csv, site_days.csv, sites_yearly.csv and summary.json to `dir`, each
/// atomically. `timing` is the only part that varies between identical runs.
pub fn write_outputs(
    dir: &Path,
    scenario: &Scenario,
    results: &RunResults,
    years: &[SiteYear],
    timing: serde_json::Value,
) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let header = |names: &[&str]| names.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    write_crossings(dir, scenario, results)?;

    let mut days = Vec::new();
    for ((s, day_type, rep), classes) in day_table(scenario, results) {
        let mut ordered: Vec<(&String, &DayTotals)> = classes.iter().collect();
        ordered.sort_by_key(|(c, _)| (c.as_str() != "all", c.as_str()));
        for (class, t) in ordered {
            days.push(vec![
                scenario.sites[s].id.clone(),
                day_type.clone(),
                rep.to_string(),
                class.clone(),
                t.vehicles.to_string(),
                num(t.energy_load_j / J_PER_KWH),
                num(t.energy_gen_j / J_PER_KWH),
                t.over_comfort.to_string(),
            ]);
        }
    }
    let days_header = header(&[
        "site",
        "day_type",
        "replication",
        "vehicle",
        "vehicles",
        "energy_load_kwh",
        "energy_gen_kwh",
        "over_comfort",
    ]);
    write_atomic(&dir.join("site_days.csv"), &csv_bytes(&days_header, &days)?)?;

    let yearly: Vec<Vec<String>> = years
        .iter()
        .map(|y| {
            vec![
                y.site.clone(),
                y.name.clone(),
                y.design.clone(),
                y.lanes.to_string(),
                num(y.vehicles_per_year),
                num(y.yearly_kwh_mean),
                opt(y.yearly_kwh_p50),
                opt(y.yearly_kwh_p90),
                num(y.kwh_per_1000_vehicles),
                num(y.share_over_comfort),
            ]
        })
        .collect();
    let yearly_header = header(&[
        "site",
        "name",
        "design",
        "lanes",
        "vehicles_per_year",
        "yearly_kwh_mean",
        "yearly_kwh_p50",
        "yearly_kwh_p90",
        "kwh_per_1000_vehicles",
        "share_over_comfort",
    ]);
    write_atomic(
        &dir.join("sites_yearly.csv"),
        &csv_bytes(&yearly_header, &yearly)?,
    )?;

    let summary = serde_json::json!({
        "scenario": scenario.name,
        "file": scenario.file.display().to_string(),
        "scenario_sha256": scenario.hash,
        "program": format!("bumpyield {}", env!("CARGO_PKG_VERSION")),
        "year": scenario.calendar.year,
        "seed": scenario.seed,
        "replications": scenario.replications,
        "comfort_threshold_g": scenario.comfort_threshold_g,
        "rtol": scenario.options.rtol,
        "day_types": scenario.calendar.weights().iter().map(|(k, w)| (k.clone(), serde_json::json!({"days": w.days, "weighted_days": w.weighted_days}))).collect::<serde_json::Map<_, _>>(),
        "totals": {
            "yearly_kwh_mean": years.iter().map(|y| y.yearly_kwh_mean).sum::<f64>(),
            "vehicles_per_year": years.iter().map(|y| y.vehicles_per_year).sum::<f64>(),
            "crossings_simulated": results.rows.iter().map(Vec::len).sum::<usize>(),
        },
        "sites": years,
        "defaults_applied": scenario.defaults,
        "notes": [
            "Monthly factors scale a day's energy and vehicles with its month's volume factor.",
            "P90 is the yearly energy exceeded in 90 % of the replications.",
            "Everything but `timing` is identical for the same scenario and seed, whatever the thread count."
        ],
        "timing": timing,
    });
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(())
}

/// Writes crossings.csv: every crossing of the units that ran.
pub fn write_crossings(dir: &Path, scenario: &Scenario, results: &RunResults) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let mut crossings = Vec::new();
    for (unit, rows) in results.units.iter().zip(&results.rows) {
        let site = &scenario.sites[unit.site];
        for r in rows {
            crossings.push(vec![
                unit.day_type.clone(),
                unit.replication.to_string(),
                num(r.time_s),
                site.id.clone(),
                site.lanes[unit.lane].id.clone(),
                r.vehicle_id.clone(),
                r.vehicle.clone(),
                num(r.speed_mps),
                num(r.waited_s),
                num(r.energy_load_j),
                num(r.energy_gen_j),
                num(r.peak_power_load_w),
                num(r.max_stroke_m),
                r.bottomed_out.to_string(),
                num(r.peak_body_accel_g),
                num(r.tyre_work_j),
            ]);
        }
    }
    let crossings_header: Vec<String> = [
        "day_type",
        "replication",
        "time_s",
        "site",
        "lane",
        "vehicle_id",
        "vehicle",
        "speed_mps",
        "waited_s",
        "energy_load_j",
        "energy_gen_j",
        "peak_power_load_w",
        "max_stroke_m",
        "bottomed_out",
        "peak_body_accel_g",
        "tyre_work_j",
    ]
    .map(String::from)
    .to_vec();
    write_atomic(
        &dir.join("crossings.csv"),
        &csv_bytes(&crossings_header, &crossings)?,
    )?;

    Ok(())
}

/// One candidate of a ranking: a site as placed, or a design on every site.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub name: String,
    pub yearly_kwh: f64,
    pub share_over_comfort: f64,
    pub vehicles_per_year: f64,
}

fn all_ran(results: &RunResults, what: &str) -> Result<()> {
    match results.failures.first() {
        Some(first) => anyhow::bail!(
            "{what}: {} site-days failed (first: {first})",
            results.failures.len()
        ),
        None => Ok(()),
    }
}

/// Best first; ties by name.
fn ranked(mut candidates: Vec<Candidate>) -> Vec<Candidate> {
    candidates.sort_by(|a, b| {
        b.yearly_kwh
            .total_cmp(&a.yearly_kwh)
            .then_with(|| a.name.cmp(&b.name))
    });
    candidates
}

/// The scenario's sites, as placed, by yearly energy.
pub fn rank_sites(scenario: &Scenario, threads: Option<usize>) -> Result<Vec<Candidate>> {
    let design_of = |site: usize| scenario.designs[&scenario.sites[site].design].clone();
    let results = run_batch(scenario, threads, &design_of)?;
    all_ran(&results, "compare")?;
    Ok(ranked(
        site_years(scenario, &results)
            .into_iter()
            .map(|y| Candidate {
                name: y.site,
                yearly_kwh: y.yearly_kwh_mean,
                share_over_comfort: y.share_over_comfort,
                vehicles_per_year: y.vehicles_per_year,
            })
            .collect(),
    ))
}

/// Every design of the scenario on all its sites with the same traffic, by yearly energy.
pub fn rank_designs(scenario: &Scenario, threads: Option<usize>) -> Result<Vec<Candidate>> {
    let mut candidates = Vec::new();
    for (name, design) in &scenario.designs {
        let design_of = |_: usize| design.clone();
        let results = run_batch(scenario, threads, &design_of)?;
        all_ran(&results, &format!("design `{name}`"))?;
        let years = site_years(scenario, &results);
        let vehicles: f64 = years.iter().map(|y| y.vehicles_per_year).sum();
        let over: f64 = years
            .iter()
            .map(|y| y.share_over_comfort * y.vehicles_per_year)
            .sum();
        candidates.push(Candidate {
            name: name.clone(),
            yearly_kwh: years.iter().map(|y| y.yearly_kwh_mean).sum(),
            share_over_comfort: if vehicles > 0.0 { over / vehicles } else { 0.0 },
            vehicles_per_year: vehicles,
        });
    }
    Ok(ranked(candidates))
}

/// The short table printed by `run`: kWh per day type and per year, per site.
pub fn table(scenario: &Scenario, years: &[SiteYear]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} ({}, {} replication(s) per day type)",
        scenario.name, scenario.calendar.year, scenario.replications
    );
    let day_types: Vec<String> = scenario.calendar.weights().keys().cloned().collect();
    let _ = writeln!(
        out,
        "{:<12}{:<12}{:>14}{:>12}",
        "site", "day type", "vehicles/day", "kWh/day"
    );
    for y in years {
        for dt in &day_types {
            let _ = writeln!(
                out,
                "{:<12}{:<12}{:>14.1}{:>12.3}",
                y.site, dt, y.vehicles_per_day[dt], y.kwh_per_day[dt]
            );
        }
    }
    let _ = writeln!(
        out,
        "{:<12}{:>12}{:>10}{:>10}{:>14}{:>14}{:>12}",
        "site",
        "kWh/year",
        "P50",
        "P90",
        "vehicles/year",
        "kWh/1000 veh",
        &format!("> {} g", scenario.comfort_threshold_g)
    );
    let fmt_opt = |x: Option<f64>| x.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into());
    for y in years {
        let _ = writeln!(
            out,
            "{:<12}{:>12.1}{:>10}{:>10}{:>14.0}{:>14.3}{:>11.1}%",
            y.site,
            y.yearly_kwh_mean,
            fmt_opt(y.yearly_kwh_p50),
            fmt_opt(y.yearly_kwh_p90),
            y.vehicles_per_year,
            y.kwh_per_1000_vehicles,
            100.0 * y.share_over_comfort
        );
    }
    out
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
