//! The batch's crossing tables (`bumpyield_core::table`): which a run builds, built before its
//! first crossing and shared by every day type and replication, optionally kept on disk.
//!
//! A table is built for a (vehicle, design, tyre, panel of speeds) only where the run crosses it
//! often enough to pay for it, judged from the traffic alone, so the choice never depends on
//! timing, the thread count or the shards: from [`REST_TABLE_MIN`] crossings its row from rest
//! (30–100 exact crossings), from [`SPIN_TABLE_MIN`] crossings that start with the generator
//! still spinning its rows over the inherited spin too (thousands). Everything else runs the
//! ODE.
//!
//! Whose traffic decides: the scenario's recipes and recordings are known before anything runs,
//! so one decision serves the whole run. SUMO's crossings are known only once its run for a day
//! type and replication is done, and a shard runs only some of them: there each SUMO run
//! decides the tables of its own site-days ([`TrafficGroup`]), so a site-day is served alike
//! whichever shard runs it. A panel built for several groups with the same budget is built
//! once.

use crate::output::write_file;
use crate::scenario::{Direction, Scenario};
use crate::traffic::{LaneTraffic, RecordedCrossing, TrafficPlan};
use crate::units::{MAX_CROSSING_SPEED_MPS, MIN_CROSSING_SPEED_MPS};
use anyhow::{Context, Result};
use bumpyield_core::table::{panel_bounds, panel_of, panels, MAX_TABLE_U0, REST_ENERGY_J};
use bumpyield_core::{HarvesterDesign, OdeReason, Panel, TableInputs, Tyre, Vehicle};
use rayon::prelude::*;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

use super::{CrossingRow, Source, Unit};

/// Expected crossings of a panel (an eighth of an octave of speed) from which its row from rest
/// pays off: it costs 30–100 exact crossings.
pub const REST_TABLE_MIN: f64 = 500.0;
/// Expected crossings with the generator still spinning from which a panel's rows over the
/// spin pay off: they cost SPIN_BUDGET_MIN exact crossings and more.
pub const SPIN_TABLE_MIN: f64 = 40_000.0;
/// A panel's rows over the spin may spend this share of the spinning crossings it will serve
/// in exact crossings, within [SPIN_BUDGET_MIN, SPIN_BUDGET_MAX]: the more it serves, the
/// closer its rows may get (scenarios/README.md has what each budget served). Refining a
/// panel to the end (about 100 000–190 000 exact crossings) takes the share it serves from
/// about 70 % to 95 %: that pays from about 400 000 spinning crossings, which this share gives
/// the largest budget.
const SPIN_BUDGET_SHARE: f64 = 0.3;
const SPIN_BUDGET_MIN: usize = 8_000;
const SPIN_BUDGET_MAX: usize = 128_000;

/// The exact crossings a panel's rows over the spin may spend, for `spinning` expected
/// crossings with a spinning generator: SPIN_BUDGET_SHARE of them rounded down to
/// SPIN_BUDGET_MIN times a power of two, at most SPIN_BUDGET_MAX (few distinct budgets, so
/// that SUMO runs of similar traffic share their panels); None below SPIN_TABLE_MIN.
fn spin_budget(spinning: f64) -> Option<usize> {
    (spinning >= SPIN_TABLE_MIN).then(|| {
        let share = SPIN_BUDGET_SHARE * spinning;
        let mut budget = SPIN_BUDGET_MIN;
        while budget * 2 <= SPIN_BUDGET_MAX && (budget * 2) as f64 <= share {
            budget *= 2;
        }
        budget
    })
}

/// A crossing counts as starting with a spinning generator when the one before it came less
/// than this long before: the time a generator at 1 m/s needs to fall under REST_ENERGY_J.
fn spin_window_s(design: &HarvesterDesign) -> f64 {
    let u_rest = (2.0 * REST_ENERGY_J / design.generator_mass()).sqrt();
    (1.0 / u_rest).ln() / design.spin_down_rate()
}

/// What a table is a function of besides speed and spin: serialised, so it orders and hashes.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Combination {
    design: String,
    vehicle: String,
    tyre: String,
}

impl Combination {
    /// The combination, None if one of its parts does not serialise (its crossings then run
    /// the ODE).
    pub fn of(design: &HarvesterDesign, vehicle: &Vehicle, tyre: Tyre) -> Option<Self> {
        Some(Self {
            design: serde_json::to_string(design).ok()?,
            vehicle: serde_json::to_string(vehicle).ok()?,
            tyre: serde_json::to_string(&tyre).ok()?,
        })
    }
}

