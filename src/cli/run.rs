//! `bumpyield run`, `bumpyield compare` and `bumpyield sumo prepare`: the pipeline's stages in
//! order — load, traffic, batch, year, report — for a scenario.

use super::progress::Progress;
use super::{CompareArgs, CompareBy, Outcome, PrepareArgs, RunArgs, ScenarioArgs};
use crate::batch::tables::{TableReport, TableSettings, Tables};
use crate::batch::{self, BatchSettings, CrossingRow, Unit, UnitFailure};
use crate::cancel::Cancel;
use crate::output::{partial_of, remove_set, write_file, OutputSet};
use crate::report::summary::{summary, RunSettings};
use crate::report::{self, CrossingsFormat, RunWriter};
use crate::scenario::{CrossingModel, Scenario};
use crate::traffic::{self, failed_runs_said, FailedRun, TrafficPlan};
use crate::year::{ranked, Candidate, Year, YearAccumulator};
use anyhow::{bail, Result};
use bumpyield_core::HarvesterDesign;
use std::path::{Path, PathBuf};

/// bumpyield-out/<scenario folder or file name><suffix>.
pub(super) fn default_out(scenario: &Path, suffix: &str) -> PathBuf {
    let name = std::fs::canonicalize(scenario)
        .ok()
        .and_then(|p| p.file_stem().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "scenario".into());
    PathBuf::from("bumpyield-out").join(format!("{name}{suffix}"))
}

/// The default balance tolerance of a run is 10 × its solver tolerance, at least this: the
/// balance closes to a few rtol, but to no better than about 1e-8 whatever the rtol (campus-lot
/// at rtol 1e-3 to 1e-12: docs/performance.md, "Energy balance and rtol").
const MIN_DEFAULT_BALANCE_TOL: f64 = 1e-7;

/// Everything the batch needs from the command line.
pub(super) struct Context<'a> {
    pub(super) threads: Option<usize>,
    pub(super) balance_tol: f64,
    pub(super) quiet: bool,
    cancel: &'a Cancel,
    /// Every crossing from the ODE (`--exact` or `crossing_model = "exact"`).
    pub(super) exact: bool,
    pub(super) table_tol: f64,
    pub(super) table_cache: Option<PathBuf>,
    /// Wall time of each stage so far (s), for summary.json's `timing`.
    stages: std::sync::Mutex<std::collections::BTreeMap<&'static str, f64>>,
}

impl<'a> Context<'a> {
    pub(super) fn new(
        args: &ScenarioArgs,
        scenario: &Scenario,
        cancel: &'a Cancel,
    ) -> Result<Self> {
        let balance_tol = match args.balance_tol {
            Some(tol) => tol,
            // Rounded to three digits: 10 × 1e-6 is 1e-5, not 9.999999999999999e-6.
            None => format!("{:.3e}", 10.0 * scenario.options.rtol)
                .parse::<f64>()
                .unwrap_or(MIN_DEFAULT_BALANCE_TOL)
                .max(MIN_DEFAULT_BALANCE_TOL),
        };
        let exact = args.exact || scenario.crossing_model == CrossingModel::Exact;
        if let (Some(dir), false) = (&args.table_cache, exact) {
            crate::output::prepare_folder(dir, "--table-cache")?;
        }
        Ok(Self {
            threads: super::checked_threads(args.threads)?,
            balance_tol: super::checked_balance_tol(balance_tol)?,
            quiet: args.quiet,
            cancel,
            exact,
            table_tol: scenario.table_tol,
            table_cache: args.table_cache.clone(),
            stages: std::sync::Mutex::default(),
        })
    }

    /// Runs `work` as (part of) `stage`, adding its wall time to the stage's.
    fn timed<T>(&self, stage: &'static str, work: impl FnOnce() -> T) -> T {
        let started = std::time::Instant::now();
        let out = work();
        if let Ok(mut stages) = self.stages.lock() {
            *stages.entry(stage).or_default() += started.elapsed().as_secs_f64();
        }
        out
    }
}

/// What a batch left undone: the SUMO runs that failed (of how many), the failed units (one
/// line each) and whether it was interrupted.
#[derive(Default)]
pub(super) struct Undone {
    failed_runs: Vec<FailedRun>,
    sumo_runs: usize,
    failures: Vec<String>,
    checks_failed: usize,
    pub(super) interrupted: bool,
}

impl Undone {
    pub(super) fn is_empty(&self) -> bool {
        self.failed_runs.is_empty() && self.failures.is_empty() && !self.interrupted
    }

