//! `bumpyield run --shard K/N` (and `scan --shard K/N`) and `bumpyield merge DIR`: a run split
//! over processes and put back together, byte for byte (see [`crate::shard`]).

use super::run::{default_out, say, simulate_units, strict_failure, timing, warnings, Context};
use super::scan::{Ending, Made, Scan};
use super::{MergeArgs, Outcome, ScenarioArgs};
use crate::batch::tables::{Served, TableReport};
use crate::batch::{self, Unit};
use crate::cancel::Cancel;
use crate::output::OutputSet;
use crate::report::summary::{summary, RunSettings};
use crate::report::{self, CrossingsFormat, RunWriter};
use crate::scan::SpeedTally;
use crate::scenario::Scenario;
use crate::shard::units_file::{UnitsReader, UnitsWriter};
use crate::shard::{self, Manifest, Shard, ShardSettings, UnitRecord, MANIFEST, UNITS_FILE};
use crate::traffic::TrafficPlan;
use anyhow::{anyhow, bail, Context as _, Result};

/// The suffix of a shard's folder that did not finish (see [`crate::output::partial_of`]).
const PARTIAL: &str = ".partial";
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What a shard of `run` or `scan` was asked for.
pub(super) struct ShardJob<'a> {
    pub(super) common: &'a ScenarioArgs,
    pub(super) crossings: CrossingsFormat,
    pub(super) report: bool,
    /// `--shard` as typed, and `--shards`.
    pub(super) shard: &'a str,
    pub(super) shards: Option<usize>,
    /// "run" or "scan", and scan's `--top`.
    pub(super) command: &'static str,
    pub(super) top: Option<usize>,
}

/// The shard's settings, as its manifest records them.
fn settings_of(job: &ShardJob<'_>, ctx: &Context<'_>, scenario: &Scenario) -> ShardSettings {
    ShardSettings {
        baseline: scenario.sumo.as_ref().is_some_and(|s| s.baseline.is_some()),
        balance_tol: ctx.balance_tol,
        balance_tol_defaulted: job.common.balance_tol.is_none(),
        crossings: job.crossings,
        exact: ctx.exact,
        table_tol: ctx.table_tol,
    }
}