/// Whose traffic decides a site-day's tables: None for the scenario's own traffic (the whole
/// run decides), the SUMO run (day type, replication) for a `[sumo]` scenario's site-days.
pub type TrafficGroup = Option<(String, u32)>;

/// The traffic group of `unit`.
pub fn group_of(scenario: &Scenario, unit: &Unit) -> TrafficGroup {
    scenario
        .sumo
        .as_ref()
        .map(|_| (unit.day_type.clone(), unit.replication))
}

/// A built panel: its combination, panel number and spin budget.
type PanelKey = (Combination, usize, Option<usize>);

/// How a run's tables came out: in summary.json.
#[derive(Debug, Clone, Default, Serialize)]
pub struct TableReport {
    pub crossing_model: &'static str,
    pub table_tol: f64,
    /// Vehicle × design × tyre combinations with at least one table.
    pub combinations: usize,
    /// Panels of speed tabulated, and of them those with rows over the inherited spin.
    pub panels: usize,
    pub panels_with_spin: usize,
    /// Exact crossings spent building them (0 for those read from `--table-cache`).
    pub exact_crossings_for_tables: usize,
    pub panels_from_cache: usize,
    pub crossings_from_table: u64,
    pub crossings_from_ode: u64,
    /// The ODE's crossings by why no table served them (`bumpyield_core::OdeReason`; every
    /// reason named, 0 where none).
    pub crossings_from_ode_by_reason: BTreeMap<&'static str, u64>,
    /// Largest relative error of an accepted check between the nodes: in the energies, tyre
    /// work and carried state (held to table_tol), and in the peaks (held to 10 × table_tol).
    pub worst_check_error_energy: f64,
    pub worst_check_error_peak: f64,
    /// The panels behind the figures above, for a shard's manifest (merge puts the shards'
    /// together, each panel once).
    #[serde(skip)]
    pub panel_records: Vec<PanelRecord>,
}

/// One panel a run used, as its report counts it.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PanelRecord {
    /// SHA-256 of the combination, and of the combination with the panel and its budget: the
    /// same panel has the same key in every shard.
    pub combination: String,
    pub key: String,
    pub spin: bool,
    pub cached: bool,
    pub exact_crossings: usize,
    pub worst_energy_error: f64,
    pub worst_peak_error: f64,
}

impl TableReport {
    /// The report of `model` over `records` (each panel once) and the crossings served.
    pub fn of(
        model: &'static str,
        table_tol: f64,
        records: Vec<PanelRecord>,
        served: &Served,
    ) -> Self {
        let combinations: std::collections::BTreeSet<&str> =
            records.iter().map(|r| r.combination.as_str()).collect();
        let mut report = Self {
            crossing_model: model,
            table_tol,
            combinations: combinations.len(),
            panels: records.len(),
            crossings_from_table: served.from_table,
            crossings_from_ode: served.from_ode.iter().sum(),
            crossings_from_ode_by_reason: OdeReason::ALL
                .iter()
                .zip(&served.from_ode)
                .map(|(why, &n)| (why.name(), n))
                .collect(),
            ..Self::default()
        };
        for r in &records {
            report.panels_with_spin += usize::from(r.spin);
            if r.cached {
                report.panels_from_cache += 1;
            } else {
                report.exact_crossings_for_tables += r.exact_crossings;
            }
            report.worst_check_error_energy =
                report.worst_check_error_energy.max(r.worst_energy_error);
            report.worst_check_error_peak = report.worst_check_error_peak.max(r.worst_peak_error);
        }
        report.panel_records = records;
        report
    }
}

/// Simulated crossings counted by where their figures came from.
#[derive(Debug, Clone, Default)]
pub struct Served {
    pub from_table: u64,
    /// In the order of [`OdeReason::ALL`].
    pub from_ode: [u64; OdeReason::ALL.len()],
}

impl Served {
    /// Counts a unit's rows.
    pub fn add(&mut self, rows: &[CrossingRow]) {
        for row in rows {
            match row.source {
                Source::Counted(_) => {}
                Source::Table => self.from_table += 1,
                Source::Ode(why) => self.from_ode[why.index()] += 1,
            }
        }
    }
}