    /// Every failure, a line each: the SUMO runs', then the site-days'.
    pub(super) fn errors(&self) -> Vec<String> {
        let runs = self.failed_runs.iter().map(|r| r.error.clone());
        runs.chain(self.failures.iter().cloned()).collect()
    }

    /// What failed, of the `units` site-days: "8 of 8 SUMO runs failed, on ... (first: ...)",
    /// then "2 of 16 site-days failed (first: ...)".
    pub(super) fn said(&self, units: usize) -> String {
        let mut said = Vec::new();
        if !self.failed_runs.is_empty() {
            said.push(failed_runs_said(&self.failed_runs, self.sumo_runs));
        }
        if let Some(first) = self.failures.first() {
            let what = if self.checks_failed == self.failures.len() {
                "failed the energy-balance check"
            } else {
                "failed"
            };
            said.push(format!(
                "{} of {} {what} (first: {first})",
                self.failures.len(),
                crate::output::count(units as u64, "site-day")
            ));
        }
        said.join("; ")
    }
}

/// The crossing tables of a batch (none when every crossing runs the ODE).
fn tables(
    scenario: &Scenario,
    plan: &TrafficPlan,
    units: &[Unit],
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
    ctx: &Context<'_>,
) -> Result<Tables> {
    if ctx.exact {
        return Ok(Tables::none("exact", ctx.table_tol));
    }
    let settings = TableSettings {
        table_tol: ctx.table_tol,
        cache: ctx.table_cache.as_deref(),
        balance_tol: ctx.balance_tol,
        cancel: ctx.cancel,
    };
    ctx.timed("tables", || {
        super::on_threads(ctx.threads, || {
            Tables::build(scenario, plan, units, design_for, &settings)
        })
    })?
}

/// Runs the batch of `scenario` on `plan` with each site's design from `design_for`, handing
/// every unit that ran to `sink` in order; what was left undone, and how the tables served.
pub(super) fn simulate(
    scenario: &Scenario,
    plan: &TrafficPlan,
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
    ctx: &Context<'_>,
    stage: &str,
    sink: &mut (dyn FnMut(&Unit, &[CrossingRow]) -> Result<()> + Send),
) -> Result<(Undone, TableReport)> {
    let units = batch::units(scenario);
    simulate_units(scenario, plan, &units, design_for, ctx, stage, sink)
}

/// As [`simulate`], running only `units` (a shard's); the tables are those of every unit of
/// the scenario, so that each crossing is served as an unsharded run serves it.
pub(super) fn simulate_units(
    scenario: &Scenario,
    plan: &TrafficPlan,
    units: &[Unit],
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
    ctx: &Context<'_>,
    stage: &str,
    sink: &mut (dyn FnMut(&Unit, &[CrossingRow]) -> Result<()> + Send),
) -> Result<(Undone, TableReport)> {
    let tables = match tables(scenario, plan, &batch::units(scenario), design_for, ctx) {
        // Interrupted while building them: no batch (said below).
        Err(_) if ctx.cancel.is_cancelled() => Tables::none("table", ctx.table_tol),
        built => built?,
    };
    let progress = Progress::new(stage, "site-days", units.len(), ctx.quiet, ctx.cancel);
    let settings = BatchSettings {
        balance_tol: ctx.balance_tol,
        cancel: ctx.cancel,
        progress: &|done| progress.set(done),
        tables: &tables,
    };
    let mut undone = Undone {
        failed_runs: plan.failed_runs.clone(),
        sumo_runs: plan.sumo_runs_asked(),
        ..Undone::default()
    };
    if ctx.cancel.is_cancelled() {
        // Interrupted while getting the traffic or building the tables: no batch.
        undone.interrupted = true;
        return Ok((undone, tables.report()));
    }
    let work = || {
        batch::run(
            scenario,
            plan,
            units,
            design_for,
            &settings,
            &mut |unit, outcome| {
                match outcome {
                    Ok(rows) => return sink(unit, &rows),
                    Err(UnitFailure::Interrupted) => undone.interrupted = true,
                    Err(UnitFailure::CheckFailed(m)) => {
                        undone.checks_failed += 1;
                        undone.failures.push(m);
                    }
                    Err(UnitFailure::Failed(m)) => undone.failures.push(m),
                }
                Ok(())
            },
        )
    };
    ctx.timed("crossings", || super::on_threads(ctx.threads, work))??;
    progress.finish();
    undone.interrupted |= ctx.cancel.is_cancelled();
    Ok((undone, tables.report()))
}