/// Runs share `job.shard` of the units of `scenario` (a scan's: a site per candidate) into
/// `DIR/shards/K-of-N/`.
pub(super) fn run_shard(
    job: &ShardJob<'_>,
    scenario: &Scenario,
    ctx: &Context<'_>,
    cancel: &Cancel,
) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let args = job.common;
    if job.report {
        bail!("--report with --shard: the report needs the whole year; run without --shard for it");
    }
    let shard = Shard::parse(job.shard, job.shards, &|k| std::env::var(k).ok())?;
    let suffix = if job.command == "scan" { "-scan" } else { "" };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.scenario, suffix));
    let folder = out.join("shards").join(shard.folder());
    // Neither DIR nor DIR/shards may be a symlink: no write goes through one.
    crate::output::prepare_folder(&out, "--out")?;
    crate::output::prepare_folder(&out.join("shards"), "--out")?;
    let set = OutputSet::begin(&folder, "--out")?;
    let all = batch::units(scenario);
    let shard_of = shard::split(scenario, &all, shard.count);
    let mine: Vec<usize> = (0..all.len())
        .filter(|&i| shard_of[i] == shard.index)
        .collect();
    let runs: BTreeSet<(String, u32)> = mine
        .iter()
        .map(|&i| (all[i].day_type.clone(), all[i].replication))
        .collect();
    // A SUMO run no site-day reads (a day type the calendar does not have) is still listed in
    // summary.json's `sumo_runs`: shard 0 runs it.
    let read: BTreeSet<(String, u32)> = all
        .iter()
        .map(|u| (u.day_type.clone(), u.replication))
        .collect();
    let plan = super::run::traffic_of(scenario, ctx, cancel, &|d, r| {
        let run = (d.to_string(), r);
        runs.contains(&run) || (shard.index == 0 && !read.contains(&run))
    })?;
    let units: Vec<Unit> = mine.iter().map(|&i| all[i].clone()).collect();
    let index_of: BTreeMap<(usize, usize, String, u32), usize> =
        mine.iter().map(|&i| (key(&all[i]), i)).collect();
    let mut rows_file = UnitsWriter::new(set.create(UNITS_FILE)?)?;
    let mut done = BTreeSet::new();
    let design_of = |site: usize| scenario.site_design(site);
    let (undone, tables) = simulate_units(
        scenario,
        &plan,
        &units,
        &design_of,
        ctx,
        &format!("shard {}", shard.folder()),
        &mut |unit, rows| {
            let index = *index_of
                .get(&key(unit))
                .ok_or_else(|| anyhow!("a site-day that is not this shard's"))?;
            done.insert(index);
            rows_file.add_unit(index, rows)
        },
    )?;
    let units_file = rows_file.finish()?;
    let status = match (undone.interrupted, undone.is_empty()) {
        (true, _) => "interrupted",
        (false, false) => "failed",
        (false, true) => "complete",
    };
    let manifest = Manifest {
        program: format!("bumpyield {}", env!("CARGO_PKG_VERSION")),
        command: job.command.to_string(),
        top: job.top,
        scenario: std::fs::canonicalize(&scenario.file)
            .unwrap_or_else(|_| scenario.file.clone())
            .display()
            .to_string(),
        scenario_file: scenario.file.display().to_string(),
        scenario_sha256: scenario.hash.clone(),
        sumo_inputs_sha256: scenario
            .sumo
            .as_ref()
            .map(|s| serde_json::json!(s.demand.inputs_sha256)),
        seed: scenario.seed,
        shard: shard.index,
        shards: shard.count,
        settings: settings_of(job, ctx, scenario),
        status: status.to_string(),
        errors: undone.errors(),
        units_file,
        units: mine
            .iter()
            .map(|&i| record(scenario, &all[i], i, done.contains(&i)))
            .collect(),
        table_panels: tables.panel_records.clone(),
        sumo_runs: plan
            .sumo_runs
            .iter()
            .map(serde_json::to_value)
            .collect::<Result<_, _>>()?,
        sumo_version: plan.sumo_version.clone(),
        baseline_runs: plan.baseline_runs.clone(),
        timing: timing(started, ctx),
    };
    // A shard that did not finish goes beside the shard's folder, as `K-of-N.partial`: a
    // complete shard from before stays as it was, as any output set does.
    let set = if status == "complete" {
        set
    } else {
        set.into_partial()?
    };
    let written = set.target().to_path_buf();
    set.write(MANIFEST, &serde_json::to_vec_pretty(&manifest)?)?;
    set.commit()?;
    match status {
        "interrupted" => {
            crate::note!(
                "bumpyield: interrupted; what was computed is in {}",
                written.display()
            );
            Ok(Outcome::Interrupted)
        }
        "failed" => Ok(Outcome::CheckFailed(format!(
            "shard {}: {}; see {}",
            shard.folder(),
            undone.said(mine.len()),
            written.join(MANIFEST).display()
        ))),
        _ => {
            crate::output::remove_set(&crate::output::partial_of(&folder));
            say(&format!(
                "shard {}: {} of {} site-days in {}\n",
                shard.folder(),
                mine.len(),
                all.len(),
                folder.display()
            ))?;
            Ok(Outcome::Ok)
        }
    }
}

fn key(unit: &Unit) -> (usize, usize, String, u32) {
    (
        unit.site,
        unit.lane,
        unit.day_type.clone(),
        unit.replication,
    )
}