/// A run's tables, ready to serve.
pub struct Tables {
    model: &'static str,
    table_tol: f64,
    /// The panels each traffic group's crossings are served from.
    served: BTreeMap<(TrafficGroup, Combination, usize), Arc<Panel>>,
    records: Vec<PanelRecord>,
    counted: Mutex<Served>,
}

/// What building tables needs from the run.
pub struct TableSettings<'a> {
    pub table_tol: f64,
    /// `--table-cache DIR`.
    pub cache: Option<&'a Path>,
    pub balance_tol: f64,
    /// Interrupts the build between exact crossings (it ends with an error then).
    pub cancel: &'a crate::cancel::Cancel,
}

/// Per (traffic group, combination, panel): expected crossings and those among them with a
/// spinning generator; and what each combination is.
#[derive(Default)]
struct Counts {
    crossings: BTreeMap<(TrafficGroup, Combination, usize), (f64, f64)>,
    inputs: BTreeMap<Combination, (HarvesterDesign, Vehicle, Tyre)>,
}

impl Counts {
    /// The combination of a vehicle on a design and tyre, registered (None: see
    /// [`Combination::of`]).
    fn combination(
        &mut self,
        design: &HarvesterDesign,
        vehicle: &Vehicle,
        tyre: Tyre,
    ) -> Option<Combination> {
        let combo = Combination::of(design, vehicle, tyre)?;
        self.inputs
            .entry(combo.clone())
            .or_insert_with(|| (design.clone(), vehicle.clone(), tyre));
        Some(combo)
    }

    fn add(&mut self, group: &TrafficGroup, combo: &Combination, k: usize, n: f64, spinning: f64) {
        let e = self
            .crossings
            .entry((group.clone(), combo.clone(), k))
            .or_default();
        e.0 += n;
        e.1 += spinning;
    }

    /// Counts a recorded day's crossings (a recording's or SUMO's), in time order.
    fn add_recorded(
        &mut self,
        scenario: &Scenario,
        group: &TrafficGroup,
        design: &HarvesterDesign,
        tyre: Tyre,
        window: f64,
        day: &[RecordedCrossing],
    ) {
        let mut last = f64::NEG_INFINITY;
        let mut combos: BTreeMap<(&str, Option<u64>), Option<Combination>> = BTreeMap::new();
        for a in day {
            let spinning = a.time_s - last < window;
            last = a.time_s;
            let (Some(class), Some(k)) = (&a.vehicle, simulated_panel(a.speed_mps)) else {
                continue;
            };
            let key = (class.as_str(), a.mass_kg.map(f64::to_bits));
            let combo = match combos.get(&key) {
                Some(combo) => combo.clone(),
                None => {
                    let vehicle = &scenario.vehicles[class];
                    let scaled = a.mass_kg.and_then(|m| vehicle.with_total_mass(m).ok());
                    let combo = self.combination(design, scaled.as_ref().unwrap_or(vehicle), tyre);
                    combos.insert(key, combo.clone());
                    combo
                }
            };
            if let Some(combo) = combo {
                self.add(group, &combo, k, 1.0, f64::from(u8::from(spinning)));
            }
        }
    }

    /// The panel every traffic group wants, with its budget.
    fn wanted(&self) -> BTreeMap<(TrafficGroup, Combination, usize), Option<usize>> {
        self.crossings
            .iter()
            .filter(|(_, &(all, _))| all >= REST_TABLE_MIN)
            .map(|(key, &(_, spinning))| (key.clone(), spin_budget(spinning)))
            .collect()
    }
}

impl Tables {
    /// No table: every crossing from the ODE (`--exact`).
    pub fn none(model: &'static str, table_tol: f64) -> Self {
        Self {
            model,
            table_tol,
            served: BTreeMap::new(),
            records: Vec::new(),
            counted: Mutex::default(),
        }
    }