/// The traffic of `scenario` (of the SUMO runs `wanted` picks), with a progress bar over the
/// SUMO runs when it has any.
pub(super) fn traffic_of(
    scenario: &Scenario,
    ctx: &Context<'_>,
    cancel: &Cancel,
    wanted: &(dyn Fn(&str, u32) -> bool + Sync),
) -> Result<TrafficPlan> {
    let runs = scenario.sumo.as_ref().map_or(0, |setup| {
        setup
            .day_types()
            .flat_map(|d| (0..setup.replications).map(move |r| (d, r)))
            .filter(|(d, r)| wanted(d, *r))
            .count()
    });
    let progress = Progress::new("SUMO", "SUMO runs", runs, ctx.quiet || runs == 0, cancel);
    let plan = ctx.timed("traffic", || {
        traffic::materialize_runs(scenario, cancel, wanted, &|done| progress.set(done))
    })?;
    progress.finish();
    Ok(plan)
}

/// summary.json's `timing`: the whole run's wall time, the threads, and the wall time of the
/// stages that ran: `traffic` (SUMO's runs), `tables` (building the crossing tables),
/// `crossings` (the batch); the rest is loading and the outputs.
pub(super) fn timing(started: std::time::Instant, ctx: &Context<'_>) -> serde_json::Value {
    let stages = ctx.stages.lock().map(|s| s.clone()).unwrap_or_default();
    serde_json::json!({
        "run_time_s": started.elapsed().as_secs_f64(),
        "threads": ctx.threads.unwrap_or_else(rayon::current_num_threads),
        "stages_s": stages,
    })
}

pub fn run(run_args: &RunArgs, cancel: &Cancel) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let args = &run_args.common;
    let mut scenario = load_with_sites(&args.scenario, args.seed)?;
    if run_args.with_baseline {
        scenario.with_baseline()?;
    }
    let ctx = Context::new(args, &scenario, cancel)?;
    if let Some(shard) = &run_args.shard {
        let job = super::shard::ShardJob {
            common: args,
            crossings: run_args.crossings,
            report: run_args.report,
            shard,
            shards: run_args.shards,
            command: "run",
            top: None,
        };
        return super::shard::run_shard(&job, &scenario, &ctx, cancel);
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.scenario, ""));
    let set = OutputSet::begin(&out, "--out")?;
    let plan = traffic_of(&scenario, &ctx, cancel, &|_, _| true)?;
    let design_of = |site: usize| scenario.site_design(site);
    let mut writer = RunWriter::new(&scenario, set, run_args.crossings)?;
    let (undone, table_report) = simulate(
        &scenario,
        &plan,
        &design_of,
        &ctx,
        "batch",
        &mut |unit, rows| writer.add_unit(unit, rows),
    )?;
    let (set, mut year) = writer.finish()?;
    if !undone.is_empty() {
        return keep_partial(
            set,
            &undone,
            batch::units(&scenario).len(),
            run_args.crossings,
        );
    }
    year.worth = crate::worth::assess(&scenario, &plan.baseline_runs, &mut year.site_years);
    let warnings = warnings(&scenario, &plan, &year.warnings);
    let settings = RunSettings {
        balance_tol: ctx.balance_tol,
        balance_tol_defaulted: args.balance_tol.is_none(),
        tables: table_report,
        crossings: run_args.crossings,
    };
    let timing = timing(started, &ctx);
    let record = summary(&scenario, &plan, &year, &settings, &warnings, timing);
    report::write_year(&set, &scenario, &year, &record)?;
    if run_args.report {
        let ranking = if scenario.designs.len() > 1 {
            match rank_designs(&scenario, &plan, &ctx, Some(&year))? {
                Ok((ranking, _)) => ranking,
                Err(undone) => {
                    return keep_partial(
                        set,
                        &undone,
                        batch::units(&scenario).len(),
                        run_args.crossings,
                    )
                }
            }
        } else {
            Vec::new()
        };
        let page = crate::report::html::render(&scenario, &year, &ranking)?;
        set.write("report.html", page.as_bytes())?;
    }
    if args.strict && !warnings.is_empty() {
        return strict_failure(set, &warnings);
    }
    set.commit()?;
    remove_set(&partial_of(&out));
    say(&crate::report::table::table(&scenario, &year))?;
    say(&crate::report::table::worth(&year))?;
    say(&format!("outputs in {}\n", out.display()))?;
    Ok(Outcome::Ok)
}

