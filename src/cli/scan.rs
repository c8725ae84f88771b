//! `bumpyield scan`: every lane of a `[sumo]` scenario's network that passes its `[scan]`
//! filters a candidate site, through the pipeline's stages as `run` goes: load, candidates,
//! traffic (the same SUMO runs for all), batch, year, ranking, outputs (scan.csv,
//! scan.geojson, summary.json, with `--report` report.html) in one output set.

use super::run::{
    commit_undone, default_out, say, simulate, strict_failure, timing, warnings, Context, Undone,
};
use super::shard::ShardJob;
use super::{Outcome, ScanArgs};
use crate::cancel::Cancel;
use crate::output::{partial_of, remove_set, OutputSet};
use crate::report::html::{render_scan, ScanPage};
use crate::report::map::{network_map, MapLane};
use crate::report::summary::{summary, RunSettings};
use crate::report::RunWriter;
use crate::scan::{geojson, rank, scan_scenario, Candidate, ScanNetwork, ScanRow, SpeedTally};
use crate::scenario::scan::{ScanPosition, DEFAULT_TOP, MAX_TOP};
use crate::scenario::Scenario;
use crate::traffic::TrafficPlan;
use crate::year::Year;
use anyhow::{bail, Context as _, Result};
use std::io::Write as _;

/// A scan's candidates: the network, its lanes that pass the filters and the scenario with a
/// site per candidate, and how many are shown.
pub(super) struct Scan<'s> {
    scenario: &'s Scenario,
    network: ScanNetwork,
    candidates: Vec<Candidate>,
    pub(super) scanned: Scenario,
    defaults: Vec<String>,
    top: usize,
}

impl<'s> Scan<'s> {
    /// The candidates of `scenario`, `top` (`--top`) of them shown.
    pub(super) fn of(scenario: &'s Scenario, top: Option<usize>) -> Result<Self> {
        let mut defaults = scenario.defaults.clone();
        defaults.extend(scenario.scan.defaults.iter().cloned());
        if scenario.sites.is_empty() {
            defaults.push(
                "the candidates' design = \"thesis\", tyre = \"disc\" (no [[site]] names one)"
                    .into(),
            );
        }
        let top = match top.or(scenario.scan.top) {
            Some(n) if !(1..=MAX_TOP).contains(&n) => bail!("--top {n}: expected 1 to {MAX_TOP}"),
            Some(n) => n,
            None => {
                defaults.push(format!("scan.top = {DEFAULT_TOP}"));
                DEFAULT_TOP
            }
        };
        let network = ScanNetwork::of(scenario)?;
        let file = scenario.file.display().to_string();
        let candidates = network.candidates(&scenario.scan, &file)?;
        let scanned = scan_scenario(scenario, &candidates)?;
        Ok(Self {
            scenario,
            network,
            candidates,
            scanned,
            defaults,
            top,
        })
    }
}

pub fn scan(args: &ScanArgs, cancel: &Cancel) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let common = &args.common;
    let scenario = Scenario::load(&common.scenario, common.seed)?;
    let ctx = Context::new(common, &scenario, cancel)?;
    let scan = Scan::of(&scenario, args.top)?;
    if let Some(shard) = &args.shard {
        let job = ShardJob {
            common,
            crossings: args.crossings,
            report: args.report,
            shard,
            shards: args.shards,
            command: "scan",
            top: args.top,
        };
        return super::shard::run_shard(&job, &scan.scanned, &ctx, cancel);
    }
    let out = common
        .out
        .clone()
        .unwrap_or_else(|| default_out(&common.scenario, "-scan"));
    let scanned = &scan.scanned;
    let set = OutputSet::begin(&out, "--out")?;
    let plan = super::run::traffic_of(scanned, &ctx, cancel, &|_, _| true)?;
    let mut writer = RunWriter::new(scanned, set, args.crossings)?;
    let mut speeds = SpeedTally::new(scanned);
    let design_of = |site: usize| scanned.site_design(site);
    let (undone, tables) = simulate(
        scanned,
        &plan,
        &design_of,
        &ctx,
        "scan",
        &mut |unit, rows| {
            speeds.add_unit(unit, rows);
            writer.add_unit(unit, rows)
        },
    )?;
    let (set, year) = writer.finish()?;
    if !undone.is_empty() {
        return keep_partial(set, &undone, crate::batch::units(scanned).len());
    }
    let settings = RunSettings {
        balance_tol: ctx.balance_tol,
        balance_tol_defaulted: common.balance_tol.is_none(),
        tables,
        crossings: args.crossings,
    };
    let made = Made {
        plan: &plan,
        year: &year,
        speeds: &speeds,
        settings: &settings,
        timing: timing(started, &ctx),
    };
    let ending = Ending {
        out: &out,
        report: args.report,
        strict: common.strict,
    };
    scan.write(set, &made, &ending, &|_| {})
}

/// What a scan's batch made (or a merge of its shards).
pub(super) struct Made<'a> {
    pub(super) plan: &'a TrafficPlan,
    pub(super) year: &'a Year,
    pub(super) speeds: &'a SpeedTally,
    pub(super) settings: &'a RunSettings,
    pub(super) timing: serde_json::Value,
}

/// Where a scan's outputs go and what it was asked for besides.
pub(super) struct Ending<'a> {
    pub(super) out: &'a std::path::Path,
    pub(super) report: bool,
    pub(super) strict: bool,
}