    /// The tables that pay off for `units` (those the run simulates) with each site's design
    /// from `design_for`, built (in parallel) or read from the cache. The scenario's own
    /// traffic is judged over all of its site-days, SUMO's per SUMO run ([`TrafficGroup`]).
    pub fn build(
        scenario: &Scenario,
        plan: &TrafficPlan,
        units: &[Unit],
        design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
        settings: &TableSettings<'_>,
    ) -> Result<Self> {
        let all = super::units(scenario);
        let judged = if scenario.sumo.is_some() { units } else { &all };
        let counts = count(scenario, plan, judged, design_for);
        let wanted = counts.wanted();
        let builds: std::collections::BTreeSet<PanelKey> = wanted
            .iter()
            .map(|((_, combo, k), spin)| (combo.clone(), *k, *spin))
            .collect();
        let inputs: BTreeMap<&Combination, TableInputs> = counts
            .inputs
            .iter()
            .map(|(combo, (design, vehicle, tyre))| {
                let inputs = TableInputs {
                    design: design.clone(),
                    vehicle: vehicle.clone(),
                    tyre: *tyre,
                    options: scenario.options,
                    table_tol: settings.table_tol,
                };
                (combo, inputs)
            })
            .collect();
        let builds: Vec<PanelKey> = builds.into_iter().collect();
        let built: Vec<Result<(Panel, bool)>> = builds
            .par_iter()
            .map(|(combo, k, spin)| panel(&inputs[&combo], *k, *spin, settings))
            .collect();
        let mut tables = Self::none("table", settings.table_tol);
        let mut usable: BTreeMap<PanelKey, Arc<Panel>> = BTreeMap::new();
        for (key, b) in builds.into_iter().zip(built) {
            let (panel, cached) = b?;
            // A table whose exact crossings do not all pass the run's balance check is not
            // used: its crossings run the ODE and are checked one by one.
            if panel.stats.worst_balance > settings.balance_tol {
                continue;
            }
            tables.records.push(record(&key, &panel, cached));
            usable.insert(key, Arc::new(panel));
        }
        for ((group, combo, k), spin) in wanted {
            if let Some(panel) = usable.get(&(combo.clone(), k, spin)) {
                tables.served.insert((group, combo, k), Arc::clone(panel));
            }
        }
        Ok(tables)
    }

    /// The panels of one combination for a traffic group's site-days, in speed order (None
    /// where none was built).
    pub fn of(&self, group: &TrafficGroup, combo: &Combination) -> Vec<Option<Arc<Panel>>> {
        (0..panels())
            .map(|k| self.served.get(&(group.clone(), combo.clone(), k)).cloned())
            .collect()
    }

    pub fn is_empty(&self) -> bool {
        self.served.is_empty()
    }

    /// Counts a unit's rows by where their figures came from.
    pub fn tally(&self, rows: &[CrossingRow]) {
        self.counted
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .add(rows);
    }

    /// The report, with the crossings served so far.
    pub fn report(&self) -> TableReport {
        TableReport::of(
            self.model,
            self.table_tol,
            self.records.clone(),
            &self.counted.lock().unwrap_or_else(|p| p.into_inner()),
        )
    }
}

/// The record of a panel built (or read) for `key`.
fn record(key: &PanelKey, panel: &Panel, cached: bool) -> PanelRecord {
    let (combo, k, spin) = key;
    let combination =
        sha256(format!("{}|{}|{}", combo.design, combo.vehicle, combo.tyre).as_bytes());
    PanelRecord {
        key: sha256(format!("{combination}|{k}|{spin:?}").as_bytes()),
        combination,
        spin: spin.is_some(),
        cached,
        exact_crossings: panel.stats.exact_crossings,
        worst_energy_error: panel.stats.worst_energy_error,
        worst_peak_error: panel.stats.worst_peak_error,
    }
}

/// Panel `k` of `inputs`, from the cache when it holds it and it checks out (and true then),
/// else built (and put in the cache; a cache that cannot take it is said, not fatal). A cache
/// file that is there but wrong is said and rebuilt.
fn panel(
    inputs: &TableInputs,
    k: usize,
    spin: Option<usize>,
    settings: &TableSettings<'_>,
) -> Result<(Panel, bool)> {
    // Only with a cache: the key hashes the whole program.
    let key = settings.cache.and_then(|_| cache_key(inputs, k, spin));
    let file = settings
        .cache
        .zip(key.as_deref())
        .map(|(dir, key)| dir.join(format!("table-{key}.json")));
    if let (Some(file), Some(key)) = (&file, &key) {
        match read_cached(file, inputs, k, key) {
            Ok(Some(panel)) => return Ok((panel, true)),
            Ok(None) => {}
            Err(why) => crate::note!(
                "bumpyield: warning: the table cache file {} is wrong ({why}): the table is built afresh",
                file.display()
            ),
        }
    }
    let stop = || settings.cancel.is_cancelled();
    let panel = inputs.build_panel_until(k, spin, &stop).with_context(|| {
        let (lo, hi) = panel_bounds(k);
        format!("building the crossing table of {lo:.2}–{hi:.2} m/s")
    })?;
    if let Some(file) = &file {
        let kept = serde_json::to_vec(&Cached::of(&panel)?)
            .map_err(anyhow::Error::from)
            .and_then(|bytes| write_file(file, &bytes, "--table-cache"));
        if let Err(e) = kept {
            crate::note!(
                "bumpyield: warning: the crossing table is not kept in the cache: {}",
                crate::error_text(&e)
            );
        }
    }
    Ok((panel, false))
}