/// The scenario at `path` for a command that runs its sites: one without a `[[site]]` (which
/// loads when it has a `[scan]`: its candidates are a scan's sites) is refused.
pub(super) fn load_with_sites(path: &Path, seed: Option<u64>) -> Result<Scenario> {
    let scenario = Scenario::load(path, seed)?;
    if scenario.sites.is_empty() {
        bail!(
            "{}: key `site`: expected at least one [[site]] (only `bumpyield scan` takes a scenario without one)",
            scenario.file.display()
        );
    }
    Ok(scenario)
}

/// Standard output, an error (not a panic) when it is closed or full.
pub fn say(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}"))
}

/// A run that did not finish: what it computed (its crossings in the file of `crossings`) goes
/// to `DIR.partial` with errors.txt; the previous complete set in `DIR` stays as it was.
fn keep_partial(
    set: OutputSet,
    undone: &Undone,
    units: usize,
    crossings: CrossingsFormat,
) -> Result<Outcome> {
    let partial = match commit_undone(set, undone)? {
        Ok(partial) => partial,
        Err(interrupted) => return Ok(interrupted),
    };
    let kept = match crossings.file() {
        Some(file) => format!(
            "the crossings of the others are in {}, the errors in",
            partial.join(file).display()
        ),
        None => "the errors are in".to_string(),
    };
    Ok(Outcome::CheckFailed(format!(
        "{}; {kept} {}",
        undone.said(units),
        partial.join("errors.txt").display()
    )))
}

/// The warnings of a command, as `run` gathers them: the scenario's, a SUMO other than the one
/// tested (from `plan`), then those its traffic earned (`year`: a lane without vehicles,
/// traffic past midnight, crossings counted but not simulated, speeds beyond the validated
/// range), each said on standard error.
pub(super) fn warnings(scenario: &Scenario, plan: &TrafficPlan, year: &[String]) -> Vec<String> {
    let mut warnings = scenario.warnings.clone();
    warnings.extend(crate::traffic::sumo::version_warning(
        plan.sumo_version.as_deref(),
    ));
    warnings.extend(year.iter().cloned());
    for w in &warnings {
        crate::note!("bumpyield: warning: {w}");
    }
    warnings
}

/// What `--strict` says of a command with `warnings` (not empty), and where its outputs are.
pub(super) fn strict_refusal(warnings: &[String], outputs: &str) -> Outcome {
    Outcome::CheckFailed(format!(
        "--strict: {}, the first: {}; {outputs}",
        crate::output::count(warnings.len() as u64, "warning"),
        warnings[0]
    ))
}

/// A run with warnings under `--strict` fails: its outputs go beside the previous set (which
/// stays as it was), as `DIR.partial` with the warnings in errors.txt.
pub(super) fn strict_failure(set: OutputSet, warnings: &[String]) -> Result<Outcome> {
    let partial = commit_partial(set, &warnings.join("\n"))?;
    let outputs = format!("the outputs are in {}", partial.display());
    Ok(strict_refusal(warnings, &outputs))
}

/// Swaps `set` in as `DIR.partial` with what `undone` left in errors.txt (a line per failure,
/// then `interrupted` if it was): that folder, or [`Outcome::Interrupted`] (said) when the run
/// was interrupted.
pub(super) fn commit_undone(
    set: OutputSet,
    undone: &Undone,
) -> Result<std::result::Result<PathBuf, Outcome>> {
    let mut lines = undone.errors();
    if undone.interrupted {
        lines.push("interrupted".into());
    }
    let partial = commit_partial(set, &lines.join("\n"))?;
    if undone.interrupted {
        crate::note!(
            "bumpyield: interrupted; what was computed is in {}",
            partial.display()
        );
        return Ok(Err(Outcome::Interrupted));
    }
    Ok(Ok(partial))
}

/// Swaps `set` in as `DIR.partial` with `errors` in errors.txt; returns that folder.
fn commit_partial(set: OutputSet, errors: &str) -> Result<PathBuf> {
    let set = set.into_partial()?;
    let partial = set.target().to_path_buf();
    set.write("errors.txt", format!("{errors}\n").as_bytes())?;
    set.commit()?;
    Ok(partial)
}

