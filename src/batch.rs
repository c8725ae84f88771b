//! The batch: every (site, lane, day type, replication) is one time-ordered sequence of
//! crossings with the harvester carried between them (MODEL.md §5), run in parallel; results
//! come back in a fixed order, so they do not depend on the thread count.

use crate::scenario::{Direction, Scenario};
use crate::traffic::{stream_seed, RecordedCrossing};
use anyhow::{anyhow, Result};
use bumpyield_core::{HarvesterDesign, SiteState};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One sequence of the batch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unit {
    pub site: usize,
    pub lane: usize,
    pub day_type: String,
    pub replication: u32,
}

/// One crossing of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossingRow {
    /// Seconds since midnight when the front axle reached x_0.
    pub time_s: f64,
    /// How long the vehicle waited for the previous one to clear the harvester (s).
    pub waited_s: f64,
    pub vehicle_id: String,
    /// Key of the vehicle in the scenario's vehicle set.
    pub vehicle: String,
    pub speed_mps: f64,
    pub energy_load_j: f64,
    pub energy_gen_j: f64,
    pub peak_power_load_w: f64,
    pub max_stroke_m: f64,
    pub bottomed_out: bool,
    pub peak_body_accel_g: f64,
    pub tyre_work_j: f64,
}

impl CrossingRow {
    /// A vehicle that is counted but not simulated: no energy, no effect on the harvester.
    fn not_simulated(arrival: &RecordedCrossing) -> Self {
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
            tyre_work_j: 0.0,
        }
    }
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

/// Runs every unit on the current rayon pool. `design_for(site)` picks each site's design (the
/// scenario's own, or a candidate's in `compare`). `progress` is called after each unit. A unit
/// that fails does not stop the others: its error comes back in its place.
pub fn run_units(
    scenario: &Scenario,
    units: &[Unit],
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
    progress: &(dyn Fn(usize) + Sync),
) -> Vec<Result<Vec<CrossingRow>>> {
    let done = AtomicUsize::new(0);
    units
        .par_iter()
        .map(|unit| {
            let rows = run_unit_checked(scenario, unit, &design_for(unit.site));
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            rows
        })
        .collect()
}

fn run_unit_checked(
    scenario: &Scenario,
    unit: &Unit,
    design: &HarvesterDesign,
) -> Result<Vec<CrossingRow>> {
    if sumo_bridge::sumo::interrupted() {
        anyhow::bail!(
            "interrupted before site-day {} {} replication {}",
            scenario.sites[unit.site].id,
            unit.day_type,
            unit.replication
        );
    }
    run_unit(scenario, unit, design)
}

fn run_unit(
    scenario: &Scenario,
    unit: &Unit,
    design: &HarvesterDesign,
) -> Result<Vec<CrossingRow>> {
    let site = &scenario.sites[unit.site];
    let lane = &site.lanes[unit.lane];
    let Some(traffic) = lane.traffic.get(&unit.day_type) else {
        return Ok(Vec::new());
    };
    let day_index = scenario
        .calendar
        .weights()
        .keys()
        .position(|d| d == &unit.day_type)
        .unwrap_or(0) as u64;
    let seed = stream_seed(
        scenario.seed,
        &[
            unit.site as u64,
            unit.lane as u64,
            day_index,
            u64::from(unit.replication),
        ],
    );
    let design = match lane.direction {
        Direction::Forward => design.clone(),
        Direction::Reverse => design.mirrored(),
    };
    let mut harvester = SiteState::new(design);
    let mut rows = Vec::new();
    for arrival in traffic.arrivals(seed, &format!("{}/{}", site.id, lane.id), unit.replication) {
        let Some(class) = &arrival.vehicle else {
            // Counted, too light to move the cover (MODEL.md §3.1).
            rows.push(CrossingRow::not_simulated(&arrival));
            continue;
        };
        let vehicle = match arrival.mass_kg {
            Some(mass) => scenario.vehicles[class].with_total_mass(mass)?,
            None => scenario.vehicles[class].clone(),
        };
        // A vehicle cannot drive through the one ahead: it reaches the bump once that one is clear.
        let time_s = arrival.time_s.max(harvester.clear_s());
        let r = harvester
            .cross(
                time_s,
                &vehicle,
                arrival.speed_mps,
                site.tyre,
                &scenario.options,
            )
            .map_err(|e| {
                anyhow!(
                "site `{}` lane `{}`, {} replication {}, vehicle {} ({class} at {:.2} m/s): {e}",
                site.id,
                lane.id,
                unit.day_type,
                unit.replication,
                arrival.vehicle_id,
                arrival.speed_mps
            )
            })?;
        rows.push(CrossingRow {
            time_s,
            waited_s: time_s - arrival.time_s,
            vehicle_id: arrival.vehicle_id,
            vehicle: arrival.label,
            speed_mps: arrival.speed_mps,
            energy_load_j: r.energy_load_j,
            energy_gen_j: r.energy_gen_j,
            peak_power_load_w: r.peak_power_load_w,
            max_stroke_m: r.max_stroke_m,
            bottomed_out: r.bottomed_out,
            peak_body_accel_g: r.peak_body_accel_g,
            tyre_work_j: r.tyre_work_j,
        });
    }
    Ok(rows)
}