fn record(scenario: &Scenario, unit: &Unit, index: usize, done: bool) -> UnitRecord {
    let site = &scenario.sites[unit.site];
    UnitRecord {
        index,
        site: site.id.clone(),
        lane: site.lanes[unit.lane].id.clone(),
        day_type: unit.day_type.clone(),
        replication: unit.replication,
        status: if done { "complete" } else { "failed" }.to_string(),
    }
}

/// A shard folder under `DIR/shards` and what its manifest says (None when it has none that
/// reads, and for a `K-of-N.partial` folder: a shard that did not finish).
struct Found {
    folder: String,
    manifest: Option<Manifest>,
}

fn find_shards(dir: &Path) -> Result<Vec<Found>> {
    let shards = dir.join("shards");
    let entries = std::fs::read_dir(&shards)
        .with_context(|| format!("{}: no shards to merge", shards.display()))?;
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry?;
        let folder = entry.file_name().to_string_lossy().into_owned();
        let kind = entry.file_type()?;
        if folder.starts_with('.') {
            continue;
        }
        if kind.is_symlink() {
            bail!(
                "{}: a symbolic link: merge reads no shard through one (move the shard's folder there instead)",
                entry.path().display()
            );
        }
        if !kind.is_dir() {
            continue;
        }
        // Read only as a regular file: a pipe would block the merge.
        let path = entry.path().join(MANIFEST);
        let manifest = std::fs::symlink_metadata(&path)
            .ok()
            .filter(|m| m.is_file() && !folder.ends_with(PARTIAL))
            .and_then(|_| std::fs::read(&path).ok())
            .and_then(|b| serde_json::from_slice::<Manifest>(&b).ok());
        found.push(Found { folder, manifest });
    }
    found.sort_by(|a, b| a.folder.cmp(&b.folder));
    Ok(found)
}

/// What every shard of one run shares.
fn identity(m: &Manifest) -> serde_json::Value {
    serde_json::json!({
        "program": m.program,
        "command": m.command,
        "top": m.top,
        "scenario_sha256": m.scenario_sha256,
        "sumo_inputs_sha256": m.sumo_inputs_sha256,
        "seed": m.seed,
        "shards": m.shards,
        "settings": m.settings,
    })
}

/// Where a shard's identity (`theirs`) differs from the first's (`mine`), a field each, named
/// by its path in the manifest: "`seed` = 2 (not 1)", "`settings.crossings` = ...".
fn differences(
    mine: &serde_json::Value,
    theirs: &serde_json::Value,
    path: &str,
    out: &mut Vec<String>,
) {
    match (mine, theirs) {
        (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
            let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for key in keys {
                let path = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}.{key}")
                };
                let value = |o: &serde_json::Map<String, serde_json::Value>| {
                    o.get(key).cloned().unwrap_or_default()
                };
                differences(&value(a), &value(b), &path, out);
            }
        }
        _ if mine != theirs => out.push(format!("`{path}` = {theirs} (not {mine})")),
        _ => {}
    }
}

