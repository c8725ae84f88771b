//! Shards: a run's units split over N independent processes (a Slurm array, a Kubernetes
//! Indexed Job, GNU parallel), each writing `DIR/shards/K-of-N/`, and merged back into the
//! output set an unsharded run writes, byte for byte.
//!
//! The split depends on the scenario alone: its units in [`crate::batch::units`] order are
//! grouped into pieces of work (one SUMO run per day type and replication for a `[sumo]`
//! scenario, one lane-day otherwise), each piece costed from its inputs (vehicles for a
//! lane-day, the network and route files' size for a SUMO run) and dealt largest first to the
//! least loaded shard. A shard keeps every unit's rows ([`units_file`]), so that `merge` feeds
//! them to the very writers of an unsharded run, in the same order.

pub mod units_file;

use crate::batch::Unit;
use crate::scenario::Scenario;
use crate::traffic::LaneTraffic;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which share of a run this process runs: `index` of `count`, from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// Most shards of a run.
pub const MAX_SHARDS: usize = 100_000;

impl Shard {
    /// `K/N` as typed after `--shard`, or `auto`: from Slurm's array variables, else from a
    /// Kubernetes Indexed Job's `JOB_COMPLETION_INDEX` with `shards` (`--shards N`).
    pub fn parse(
        text: &str,
        shards: Option<usize>,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Self> {
        if text == "auto" {
            return Self::from_env(shards, env);
        }
        let Some((k, n)) = text.split_once('/') else {
            bail!("--shard {text}: expected K/N (K from 0 to N-1, as SLURM_ARRAY_TASK_ID counts) or auto");
        };
        let number = |s: &str| s.trim().parse::<usize>().ok();
        match (number(k), number(n)) {
            (Some(index), Some(count)) => Self::checked(index, count, &format!("--shard {text}")),
            _ => bail!("--shard {text}: expected K/N with whole numbers, such as 0/4"),
        }
    }

    fn from_env(shards: Option<usize>, env: &dyn Fn(&str) -> Option<String>) -> Result<Self> {
        let number = |name: &str| -> Result<Option<usize>> {
            match env(name) {
                None => Ok(None),
                Some(v) => match v.trim().parse::<usize>() {
                    Ok(n) => Ok(Some(n)),
                    Err(_) => bail!("--shard auto: {name}={v} is not a whole number"),
                },
            }
        };
        if let Some(index) = number("SLURM_ARRAY_TASK_ID")? {
            let Some(count) = shards.or(number("SLURM_ARRAY_TASK_COUNT")?) else {
                bail!("--shard auto: SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT (give --shards N)");
            };
            return Self::checked(index, count, "--shard auto (SLURM_ARRAY_TASK_ID)");
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let Some(count) = shards else {
                bail!("--shard auto: JOB_COMPLETION_INDEX is set: give the job's completions as --shards N");
            };
            return Self::checked(index, count, "--shard auto (JOB_COMPLETION_INDEX)");
        }
        bail!("--shard auto: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set (give --shard K/N)")
    }

    fn checked(index: usize, count: usize, what: &str) -> Result<Self> {
        if !(1..=MAX_SHARDS).contains(&count) {
            bail!("{what}: N = {count}, expected 1 to {MAX_SHARDS}");
        }
        if index >= count {
            bail!("{what}: K = {index} is not below N = {count} (K counts from 0)");
        }
        Ok(Self { index, count })
    }

    /// The shard's folder name under `DIR/shards`: `K-of-N`.
    pub fn folder(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

/// The shard of every unit of `units` (all of the scenario's, in batch order) among `count`.
pub fn split(scenario: &Scenario, units: &[Unit], count: usize) -> Vec<usize> {
    let mut pieces: BTreeMap<(String, u32, usize), (Vec<usize>, f64)> = BTreeMap::new();
    for (i, unit) in units.iter().enumerate() {
        let key = match &scenario.sumo {
            // Every unit of a SUMO run with it: each SUMO run in one shard.
            Some(_) => (unit.day_type.clone(), unit.replication, 0),
            None => (String::new(), 0, i),
        };
        let piece = pieces.entry(key).or_insert_with(|| (Vec::new(), 0.0));
        piece.0.push(i);
        piece.1 += unit_cost(scenario, unit);
    }
    let mut pieces: Vec<(Vec<usize>, f64)> = pieces.into_values().collect();
    // Largest first, ties by the first unit: the same order for the same scenario.
    pieces.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.0[0].cmp(&b.0[0])));
    let mut load = vec![0.0_f64; count.max(1)];
    let mut shard_of = vec![0; units.len()];
    for (members, cost) in pieces {
        let lightest = (0..load.len())
            .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
            .unwrap_or(0);
        load[lightest] += cost;
        for i in members {
            shard_of[i] = lightest;
        }
    }
    shard_of
}

/// What a unit is expected to cost, in crossings: its vehicles (one for an empty lane-day, so
/// that none is free), and for a unit of a SUMO run its share of that run, from the size of
/// the network and the day type's route files (bytes / 1000).
fn unit_cost(scenario: &Scenario, unit: &Unit) -> f64 {
    let lane = &scenario.sites[unit.site].lanes[unit.lane];
    let vehicles = match lane.traffic.get(&unit.day_type) {
        Some(LaneTraffic::Synthetic(t)) => t.vehicles_per_day,
        Some(LaneTraffic::Recorded(days)) => days
            .get(unit.replication as usize)
            .or(days.first())
            .map_or(0, Vec::len) as f64,
        // SUMO's crossings are not known before SUMO runs: the SUMO share below stands for them.
        Some(LaneTraffic::Spooled(_)) | None => 0.0,
    };
    let sumo = scenario.sumo.as_ref().map_or(0.0, |setup| {
        let size = |p: &std::path::Path| std::fs::metadata(p).map_or(0, |m| m.len()) as f64;
        let routes: f64 = setup
            .demand
            .routes
            .get(&unit.day_type)
            .map_or(0.0, |files| files.iter().map(|f| size(f)).sum());
        (size(&setup.demand.net) + routes) / 1000.0
    });
    1.0 + vehicles + sumo
}

/// How one unit of a shard ended.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct UnitRecord {
    /// Its place among the scenario's units.
    pub index: usize,
    pub site: String,
    pub lane: String,
    pub day_type: String,
    pub replication: u32,
    /// "complete", or "failed" (its message is among the manifest's `errors`).
    pub status: String,
}