impl Scan<'_> {
    /// The ranking and the scan's files into `set`, committed; `adjust` has the last word on
    /// summary.json (a merge's shards).
    pub(super) fn write(
        &self,
        set: OutputSet,
        made: &Made<'_>,
        ending: &Ending<'_>,
        adjust: &dyn Fn(&mut serde_json::Value),
    ) -> Result<Outcome> {
        let (scenario, scanned, year) = (self.scenario, &self.scanned, made.year);
        let rows = rank(&self.candidates, year, made.speeds);
        let warnings = warnings(scanned, made.plan, &year.warnings);
        let timing = made.timing.clone();
        let mut record = summary(scanned, made.plan, year, made.settings, &warnings, timing);
        let page = ScanPage {
            design: &scanned.sites[0].design,
            filters: scenario.scan.filters(),
            position: position_in_words(scenario.scan.position),
            without_vehicles: rows.iter().filter(|r| r.vehicles_per_year == 0.0).count(),
            top: self.top,
            defaults: &self.defaults,
        };
        scan_record(&mut record, &rows, &page, self.network.projected);
        adjust(&mut record);
        set.write("scan.csv", &crate::scan::csv(&rows)?)?;
        let projected = self.network.projected;
        let mut shapes = set.create("scan.geojson")?;
        geojson(
            &scenario.name,
            &self.candidates,
            &rows,
            projected,
            &mut shapes,
        )?;
        shapes.flush().context("cannot write scan.geojson")?;
        let text = crate::output::json_text(&record)?;
        set.write("summary.json", text.as_bytes())?;
        if ending.report {
            let map = map_of(&self.network, &self.candidates, &rows, self.top);
            set.write(
                "report.html",
                render_scan(scanned, &rows, &map, &page)?.as_bytes(),
            )?;
        }
        if ending.strict && !warnings.is_empty() {
            return strict_failure(set, &warnings);
        }
        set.commit()?;
        remove_set(&partial_of(ending.out));
        say(&table(scenario, &rows, self.top))?;
        say(&format!("outputs in {}\n", ending.out.display()))?;
        Ok(Outcome::Ok)
    }
}

/// The loop's place on each lane, in words.
fn position_in_words(position: ScanPosition) -> String {
    match position {
        ScanPosition::Middle => "the middle of the lane".into(),
        ScanPosition::Metres(m) => format!("{m} m from the lane's start"),
        ScanPosition::Fraction(f) => format!("{f} of the lane's length from its start"),
    }
}

/// summary.json of a scan: the run's record with the best `page.top` candidates in place of
/// every site's year (scan.csv has them all), the scan's filters and defaults beside it.
fn scan_record(
    record: &mut serde_json::Value,
    rows: &[ScanRow],
    page: &ScanPage<'_>,
    projected: bool,
) {
    let best = &rows[..page.top.min(rows.len())];
    record["sites"] = serde_json::json!(best);
    record["defaults_applied"] = serde_json::json!(page.defaults);
    record["scan"] = serde_json::json!({
        "candidates": rows.len(),
        "candidates_without_vehicles": page.without_vehicles,
        "filters": page.filters,
        "position": page.position,
        "design": page.design,
        "coordinates": if projected { "WGS84 (lon, lat) through the network's projection" } else { "network coordinates (the network has no projection)" },
        "bumps_written": false,
    });
}

/// The network map: every lane, the candidates coloured, the best `top` labelled by rank.
fn map_of(network: &ScanNetwork, candidates: &[Candidate], rows: &[ScanRow], top: usize) -> String {
    let lanes: Vec<Vec<(f64, f64)>> = network
        .net
        .lanes
        .values()
        .map(|l| l.shape.clone())
        .collect();
    let ranks: std::collections::BTreeMap<&str, &ScanRow> =
        rows.iter().map(|r| (r.lane.as_str(), r)).collect();
    let mut on_map: Vec<MapLane<'_>> = candidates
        .iter()
        .filter_map(|c| {
            let lane = network.net.lanes.get(&c.lane)?;
            let row = ranks.get(c.lane.as_str())?;
            Some(MapLane {
                shape: &lane.shape,
                kwh_per_year: row.kwh_per_year,
                label: (row.rank <= top).then(|| format!("{}. {}", row.rank, row.lane)),
            })
        })
        .collect();
    // Labels are placed best first, so the best get the places they want.
    on_map.sort_by_key(|m| m.label.is_none());
    network_map(&lanes, &on_map)
}

/// What a scan that did not finish leaves: errors.txt in `DIR.partial` (no ranking of some
/// candidates only); the previous complete set in `DIR` stays as it was.
fn keep_partial(set: OutputSet, undone: &Undone, units: usize) -> Result<Outcome> {
    let partial = match commit_undone(set, undone)? {
        Ok(partial) => partial,
        Err(interrupted) => return Ok(interrupted),
    };
    Ok(Outcome::CheckFailed(format!(
        "{}; no ranking was written, the errors are in {}",
        undone.said(units),
        partial.join("errors.txt").display()
    )))
}

/// The best `top` candidates, as printed.
fn table(scenario: &Scenario, rows: &[ScanRow], top: usize) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: {} candidate lane{}, the best {}",
        scenario.name,
        rows.len(),
        if rows.len() == 1 { "" } else { "s" },
        top.min(rows.len())
    );
    let mut cells: Vec<Vec<String>> =
        vec![
            ["rank", "lane", "kWh/year", "vehicles/year", "kWh/1000 veh"]
                .map(String::from)
                .to_vec(),
        ];
    for r in rows.iter().take(top) {
        cells.push(vec![
            r.rank.to_string(),
            r.lane.clone(),
            format!("{:.2}", r.kwh_per_year),
            format!("{:.0}", r.vehicles_per_year),
            format!("{:.3}", r.kwh_per_1000_vehicles),
        ]);
    }
    // The lane left-aligned, as wide as the longest lane id.
    out.push_str(&crate::report::table::columns(&cells, &[1]));
    out
}