/// The shards of one run, complete, one per index; or why not (bad input: shards of another
/// run, exit 2; missing or failed shards: a failed check, exit 1, naming them).
fn checked_shards(
    dir: &Path,
    found: Vec<Found>,
) -> Result<std::result::Result<Vec<Manifest>, String>> {
    let with: Vec<(&str, &Manifest)> = found
        .iter()
        .filter_map(|f| f.manifest.as_ref().map(|m| (f.folder.as_str(), m)))
        .collect();
    let Some(&(first_folder, first)) = with.first() else {
        return Ok(Err(format!(
            "{}: no shard with a manifest: run `bumpyield run SCENARIO --shard K/N --out {}` first",
            dir.join("shards").display(),
            crate::shell::quote(&dir.to_string_lossy())
        )));
    };
    let reference = identity(first);
    let others: Vec<String> = with
        .iter()
        .filter_map(|(folder, m)| {
            let mut differ = Vec::new();
            differences(&reference, &identity(m), "", &mut differ);
            (!differ.is_empty()).then(|| format!("shards/{folder} has {}", differ.join(", ")))
        })
        .collect();
    if !others.is_empty() {
        bail!(
            "{}: shards of another run than shards/{first_folder} (of {}), by their {MANIFEST}: {}; remove them or merge them apart",
            dir.display(),
            first.scenario,
            others.join("; ")
        );
    }
    let n = first.shards;
    let mut by_index: BTreeMap<usize, Manifest> = BTreeMap::new();
    let mut failed = BTreeSet::new();
    for &(folder, m) in &with {
        if folder
            != (Shard {
                index: m.shard,
                count: n,
            })
            .folder()
            || m.shard >= n
        {
            bail!(
                "{}: shards/{folder} holds the manifest of shard {}/{n}",
                dir.display(),
                m.shard
            );
        }
        if m.status != "complete" {
            failed.insert(m.shard);
        }
        by_index.insert(m.shard, m.clone());
    }
    // A folder without a manifest that reads is a shard that did not finish; so is a
    // `K-of-N.partial` with no complete `K-of-N` beside it.
    for f in found.iter().filter(|f| f.manifest.is_none()) {
        let partial = f.folder.strip_suffix(PARTIAL);
        if let Some(k) = partial
            .unwrap_or(&f.folder)
            .strip_suffix(&format!("-of-{n}"))
            .and_then(|k| k.parse::<usize>().ok())
        {
            if partial.is_none() || !by_index.contains_key(&k) {
                failed.insert(k);
            }
        }
    }
    let missing: Vec<usize> = (0..n)
        .filter(|k| !by_index.contains_key(k) && !failed.contains(k))
        .collect();
    if missing.is_empty() && failed.is_empty() {
        return Ok(Ok(by_index.into_values().collect()));
    }
    let list = |ks: &mut dyn Iterator<Item = usize>| {
        ks.map(|k| k.to_string()).collect::<Vec<_>>().join(", ")
    };
    let mut why = Vec::new();
    if !missing.is_empty() {
        why.push(format!(
            "missing {} {} of {n}",
            crate::output::plural(missing.len() as u64, "shard"),
            list(&mut missing.iter().copied())
        ));
    }
    if !failed.is_empty() {
        why.push(format!(
            "failed {} {} of {n}",
            crate::output::plural(failed.len() as u64, "shard"),
            list(&mut failed.iter().copied())
        ));
    }
    Ok(Err(format!(
        "{}: {}; re-run only those: bumpyield run {} --shard K/{n} --out {}",
        dir.display(),
        why.join(", "),
        crate::shell::quote(&first.scenario),
        crate::shell::quote(&dir.to_string_lossy())
    )))
}

pub fn merge(args: &MergeArgs, cancel: &Cancel) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let dir = &args.dir;
    let shards = match checked_shards(dir, find_shards(dir)?)? {
        Ok(shards) => shards,
        Err(why) => return Ok(Outcome::CheckFailed(why)),
    };
    let first = &shards[0];
    let mut scenario = Scenario::load(Path::new(&first.scenario), Some(first.seed))?;
    if first.settings.baseline {
        scenario.with_baseline()?;
    }
    if scenario.hash != first.scenario_sha256 {
        bail!(
            "{}: changed since the shards ran (sha256 {}, theirs {}): run them again",
            first.scenario,
            scenario.hash,
            first.scenario_sha256
        );
    }
    if first.command == "scan" {
        let scan = Scan::of(&scenario, first.top)?;
        return merge_into(
            dir,
            &shards,
            &scan.scanned,
            Some(&scan),
            args.strict,
            started,
            cancel,
        );
    }
    merge_into(dir, &shards, &scenario, None, args.strict, started, cancel)
}