/// `DIR/shards/K-of-N/manifest.json`: what a shard ran, of what, and how it ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub program: String,
    /// "run" or "scan" (a site per candidate lane), and scan's `--top`.
    pub command: String,
    pub top: Option<usize>,
    /// The scenario file (absolute, for `merge` to read), as the command line named it (for
    /// summary.json), its hash, and the hash of SUMO's inputs.
    pub scenario: String,
    pub scenario_file: String,
    pub scenario_sha256: String,
    pub sumo_inputs_sha256: Option<serde_json::Value>,
    pub seed: u64,
    pub shard: usize,
    pub shards: usize,
    /// The settings the merged summary reports: every shard must share them.
    pub settings: ShardSettings,
    /// "complete", "failed" or "interrupted".
    pub status: String,
    pub errors: Vec<String>,
    /// units.bin's size and SHA-256, which `merge` checks.
    pub units_file: units_file::FileDigest,
    pub units: Vec<UnitRecord>,
    /// The crossing tables this shard's site-days were served from (merge counts each panel
    /// once, as one run builds it once).
    pub table_panels: Vec<crate::batch::tables::PanelRecord>,
    /// The SUMO runs of this shard, as summary.json's `sumo_runs` lists them, and SUMO's
    /// version.
    pub sumo_runs: Vec<serde_json::Value>,
    pub sumo_version: Option<String>,
    /// This shard's SUMO runs against their baseline runs (none without a baseline).
    pub baseline_runs: Vec<crate::traffic::baseline::BaselineRun>,
    pub timing: serde_json::Value,
}

/// What a shard was asked for beyond its scenario, as the merged summary reports it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ShardSettings {
    /// Whether SUMO's runs were compared with a baseline (`--with-baseline` or the scenario's).
    pub baseline: bool,
    pub balance_tol: f64,
    pub balance_tol_defaulted: bool,
    pub crossings: crate::report::CrossingsFormat,
    pub exact: bool,
    pub table_tol: f64,
}

/// The file of a shard's manifest, and of its units' rows.
pub const MANIFEST: &str = "manifest.json";
pub const UNITS_FILE: &str = "units.bin";

#[cfg(test)]
mod tests {
    use super::Shard;

    fn no_env(_: &str) -> Option<String> {
        None
    }

    #[test]
    fn a_shard_is_k_of_n_from_the_flag_or_the_scheduler() {
        assert_eq!(
            Shard::parse("2/7", None, &no_env).expect("2/7"),
            Shard { index: 2, count: 7 }
        );
        assert!(Shard::parse("7/7", None, &no_env).is_err());
        assert!(Shard::parse("1/0", None, &no_env).is_err());
        assert!(Shard::parse("auto", None, &no_env).is_err());
        let slurm = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("3".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::parse("auto", None, &slurm).expect("slurm"),
            Shard { index: 3, count: 4 }
        );
        let k8s = |k: &str| (k == "JOB_COMPLETION_INDEX").then(|| "1".to_string());
        assert!(Shard::parse("auto", None, &k8s).is_err());
        assert_eq!(
            Shard::parse("auto", Some(2), &k8s).expect("k8s"),
            Shard { index: 1, count: 2 }
        );
    }
}