/// A cache file: the panel and the SHA-256 of its serialisation, so that a damaged file is
/// rebuilt, not trusted (one edited with its hash recomputed is caught by [`spot_check`]).
#[derive(Serialize, serde::Deserialize)]
struct Cached {
    panel_sha256: String,
    panel: Panel,
}

impl Cached {
    fn of(panel: &Panel) -> Result<Self> {
        Ok(Self {
            panel_sha256: sha256(&serde_json::to_vec(panel)?),
            panel: panel.clone(),
        })
    }
}

fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The SHA-256 of the running program: a table is only reused by the very build that made it
/// (a change to the physics changes the tables). None when the program cannot be read: no
/// cache then.
fn program_sha256() -> Option<&'static str> {
    static PROGRAM: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    PROGRAM
        .get_or_init(|| {
            let exe = std::env::current_exe().ok()?;
            Some(sha256(&std::fs::read(exe).ok()?))
        })
        .as_deref()
}

/// The key of a panel in the cache (its file is DIR/table-<key>.json): the hash over
/// everything the panel depends on, its inputs, the panel, its budget and the program that
/// builds it.
fn cache_key(inputs: &TableInputs, k: usize, spin: Option<usize>) -> Option<String> {
    let key = serde_json::json!({
        "program": concat!("bumpyield ", env!("CARGO_PKG_VERSION")),
        "program_sha256": program_sha256()?,
        "inputs": inputs,
        "panel": k,
        "spin_budget": spin,
    });
    Some(sha256(key.to_string().as_bytes()))
}

/// The cached panel `key` of `inputs` (None when the cache has no such file), if the file is
/// a regular file that parses, whose panel matches its hash, is consistent and agrees with
/// exact crossings where [`spot_check`] looks; else what is wrong with it.
fn read_cached(
    file: &Path,
    inputs: &TableInputs,
    k: usize,
    key: &str,
) -> std::result::Result<Option<Panel>, String> {
    let meta = match std::fs::symlink_metadata(file) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        meta => meta.map_err(|e| e.to_string())?,
    };
    if !meta.is_file() || meta.len() > 64 << 20 {
        return Err("not a regular file of at most 64 MiB".into());
    }
    let bytes = std::fs::read(file).map_err(|e| e.to_string())?;
    let cached: Cached =
        serde_json::from_slice(&bytes).map_err(|e| format!("not a cached table: {e}"))?;
    let bytes = serde_json::to_vec(&cached.panel).map_err(|e| e.to_string())?;
    if sha256(&bytes) != cached.panel_sha256 {
        return Err("its table does not match its SHA-256".into());
    }
    if !cached.panel.is_consistent(k) {
        return Err("its table is not one a build makes".into());
    }
    spot_check(&cached.panel, inputs, k, key)?;
    Ok(Some(cached.panel))
}

/// Exact crossings a panel read from the cache is checked against before it serves, at points
/// it serves drawn from its key (so every run checks the same ones): a hash proves no more than
/// that the file is whole, these that its figures are the physics'.
const CACHE_CHECKS: usize = 4;
/// Points drawn at most to find CACHE_CHECKS that the panel serves (half of them from rest,
/// half with the generator spinning, log-uniform up to MAX_TABLE_U0).
const CACHE_DRAWS: usize = 64;