/// The output set of `scenario` (of `scan`'s candidates, for a scan) into `dir`, from `shards`;
/// with warnings under `strict`, into `dir.partial` (as `run --strict`).
fn merge_into(
    dir: &Path,
    shards: &[Manifest],
    scenario: &Scenario,
    scan: Option<&Scan<'_>>,
    strict: bool,
    started: std::time::Instant,
    cancel: &Cancel,
) -> Result<Outcome> {
    let first = &shards[0];
    let all = batch::units(scenario);
    let shard_of = shard::split(scenario, &all, first.shards);
    for m in shards {
        let ran: Vec<usize> = m.units.iter().map(|u| u.index).collect();
        let expected: Vec<usize> = (0..all.len()).filter(|&i| shard_of[i] == m.shard).collect();
        if ran != expected {
            bail!(
                "{}: shard {}/{} ran other site-days than this scenario gives it",
                dir.display(),
                m.shard,
                m.shards
            );
        }
    }
    let set = OutputSet::begin(dir, "merge")?;
    let mut readers = shards
        .iter()
        .map(|m| {
            let path = shard_folder(dir, m).join(UNITS_FILE);
            // Read only as a regular file: a pipe would block the merge, a link lead elsewhere.
            if !std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
                bail!(
                    "{}: missing or not a regular file (a link, a pipe or a device): run shard {} again",
                    path.display(),
                    m.shard
                );
            }
            let file = std::fs::File::open(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            UnitsReader::new(file, path.display().to_string())
        })
        .collect::<Result<Vec<_>>>()?;
    let settings = &first.settings;
    let mut writer = RunWriter::new(scenario, set, settings.crossings)?;
    // A scan ranks its candidates by their speeds too.
    let mut speeds = scan.map(|_| SpeedTally::new(scenario));
    let mut served = Served::default();
    for (i, unit) in all.iter().enumerate() {
        if cancel.is_cancelled() {
            // Dropped, the new set leaves no trace; the merged set from before stays.
            crate::note!("bumpyield: interrupted; the merge wrote nothing");
            return Ok(Outcome::Interrupted);
        }
        let (index, rows) = readers[shard_of[i]].next_unit()?.ok_or_else(|| {
            anyhow!(
                "shard {}/{}: its units file ends before site-day {i}",
                shard_of[i],
                first.shards
            )
        })?;
        if index != i {
            bail!(
                "shard {}/{}: site-day {index} where {i} was expected",
                shard_of[i],
                first.shards
            );
        }
        if let Some((n, fault)) = rows
            .iter()
            .enumerate()
            .find_map(|(n, r)| r.fault(scenario).map(|f| (n, f)))
        {
            bail!(
                "{}: site-day {i}, row {}: {fault}: damaged, or not this scenario's; run shard {} again",
                shard_folder(dir, &shards[shard_of[i]]).join(UNITS_FILE).display(),
                n + 1,
                shard_of[i]
            );
        }
        served.add(&rows);
        if let Some(speeds) = &mut speeds {
            speeds.add_unit(unit, &rows);
        }
        writer.add_unit(unit, &rows)?;
    }
    for (reader, m) in readers.into_iter().zip(shards) {
        reader.finish(&m.units_file)?;
    }
    let (set, mut year) = writer.finish()?;
    let plan = merged_plan(scenario, shards);
    // A scan ranks lanes; what a bump there is worth is `run`'s to say.
    if scan.is_none() {
        year.worth = crate::worth::assess(scenario, &plan.baseline_runs, &mut year.site_years);
    }
    let run_settings = RunSettings {
        balance_tol: settings.balance_tol,
        balance_tol_defaulted: settings.balance_tol_defaulted,
        tables: Default::default(),
        crossings: settings.crossings,
    };
    let timing = serde_json::json!({
        "merge_time_s": started.elapsed().as_secs_f64(),
        "shards": shards.iter().map(|m| serde_json::json!({"shard": m.shard, "timing": m.timing})).collect::<Vec<_>>(),
    });
    let tables = serde_json::to_value(merged_tables(shards, &served))?;
    let runs = plan_runs(scenario, shards);
    // What one run would have said: its tables' counts, the scenario as named, all SUMO runs.
    let adjust = |record: &mut serde_json::Value| {
        record["crossing_tables"] = tables.clone();
        record["file"] = serde_json::json!(first.scenario_file);
        if scenario.sumo.is_some() {
            record["sumo_runs"] = serde_json::json!(runs);
        }
    };
    if let (Some(scan), Some(speeds)) = (scan, &speeds) {
        let made = Made {
            plan: &plan,
            year: &year,
            speeds,
            settings: &run_settings,
            timing,
        };
        let ending = Ending {
            out: dir,
            report: false,
            strict,
        };
        return scan.write(set, &made, &ending, &adjust);
    }
    let warnings = warnings(scenario, &plan, &year.warnings);
    let mut record = summary(scenario, &plan, &year, &run_settings, &warnings, timing);
    adjust(&mut record);
    report::write_year(&set, scenario, &year, &record)?;
    if strict && !warnings.is_empty() {
        return strict_failure(set, &warnings);
    }
    set.commit()?;
    crate::output::remove_set(&crate::output::partial_of(dir));
    say(&crate::report::table::table(scenario, &year))?;
    say(&format!(
        "merged {} shards into {}\n",
        shards.len(),
        dir.display()
    ))?;
    Ok(Outcome::Ok)
}

