//! Stage 2, traffic: every lane-day's vehicles, from the scenario's sources.
//!
//! [`materialize`] turns a loaded [`Scenario`] into a [`TrafficPlan`]: synthetic traffic stays
//! a recipe (its arrivals are drawn by the batch, one lane-day at a time, so memory does not
//! grow with the year), recorded crossings are shared as read, and SUMO is run here (and only
//! here) for every day type and replication of a `[sumo]` scenario, its crossings kept on disk
//! until the batch reads them (module `spool`).

pub mod baseline;
pub mod recorded;
pub mod spool;
pub mod sumo;
pub mod synthetic;
pub mod vehicle_map;

use crate::cancel::Cancel;
use crate::scenario::Scenario;
use anyhow::Result;
use std::collections::BTreeMap;
use std::sync::Arc;
use synthetic::DailyTraffic;

/// A vehicle reaching a harvester, from a recording, from SUMO or drawn from a recipe.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedCrossing {
    /// Seconds since midnight at which the front axle is at x_0 (docs/model.md §3).
    pub time_s: f64,
    pub vehicle_id: String,
    /// Key into the scenario's vehicle set; None for a vehicle that is counted, not simulated.
    pub vehicle: Option<String>,
    /// The row it lands in: the vehicle's key, or what a not-simulated one is (its vClass).
    pub label: String,
    pub speed_mps: f64,
    /// Total mass to scale the vehicle to, if the source gives one.
    pub mass_kg: Option<f64>,
}

/// Where a lane's vehicles come from on one day type.
#[derive(Debug, Clone, PartialEq)]
pub enum LaneTraffic {
    Synthetic(Box<DailyTraffic>),
    /// One day per replication (or one for all), each in time order.
    Recorded(Arc<Vec<Vec<RecordedCrossing>>>),
    /// SUMO's crossings, one day per replication (None: that run gave this lane nothing),
    /// kept on disk until the batch reads them (module `spool`).
    Spooled(Arc<Vec<Option<spool::SpooledDay>>>),
}

impl LaneTraffic {
    /// The day's vehicles in time order. `seed` drives synthetic traffic; `id_prefix` names them;
    /// a recording with one day per replication gives that replication's day.
    pub fn arrivals(
        &self,
        seed: u64,
        id_prefix: &str,
        replication: u32,
    ) -> Result<Vec<RecordedCrossing>> {
        Ok(match self {
            LaneTraffic::Recorded(days) => days
                .get(replication as usize)
                .or(days.first())
                .cloned()
                .unwrap_or_default(),
            LaneTraffic::Spooled(days) => match days.get(replication as usize) {
                Some(Some(day)) => day.read()?,
                _ => Vec::new(),
            },
            LaneTraffic::Synthetic(t) => t
                .arrivals(seed)
                .into_iter()
                .enumerate()
                .map(|(n, a)| {
                    let class = t.mix[a.class].0.clone();
                    RecordedCrossing {
                        time_s: a.time_s,
                        vehicle_id: format!("{id_prefix}/{n}"),
                        vehicle: Some(class.clone()),
                        label: class,
                        speed_mps: a.speed_mps,
                        mass_kg: None,
                    }
                })
                .collect(),
        })
    }
}

/// (site index, lane index, day type).
pub type LaneDayKey = (usize, usize, String);

/// Every lane-day's traffic, and what could not be had.
#[derive(Default)]
pub struct TrafficPlan {
    pub lanes: BTreeMap<LaneDayKey, LaneTraffic>,
    /// SUMO runs that failed: their days have no vehicles, and a run reports them as failures.
    pub failed_runs: Vec<FailedRun>,
    /// What SUMO ran, for the record (`summary.json`: `sumo_runs`).
    pub sumo_runs: Vec<sumo::SumoRunRecord>,
    /// `sumo --version`'s first line, when SUMO ran.
    pub sumo_version: Option<String>,
    /// Each SUMO run against its baseline run, when the scenario has one.
    pub baseline_runs: Vec<baseline::BaselineRun>,
}

impl TrafficPlan {
    pub fn lane_day(&self, site: usize, lane: usize, day_type: &str) -> Option<&LaneTraffic> {
        self.lanes.get(&(site, lane, day_type.to_string()))
    }

    /// The SUMO runs this plan asked for: those that ran and those that failed.
    pub fn sumo_runs_asked(&self) -> usize {
        self.sumo_runs.len() + self.failed_runs.len()
    }
}

/// A SUMO run that gave no traffic: its day type and replication, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct FailedRun {
    pub day_type: String,
    pub replication: u32,
    pub error: String,
}

/// "2 of 8 SUMO runs failed, on weekday (replications 0, 1) (first: ...)": how many of the
/// `asked`, which (by day type, in the order they ran) and the first one's error.
pub fn failed_runs_said(failed: &[FailedRun], asked: usize) -> String {
    let mut by_day: Vec<(&str, Vec<String>)> = Vec::new();
    for run in failed {
        let replication = run.replication.to_string();
        match by_day.iter_mut().find(|(day, _)| *day == run.day_type) {
            Some((_, replications)) => replications.push(replication),
            None => by_day.push((&run.day_type, vec![replication])),
        }
    }
    let replications = |r: &[String]| {
        let noun = crate::output::plural(r.len() as u64, "replication");
        format!("{noun} {}", r.join(", "))
    };
    // Every day type in the same replications (all of them, often): those said once.
    let which = match by_day.first() {
        Some((_, first)) if by_day.iter().all(|(_, r)| r == first) => {
            let days: Vec<&str> = by_day.iter().map(|(day, _)| *day).collect();
            format!("{} ({})", days.join(", "), replications(first))
        }
        _ => by_day
            .iter()
            .map(|(day, r)| format!("{day} ({})", replications(r)))
            .collect::<Vec<_>>()
            .join(", "),
    };
    format!(
        "{} of {} failed, on {which} (first: {})",
        failed.len(),
        crate::output::count(asked as u64, "SUMO run"),
        failed.first().map_or("", |r| r.error.as_str())
    )
}

/// Every lane-day's traffic: the scenario's synthetic and recorded sources as they are, and
/// SUMO's crossings from its runs (which stop at `cancel`).
pub fn materialize(scenario: &Scenario, cancel: &Cancel) -> Result<TrafficPlan> {
    materialize_runs(scenario, cancel, &|_, _| true, &|_| {})
}

/// As [`materialize`], with only the SUMO runs (day type, replication) that `wanted` picks: a
/// shard's. The lane-days of the others have no traffic. `progress` hears how many SUMO runs
/// are done, as each ends.
pub fn materialize_runs(
    scenario: &Scenario,
    cancel: &Cancel,
    wanted: &(dyn Fn(&str, u32) -> bool + Sync),
    progress: &(dyn Fn(usize) + Sync),
) -> Result<TrafficPlan> {
    let mut plan = TrafficPlan::default();
    for (s, site) in scenario.sites.iter().enumerate() {
        for (l, lane) in site.lanes.iter().enumerate() {
            for (day_type, traffic) in &lane.traffic {
                plan.lanes.insert((s, l, day_type.clone()), traffic.clone());
            }
        }
    }
    if let Some(setup) = &scenario.sumo {
        sumo::run_sumo(scenario, setup, cancel, wanted, progress, &mut plan)?;
    }
    Ok(plan)
}