/// Whether `panel` agrees with exact crossings to its `table_tol` (peaks to 10 ×) at
/// CACHE_CHECKS points it serves, drawn from `key`; else where it does not.
fn spot_check(
    panel: &Panel,
    inputs: &TableInputs,
    k: usize,
    key: &str,
) -> std::result::Result<(), String> {
    let (lo, hi) = panel_bounds(k);
    // Twice the slowest spin that is not rest, so that no drawn spin is served as rest.
    let slowest = 2.0 * (2.0 * REST_ENERGY_J / inputs.design.generator_mass()).sqrt();
    let mut checked = 0;
    for draw in 0..CACHE_DRAWS {
        if checked == CACHE_CHECKS {
            break;
        }
        let bits = Sha256::digest(format!("{key}|{draw}").as_bytes());
        let share = |i: usize| {
            f64::from(u32::from_le_bytes([0, 1, 2, 3].map(|b| bits[4 * i + b]))) / 2f64.powi(32)
        };
        let speed = lo + (hi - lo) * share(0);
        let u0 = if draw % 2 == 0 || slowest >= MAX_TABLE_U0 {
            0.0
        } else {
            slowest * (MAX_TABLE_U0 / slowest).powf(share(1))
        };
        match panel.agrees_with_exact(inputs, speed, u0) {
            Ok(None) => {}
            Ok(Some(true)) => checked += 1,
            Ok(Some(false)) => {
                return Err(format!(
                    "at {speed:.4} m/s with the generator at {u0:.4} m/s its figures are not within table_tol = {:e} of the exact crossing",
                    inputs.table_tol
                ))
            }
            Err(e) => return Err(format!("the exact crossing at {speed:.4} m/s failed: {e}")),
        }
    }
    Ok(())
}

/// Expected crossings per (combination, panel) over `units`, and those with a spinning
/// generator.
fn count(
    scenario: &Scenario,
    plan: &TrafficPlan,
    units: &[Unit],
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
) -> Counts {
    let mut counts = Counts::default();
    for unit in units {
        let group = group_of(scenario, unit);
        let site = &scenario.sites[unit.site];
        let lane = &site.lanes[unit.lane];
        let design = match lane.direction {
            Direction::Forward => design_for(unit.site),
            Direction::Reverse => design_for(unit.site).mirrored(),
        };
        let window = spin_window_s(&design);
        match plan.lane_day(unit.site, unit.lane, &unit.day_type) {
            Some(LaneTraffic::Synthetic(t)) => {
                // Poisson arrivals: a share 1 − e^(−rate·window) of each hour's follow
                // another within the window.
                let spinning: f64 = t
                    .hourly_shares
                    .iter()
                    .map(|s| {
                        let n = t.vehicles_per_day * s;
                        n * (1.0 - (-n / 3600.0 * window).exp())
                    })
                    .sum::<f64>()
                    / t.vehicles_per_day.max(1e-300);
                for ((class, share), speeds) in t.mix.iter().zip(&t.speeds) {
                    let vehicle = &scenario.vehicles[class];
                    let Some(combo) = counts.combination(&design, vehicle, site.tyre) else {
                        continue;
                    };
                    let n = t.vehicles_per_day * share;
                    for (k, p) in panel_shares(speeds) {
                        counts.add(&group, &combo, k, n * p, n * p * spinning);
                    }
                }
            }
            Some(LaneTraffic::Recorded(days)) => {
                let day = days.get(unit.replication as usize).or(days.first());
                let day = day.map_or(&[][..], Vec::as_slice);
                counts.add_recorded(scenario, &group, &design, site.tyre, window, day);
            }
            Some(LaneTraffic::Spooled(days)) => {
                // A day that cannot be read back counts nothing: the batch fails its unit,
                // saying why.
                let day = days
                    .get(unit.replication as usize)
                    .and_then(Option::as_ref)
                    .and_then(|day| day.read().ok())
                    .unwrap_or_default();
                counts.add_recorded(scenario, &group, &design, site.tyre, window, &day);
            }
            None => {}
        }
    }
    counts
}

/// The panel of a speed the batch simulates (None for the counted, not simulated).
pub fn simulated_panel(speed: f64) -> Option<usize> {
    if (MIN_CROSSING_SPEED_MPS..=MAX_CROSSING_SPEED_MPS).contains(&speed) {
        panel_of(speed)
    } else {
        None
    }
}

/// The share of a clipped normal speed distribution in each panel.
fn panel_shares(d: &crate::traffic::synthetic::SpeedDistribution) -> Vec<(usize, f64)> {
    let cdf = |x: f64| {
        if x < d.min {
            0.0
        } else if x >= d.max {
            1.0
        } else if d.sd <= 0.0 {
            f64::from(u8::from(x >= d.mean))
        } else {
            0.5 * (1.0 + libm::erf((x - d.mean) / (d.sd * std::f64::consts::SQRT_2)))
        }
    };
    (0..panels())
        .map(|k| {
            let (lo, hi) = panel_bounds(k);
            (k, cdf(hi) - cdf(lo))
        })
        .filter(|&(_, p)| p > 0.0)
        .collect()
}