fn shard_folder(dir: &Path, m: &Manifest) -> PathBuf {
    dir.join("shards").join(
        Shard {
            index: m.shard,
            count: m.shards,
        }
        .folder(),
    )
}

/// The tables' report one run would have made: every shard's panels, each once.
fn merged_tables(shards: &[Manifest], served: &Served) -> TableReport {
    let settings = &shards[0].settings;
    let model = if settings.exact { "exact" } else { "table" };
    let mut seen = BTreeSet::new();
    let records = shards
        .iter()
        .flat_map(|m| &m.table_panels)
        .filter(|r| seen.insert(r.key.clone()))
        .cloned()
        .collect();
    TableReport::of(model, settings.table_tol, records, served)
}

/// What the summary reads of the traffic: SUMO's version (the lane-days are in the rows).
fn merged_plan(scenario: &Scenario, shards: &[Manifest]) -> TrafficPlan {
    let order = run_order(scenario);
    let mut baseline_runs: Vec<_> = shards
        .iter()
        .flat_map(|m| m.baseline_runs.clone())
        .collect();
    baseline_runs.sort_by_key(|r| order(&r.day_type, r.replication));
    TrafficPlan {
        sumo_version: shards.iter().find_map(|m| m.sumo_version.clone()),
        baseline_runs,
        ..TrafficPlan::default()
    }
}

/// Where a SUMO run (day type, replication) comes in an unsharded run: by day type, then
/// replication.
fn run_order(scenario: &Scenario) -> impl Fn(&str, u32) -> (usize, u32) + '_ {
    let order: Vec<&str> = scenario
        .sumo
        .as_ref()
        .map_or_else(Vec::new, |s| s.day_types().collect());
    move |day, replication| {
        (
            order.iter().position(|d| *d == day).unwrap_or(usize::MAX),
            replication,
        )
    }
}

/// Every shard's SUMO runs in the order an unsharded run lists them: by day type, then
/// replication.
fn plan_runs(scenario: &Scenario, shards: &[Manifest]) -> Vec<serde_json::Value> {
    let order = run_order(scenario);
    let mut runs: Vec<&serde_json::Value> = shards.iter().flat_map(|m| &m.sumo_runs).collect();
    let place = |r: &serde_json::Value| {
        let day = r["day_type"].as_str().unwrap_or_default();
        order(day, r["replication"].as_u64().unwrap_or_default() as u32)
    };
    runs.sort_by_key(|r| place(r));
    runs.into_iter().cloned().collect()
}
