//! The bumps' cost to traffic: each SUMO run is run again on the same demand and seed against
//! the baseline (`[sumo] baseline`), both with SUMO's tripinfo output and emissions device, and
//! the vehicles that arrived in both are paired by id.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use sumo_bridge::tripinfo::Trip;

/// What the bumps cost the vehicles of one SUMO run, against the baseline.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrafficCost {
    /// Vehicles that arrived in both runs (for a site: its share of them, below).
    pub vehicles: f64,
    /// Extra time from departure to arrival (s), fuel burnt (mg) and CO2 emitted (mg).
    pub delay_s: f64,
    pub fuel_mg: f64,
    pub co2_mg: f64,
}

impl TrafficCost {
    fn add(&mut self, share: f64, with: &Trip, without: &Trip) {
        self.vehicles += share;
        self.delay_s += share * (with.duration_s - without.duration_s);
        self.fuel_mg += share * (with.fuel_mg.unwrap_or(0.0) - without.fuel_mg.unwrap_or(0.0));
        self.co2_mg += share * (with.co2_mg.unwrap_or(0.0) - without.co2_mg.unwrap_or(0.0));
    }
}

/// One SUMO run (day type, replication) against its baseline run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineRun {
    pub day_type: String,
    pub replication: u32,
    /// Per site, in the scenario's order: the vehicles that crossed it, each vehicle's
    /// difference shared equally among the sites it crossed (so the sites add up to the
    /// vehicles that crossed any).
    pub sites: Vec<TrafficCost>,
    /// Every vehicle that arrived in both runs, whether it crossed a site or not.
    pub network: TrafficCost,
    /// Vehicles that arrived in one run only (not paired, not counted above).
    pub arrived_with_bumps_only: usize,
    pub arrived_in_baseline_only: usize,
}

/// Pairs the trips with the bumps and without by vehicle id; `crossed` holds each vehicle's
/// crossings as (site index, vehicle id) among `sites` sites.
pub fn compare(
    day_type: &str,
    replication: u32,
    with_bumps: &BTreeMap<String, Trip>,
    baseline: &BTreeMap<String, Trip>,
    crossed: &[(usize, &str)],
    sites: usize,
) -> BaselineRun {
    let mut sites_of: BTreeMap<&str, BTreeSet<usize>> = BTreeMap::new();
    for &(site, vehicle) in crossed {
        sites_of.entry(vehicle).or_default().insert(site);
    }
    let mut run = BaselineRun {
        day_type: day_type.to_string(),
        replication,
        sites: vec![TrafficCost::default(); sites],
        network: TrafficCost::default(),
        arrived_with_bumps_only: with_bumps
            .keys()
            .filter(|v| !baseline.contains_key(*v))
            .count(),
        arrived_in_baseline_only: baseline
            .keys()
            .filter(|v| !with_bumps.contains_key(*v))
            .count(),
    };
    for (id, with) in with_bumps {
        let Some(without) = baseline.get(id) else {
            continue;
        };
        run.network.add(1.0, with, without);
        if let Some(crossed) = sites_of.get(id.as_str()) {
            let share = 1.0 / crossed.len() as f64;
            for &s in crossed {
                run.sites[s].add(share, with, without);
            }
        }
    }
    run
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trip(duration_s: f64, fuel_mg: f64) -> Trip {
        Trip {
            duration_s,
            time_loss_s: 0.0,
            fuel_mg: Some(fuel_mg),
            co2_mg: Some(3.0 * fuel_mg),
        }
    }

    #[test]
    fn a_vehicle_over_two_bumps_shares_its_delay_and_the_unpaired_are_counted() {
        let with: BTreeMap<String, Trip> = [
            ("a".to_string(), trip(100.0, 50.0)),
            ("b".to_string(), trip(60.0, 20.0)),
            ("c".to_string(), trip(10.0, 1.0)),
        ]
        .into();
        let without: BTreeMap<String, Trip> = [
            ("a".to_string(), trip(90.0, 40.0)),
            ("b".to_string(), trip(58.0, 19.0)),
            ("d".to_string(), trip(5.0, 1.0)),
        ]
        .into();
        let run = compare(
            "weekday",
            0,
            &with,
            &without,
            &[(0, "a"), (1, "a"), (1, "b"), (1, "a")],
            2,
        );
        assert_eq!(run.network.vehicles, 2.0);
        assert_eq!(run.network.delay_s, 12.0);
        assert_eq!(run.sites[0].delay_s, 5.0);
        assert_eq!(run.sites[1].delay_s, 7.0);
        assert_eq!(run.sites[1].vehicles, 1.5);
        assert_eq!(run.sites[1].fuel_mg, 6.0);
        assert_eq!(run.sites[1].co2_mg, 18.0);
        assert_eq!(
            (run.arrived_with_bumps_only, run.arrived_in_baseline_only),
            (1, 1)
        );
    }
}