/// The year of every site with the design `design_for` gives it, or what was left undone.
fn year_of(
    scenario: &Scenario,
    plan: &TrafficPlan,
    design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync),
    ctx: &Context<'_>,
    stage: &str,
) -> Result<std::result::Result<Year, Undone>> {
    let mut year = YearAccumulator::new(scenario);
    let (undone, _) = simulate(scenario, plan, design_for, ctx, stage, &mut |unit, rows| {
        year.add_unit(unit, rows);
        Ok(())
    })?;
    Ok(if undone.is_empty() {
        Ok(year.finish())
    } else {
        Err(undone)
    })
}

/// The designs ranked, and the warnings their years earned.
type RankedDesigns = (Vec<Candidate>, Vec<String>);

/// Every design of the scenario on all its sites with the same traffic, by yearly energy, and
/// the warnings their years earned ([`designs_warnings`]). The year a run already made (`made`,
/// every site on its own design) stands for the design all its sites share, if they share one;
/// only the other designs run.
fn rank_designs(
    scenario: &Scenario,
    plan: &TrafficPlan,
    ctx: &Context<'_>,
    made: Option<&Year>,
) -> Result<std::result::Result<RankedDesigns, Undone>> {
    let shared = scenario.sites[0].design.as_str();
    let made = made.filter(|_| scenario.sites.iter().all(|s| s.design == shared));
    let mut candidates = Vec::new();
    let mut warnings = Vec::new();
    for (name, design) in &scenario.designs {
        if let (Some(year), true) = (made, name == shared) {
            candidates.push(year.as_candidate(name));
            warnings.push((name.as_str(), year.warnings.clone()));
            continue;
        }
        let design_of = |_: usize| design.clone();
        match year_of(scenario, plan, &design_of, ctx, &format!("design {name}"))? {
            Ok(year) => {
                candidates.push(year.as_candidate(name));
                warnings.push((name.as_str(), year.warnings));
            }
            Err(undone) => return Ok(Err(undone)),
        }
    }
    Ok(Ok((ranked(candidates), designs_warnings(&warnings))))
}

/// The warnings of the years of several designs on the same traffic: one that every design's
/// year has once, as `run` says it; any other with the design whose year has it.
fn designs_warnings(by_design: &[(&str, Vec<String>)]) -> Vec<String> {
    let everyone = |w: &String| by_design.iter().all(|(_, ws)| ws.contains(w));
    let mut out: Vec<String> = by_design.first().map_or(Vec::new(), |(_, ws)| {
        ws.iter().filter(|w| everyone(w)).cloned().collect()
    });
    for (design, ws) in by_design {
        let own = ws.iter().filter(|w| !everyone(w));
        out.extend(own.map(|w| format!("design `{design}`: {w}")));
    }
    out
}

pub fn compare(args: &CompareArgs, cancel: &Cancel) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let run = &args.run;
    let scenario = load_with_sites(&run.scenario, run.seed)?;
    let ctx = Context::new(run, &scenario, cancel)?;
    let (what, file, page) = match args.by {
        CompareBy::Site => ("site", "compare-sites.csv", "compare-sites.html"),
        CompareBy::Design => ("design", "compare-designs.csv", "compare-designs.html"),
    };
    let out = run
        .out
        .clone()
        .unwrap_or_else(|| default_out(&run.scenario, "-compare"));
    crate::output::prepare_folder(&out, "--out")?;
    crate::output::check_file_target(&out.join(file), "--out")?;
    if args.report {
        crate::output::check_file_target(&out.join(page), "--out")?;
    }
    let plan = traffic_of(&scenario, &ctx, cancel, &|_, _| true)?;
    let ranking = match args.by {
        CompareBy::Site => {
            let design_of = |site: usize| scenario.site_design(site);
            year_of(&scenario, &plan, &design_of, &ctx, "sites")?.map(|year| {
                let sites = year.site_years.iter().map(site_candidate).collect();
                (ranked(sites), year.warnings)
            })
        }
        CompareBy::Design => rank_designs(&scenario, &plan, &ctx, None)?,
    };
    let (ranking, year_warnings) = match ranking {
        Ok(ranked) => ranked,
        Err(undone) if undone.interrupted => {
            crate::note!("bumpyield: interrupted");
            return Ok(Outcome::Interrupted);
        }
        Err(undone) => {
            return Ok(Outcome::CheckFailed(format!(
                "compare: {}",
                undone.said(batch::units(&scenario).len())
            )))
        }
    };
    let warnings = warnings(&scenario, &plan, &year_warnings);
    if run.strict && !warnings.is_empty() {
        return Ok(strict_refusal(&warnings, "nothing written"));
    }
    let path = out.join(file);
    write_file(
        &path,
        &crate::report::csv::ranking(what, &ranking)?,
        "--out",
    )?;
    let mut written = vec![path];
    if args.report {
        let html = crate::report::html::render_compare(&scenario, what, &ranking, &warnings)?;
        write_file(&out.join(page), html.as_bytes(), "--out")?;
        written.push(out.join(page));
    }
    if args.json {
        let summary = compare_summary(&scenario, what, &ranking, &warnings, &written);
        say(&(crate::output::json_text(&summary)? + "\n"))?;
    } else {
        say(&crate::report::table::ranking(&scenario, what, &ranking))?;
    }
    for path in &written {
        crate::note!("{}", path.display());
    }
    crate::note!("compare: {:.1} s", started.elapsed().as_secs_f64());
    Ok(Outcome::Ok)
}

/// `compare --json`: the ranking, the warnings (as summary.json's) and the files written, as
/// one JSON object.
fn compare_summary(
    scenario: &Scenario,
    what: &str,
    ranking: &[Candidate],
    warnings: &[String],
    written: &[PathBuf],
) -> serde_json::Value {
    let rows: Vec<serde_json::Value> = ranking
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut row = serde_json::json!({
                "rank": i + 1,
                what: c.name,
                "yearly_kwh_mean": c.yearly_kwh,
                "vehicles_per_year": c.vehicles_per_year,
                "share_over_comfort": c.share_over_comfort,
            });
            // Left out with one replication, as in summary.json.
            if let (Some(p50), Some(p90)) = (c.yearly_kwh_p50, c.yearly_kwh_p90) {
                row["yearly_kwh_p50"] = serde_json::json!(p50);
                row["yearly_kwh_p90"] = serde_json::json!(p90);
            }
            row
        })
        .collect();
    serde_json::json!({
        "schema_version": crate::report::summary::SCHEMA_VERSION,
        "scenario": scenario.name,
        "scenario_sha256": scenario.hash,
        "program": format!("bumpyield {}", env!("CARGO_PKG_VERSION")),
        "by": what,
        "replications": scenario.replications,
        "comfort": scenario.comfort,
        "ranking": rows,
        "warnings": warnings,
        "files": written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    })
}

fn site_candidate(y: &crate::year::SiteYear) -> Candidate {
    Candidate {
        name: y.site.clone(),
        yearly_kwh: y.yearly_kwh_mean,
        share_over_comfort: y.share_over_comfort,
        vehicles_per_year: y.vehicles_per_year,
        yearly_kwh_p50: y.yearly_kwh_p50,
        yearly_kwh_p90: y.yearly_kwh_p90,
    }
}

pub fn sumo_prepare(args: &PrepareArgs) -> Result<Outcome> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.scenario, "-sumo"));
    let scenario = load_with_sites(&args.scenario, args.seed)?;
    let setup = scenario.sumo.as_ref().ok_or_else(|| {
        anyhow::anyhow!("{}: no [sumo] table to prepare", scenario.file.display())
    })?;
    crate::output::prepare_folder(&out, "--out")?;
    let prepared = crate::traffic::sumo::prepare_files(setup, &out)?;
    if args.json {
        say(&(serde_json::to_string_pretty(&prepared)? + "\n"))?;
        return Ok(Outcome::Ok);
    }
    use std::fmt::Write;
    let mut text = String::new();
    let _ = writeln!(text, "network:   {}", prepared.net.display());
    let _ = writeln!(text, "detectors: {}", prepared.detectors.display());
    // Command lines to paste: every word quoted for bash.
    use crate::shell::{command_line, quote};
    let _ = writeln!(
        text,
        "SUMO as `run` starts it, per day type, to run in {} (add --remote-port PORT --num-clients N for [sumo] join):",
        quote(&out.to_string_lossy())
    );
    for (day_type, sumo_args) in &prepared.sumo_args {
        let sumo = std::iter::once("sumo").chain(sumo_args.iter().map(String::as_str));
        let _ = writeln!(text, "  {day_type}: {}", command_line(sumo));
    }
    let _ = writeln!(text, "or with its configuration, to look at it:");
    for (day_type, config) in &prepared.configs {
        let _ = writeln!(
            text,
            "  {day_type}: sumo-gui -c {}",
            quote(&config.to_string_lossy())
        );
    }
    say(&text)?;
    Ok(Outcome::Ok)
}
