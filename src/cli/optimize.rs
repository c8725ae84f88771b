//! `bumpyield optimize`: one site's design keys searched for the best yearly energy on that
//! site's own traffic (src/optimize), written as an output set (optimize.csv, optimize.json)
//! and said on the terminal: the optimum against the start design and the sensitivity.

use super::run::{default_out, say, strict_refusal, warnings, Context};
use super::{ObjectiveArg, OptimizeArgs, Outcome};
use crate::cancel::Cancel;
use crate::optimize::site::{CrossingSettings, SiteEvaluator, SiteFigures};
use crate::optimize::{
    in_ranges, parse_vary, percent, Evaluation, Limits, NpvTerms, Objective, Search, SearchOutcome,
    Vary, MAX_NELDER_MEAD_KEYS, SENSITIVITY_STEP,
};
use crate::output::{num, partial_of, remove_set, OutputSet};
use crate::scenario::{CrossingModel, Scenario};
use anyhow::{anyhow, bail, Result};
use serde_json::{json, Value};
use std::fmt::Write as _;

/// Most evaluations one search may make (about three hours at a second each).
const MAX_EVALUATIONS: usize = 10_000;

/// Everything the command checked before any traffic is made.
struct Request {
    scenario: Scenario,
    site: usize,
    varied: Vec<Vary>,
    objective: Objective,
}

pub fn optimize(args: &OptimizeArgs, cancel: &Cancel) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let common = &args.common;
    let request = check(args)?;
    let scenario = &request.scenario;
    let ctx = Context::new(common, scenario, cancel)?;
    let out = common
        .out
        .clone()
        .unwrap_or_else(|| default_out(&common.scenario, "-optimize"));
    let set = OutputSet::begin(&out, "--out")?;
    let plan = crate::traffic::materialize(scenario, cancel)?;
    if cancel.is_cancelled() {
        crate::note!("bumpyield: interrupted while making the traffic; nothing written");
        return Ok(Outcome::Interrupted);
    }
    if !plan.failed_runs.is_empty() {
        return Ok(Outcome::CheckFailed(format!(
            "{}: the search needs all of the site's traffic",
            crate::traffic::failed_runs_said(&plan.failed_runs, plan.sumo_runs_asked())
        )));
    }
    let crossings = CrossingSettings {
        exact: ctx.exact,
        table_tol: ctx.table_tol,
        table_cache: ctx.table_cache.clone(),
        balance_tol: ctx.balance_tol,
    };
    let evaluator = SiteEvaluator::new(scenario, &plan, request.site, crossings, cancel);
    let quiet = ctx.quiet;
    let varied = &request.varied;
    let progress = move |n: usize, e: &Evaluation| {
        if !quiet {
            crate::note!("evaluation {n}: {}", evaluation_line(varied, e));
        }
    };
    let search = || -> Result<Searched> {
        let mut search = Search::new(
            &evaluator,
            varied,
            scenario.site_design(request.site),
            request.objective,
            args.max_evaluations,
            &progress,
        );
        let start = match search.start()? {
            Ok(figures) => figures,
            Err(_) if cancel.is_cancelled() => return Ok(Searched::Interrupted),
            Err(message) => return Ok(Searched::StartFailed(message)),
        };
        let warnings = warnings(scenario, &plan, &start.warnings);
        if common.strict && !warnings.is_empty() {
            return Ok(Searched::Strict(warnings));
        }
        let limits = Limits {
            max_comfort_share: args.max_comfort_share.unwrap_or(start.comfort_share),
            max_bottoming_share: args.max_bottoming_share.unwrap_or(start.bottoming_share),
        };
        let outcome = search.run(limits, scenario.seed)?;
        Ok(Searched::Done(Box::new((start, limits, outcome))))
    };
    let (start, limits, outcome) = match super::on_threads(ctx.threads, search)?? {
        Searched::Done(done) => *done,
        Searched::Interrupted => {
            crate::note!(
                "bumpyield: interrupted before the first evaluation ended; nothing written, the previous outputs are as they were"
            );
            return Ok(Outcome::Interrupted);
        }
        Searched::StartFailed(message) => {
            return Ok(Outcome::CheckFailed(format!(
                "the site's own design failed on its traffic: {message}"
            )))
        }
        Searched::Strict(warnings) => return Ok(strict_refusal(&warnings, "nothing written")),
    };
    let written = Written {
        request: &request,
        args,
        start: &start,
        limits,
        outcome: &outcome,
    };
    if outcome.interrupted {
        // What was evaluated goes to DIR.partial, as an interrupted run's does; DIR stays.
        let set = set.into_partial()?;
        let partial = set.target().to_path_buf();
        written.write(&set)?;
        set.commit()?;
        crate::note!(
            "bumpyield: interrupted after {}; what was evaluated is in {}",
            crate::output::count(outcome.evaluations.len() as u64, "evaluation"),
            partial.display()
        );
        return Ok(Outcome::Interrupted);
    }
    written.write(&set)?;
    set.commit()?;
    remove_set(&partial_of(&out));
    say(&written.terminal())?;
    say(&format!("outputs in {}\n", out.display()))?;
    crate::note!(
        "{} evaluations in {:.1} s",
        outcome.evaluations.len(),
        started.elapsed().as_secs_f64()
    );
    if outcome.optimum.is_none() {
        let defaulted = args.max_comfort_share.is_none() || args.max_bottoming_share.is_none();
        return Ok(Outcome::CheckFailed(format!(
            "of the {} designs evaluated, none inside the ranges keeps the limits ({}{}); see {}",
            outcome.search_evaluations,
            limits_text(&limits, &request.scenario),
            if defaulted {
                "; a limit not given is the start design's share: --max-comfort-share and --max-bottoming-share set them"
            } else {
                ""
            },
            out.join("optimize.csv").display()
        )));
    }
    Ok(Outcome::Ok)
}

/// How the search inside the thread pool ended.
enum Searched {
    Done(Box<(SiteFigures, Limits, SearchOutcome)>),
    Interrupted,
    StartFailed(String),
    Strict(Vec<String>),
}

/// The command line checked against the scenario: site, objective, ranges, limits.
fn check(args: &OptimizeArgs) -> Result<Request> {
    let common = &args.common;
    let scenario = super::run::load_with_sites(&common.scenario, common.seed)?;
    let site = scenario
        .sites
        .iter()
        .position(|s| s.id == args.site)
        .ok_or_else(|| {
            let ids: Vec<&str> = scenario.sites.iter().map(|s| s.id.as_str()).collect();
            anyhow!(
                "--site {}: no such site in {}: expected one of {}",
                args.site,
                scenario.file.display(),
                ids.join(", ")
            )
        })?;
    let objective = match args.objective {
        ObjectiveArg::Kwh => Objective::YearlyKwh,
        ObjectiveArg::Npv => match &scenario.economics {
            Some(e) => Objective::Npv(NpvTerms::of(e, scenario.sites[site].lanes.len())),
            None => bail!(
                "--objective npv: {} has no [economics] table (electricity price, capital cost, lifetime), which a net present value needs: use --objective kwh",
                scenario.file.display()
            ),
        },
    };
    let design = scenario.site_design(site);
    let mut varied: Vec<Vary> = Vec::new();
    for text in &args.vary {
        let v = parse_vary(text, &design)?;
        if varied.iter().any(|o| o.key == v.key) {
            bail!("--vary {}: the key is given twice", v.key);
        }
        varied.push(v);
    }
    for (flag, share) in [
        ("--max-comfort-share", args.max_comfort_share),
        ("--max-bottoming-share", args.max_bottoming_share),
    ] {
        if let Some(x) = share.filter(|x| !(0.0..=1.0).contains(x)) {
            bail!("{flag} {x}: expected a share from 0 to 1");
        }
    }
    // Nelder–Mead's first simplex is the start point and one point per key.
    let least = if varied.len() <= MAX_NELDER_MEAD_KEYS {
        varied.len() + 2
    } else {
        2
    };
    if !(least..=MAX_EVALUATIONS).contains(&args.max_evaluations) {
        bail!(
            "--max-evaluations {}: expected {least} to {MAX_EVALUATIONS} (the start design and the first simplex of {} need {least})",
            args.max_evaluations,
            crate::output::count(varied.len() as u64, "key")
        );
    }
    Ok(Request {
        scenario,
        site,
        varied,
        objective,
    })
}

/// "r_o=40.2 i_g=0.00016: 14.1 kWh/year" and what kept it from being feasible.
fn evaluation_line(varied: &[Vary], e: &Evaluation) -> String {
    let values: Vec<String> = varied
        .iter()
        .zip(&e.values)
        .map(|(v, x)| format!("{}={}", v.key, num(*x)))
        .collect();
    let result = match e.objective {
        Some(objective) => format!("{objective:.4}"),
        None => "-".into(),
    };
    let mut line = format!("{} ({}): {result}", values.join(" "), e.stage.name());
    if !e.note.is_empty() {
        line.push_str(&format!(" ({})", e.note));
    }
    line
}

fn limits_text(limits: &Limits, scenario: &Scenario) -> String {
    format!(
        "comfort share over {} at most {}, bottoming share at most {}",
        scenario.comfort.threshold_label(),
        percent(limits.max_comfort_share),
        percent(limits.max_bottoming_share)
    )
}

/// What the command writes and says.
struct Written<'a> {
    request: &'a Request,
    args: &'a OptimizeArgs,
    start: &'a SiteFigures,
    limits: Limits,
    outcome: &'a SearchOutcome,
}

impl Written<'_> {
    /// optimize.csv and optimize.json into `set`.
    fn write(&self, set: &OutputSet) -> Result<()> {
        set.write("optimize.csv", &self.csv()?)?;
        set.write(
            "optimize.json",
            (serde_json::to_string_pretty(&self.json())? + "\n").as_bytes(),
        )
    }

    /// optimize.csv: one row per evaluation, in the order made.
    fn csv(&self) -> Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["evaluation".to_string(), "stage".to_string()];
        header.extend(self.request.varied.iter().map(|v| v.key.clone()));
        header.extend(
            [
                "yearly_kwh",
                "comfort_share",
                "bottoming_share",
                "feasible",
                "note",
            ]
            .map(String::from),
        );
        w.write_record(&header)?;
        for (i, e) in self.outcome.evaluations.iter().enumerate() {
            let mut row = vec![(i + 1).to_string(), e.stage.name().to_string()];
            row.extend(e.values.iter().map(|x| num(*x)));
            match &e.figures {
                Some(f) => row.extend([
                    num(f.yearly_kwh),
                    num(f.comfort_share),
                    num(f.bottoming_share),
                ]),
                None => row.extend([String::new(), String::new(), String::new()]),
            }
            row.push(e.feasible.to_string());
            row.push(e.note.clone());
            w.write_record(&row)?;
        }
        w.into_inner()
            .map_err(|e| anyhow!("cannot write optimize.csv: {e}"))
    }

    fn keys(&self, values: &[f64]) -> Value {
        let mut table = serde_json::Map::new();
        for (v, x) in self.request.varied.iter().zip(values) {
            table.insert(v.key.clone(), json!(x));
        }
        Value::Object(table)
    }

    /// optimize.json: the optimum, its value against the start's, the search, the sensitivity.
    fn json(&self) -> Value {
        let request = self.request;
        let scenario = &request.scenario;
        let o = self.outcome;
        let start = &o.evaluations[0];
        let optimum = o.optimum.map(|i| &o.evaluations[i]);
        let figures = |f: Option<&SiteFigures>| {
            f.map(|f| {
                json!({
                    "yearly_kwh": f.yearly_kwh,
                    "comfort_share": f.comfort_share,
                    "bottoming_share": f.bottoming_share,
                })
            })
        };
        let (from_table, from_ode) = o
            .evaluations
            .iter()
            .filter_map(|e| e.figures.as_ref())
            .fold((0, 0), |(t, d), f| {
                (t + f.crossings_from_table, d + f.crossings_from_ode)
            });
        json!({
            "scenario": scenario.name,
            "scenario_file": scenario.file.display().to_string(),
            "scenario_sha256": scenario.hash,
            "site": scenario.sites[request.site].id,
            "objective": request.objective.name(),
            "method": o.method,
            "vary": request.varied.iter().map(|v| json!({
                "key": v.key, "lo": v.lo, "hi": v.hi, "scale": v.scale(),
            })).collect::<Vec<_>>(),
            "limits": {
                "comfort": scenario.comfort,
                "max_comfort_share": self.limits.max_comfort_share,
                "max_comfort_share_from": from(self.args.max_comfort_share, "--max-comfort-share"),
                "max_bottoming_share": self.limits.max_bottoming_share,
                "max_bottoming_share_from": from(self.args.max_bottoming_share, "--max-bottoming-share"),
            },
            "start": self.keys(&start.values),
            "start_value": start.objective,
            "start_feasible": start.feasible,
            "start_in_range": in_ranges(&request.varied, &start.values),
            "start_figures": figures(Some(self.start)),
            "optimum": optimum.map(|e| self.keys(&e.values)),
            "objective_value": optimum.and_then(|e| e.objective),
            "optimum_figures": figures(optimum.and_then(|e| e.figures.as_ref())),
            "evaluations": o.search_evaluations,
            "sensitivity_evaluations": o.evaluations.len() - o.search_evaluations,
            "max_evaluations": self.args.max_evaluations,
            "stopped": stopped(o),
            "vehicles_per_year": self.start.vehicles_per_year,
            "seed": scenario.seed,
            "crossing_model": self.crossing_model(),
            "crossings_from_table": from_table,
            "crossings_from_ode": from_ode,
            "sensitivity": self.sensitivity_json(),
        })
    }

    /// As `run` names it: `exact` with `--exact` or the scenario's `crossing_model = "exact"`.
    fn crossing_model(&self) -> &'static str {
        let scenario = &self.request.scenario;
        if self.args.common.exact || scenario.crossing_model == CrossingModel::Exact {
            "exact"
        } else {
            "table"
        }
    }

    fn sensitivity_json(&self) -> Vec<Value> {
        let o = self.outcome;
        let Some(at) = o.optimum else {
            return Vec::new();
        };
        let best = o.evaluations[at].objective.unwrap_or(0.0);
        let side = |i: usize, k: Option<usize>| {
            let Some(k) = k else {
                return Value::Null;
            };
            let e = &o.evaluations[k];
            match e.objective {
                Some(objective) => json!({
                    "value": e.values[i],
                    "objective": objective,
                    "change": change(objective, best),
                    "feasible": e.feasible,
                }),
                None => json!({ "value": e.values[i], "feasible": false, "note": e.note }),
            }
        };
        self.request
            .varied
            .iter()
            .zip(&o.sensitivity)
            .enumerate()
            .map(|(i, (v, [minus, plus]))| {
                json!({
                    "key": v.key,
                    "value": o.evaluations[at].values[i],
                    "minus_10_percent": side(i, *minus),
                    "plus_10_percent": side(i, *plus),
                })
            })
            .collect()
    }

    /// The optimum against the start design, and the sensitivity, as a table.
    fn terminal(&self) -> String {
        let request = self.request;
        let scenario = &request.scenario;
        let site = &scenario.sites[request.site];
        let o = self.outcome;
        let label = request.objective.label();
        let mut t = String::new();
        let _ = writeln!(
            t,
            "site `{}` ({}), {:.0} vehicles/year, its own design as the start; objective {label}",
            site.id, site.name, self.start.vehicles_per_year
        );
        let _ = writeln!(
            t,
            "{} over {}: {} (the start included), {} for the sensitivity; {}",
            o.method,
            crate::output::count(request.varied.len() as u64, "key"),
            crate::output::count(o.search_evaluations as u64, "evaluation"),
            o.evaluations.len() - o.search_evaluations,
            match stopped(o) {
                "converged" => "the search converged",
                _ => "stopped at --max-evaluations",
            }
        );
        let _ = writeln!(t, "limits: {}", limits_text(&self.limits, scenario));
        let start = &o.evaluations[0];
        let optimum = o.optimum.map(|i| &o.evaluations[i]);
        let _ = writeln!(
            t,
            "\n{:<12} {:<22} {:>12} {:>12}",
            "key", "range", "start", "optimum"
        );
        for (i, v) in request.varied.iter().enumerate() {
            let range = format!("{}..{} ({})", num(v.lo), num(v.hi), v.scale());
            let best = optimum.map_or("-".into(), |e| num(e.values[i]));
            let _ = writeln!(
                t,
                "{:<12} {range:<22} {:>12} {best:>12}",
                v.key,
                num(start.values[i])
            );
        }
        let figures = optimum.and_then(|e| e.figures.as_ref());
        let _ = writeln!(t, "\n{:<22} {:>12} {:>12}", "", "start", "optimum");
        let gain = match (start.objective, optimum.and_then(|e| e.objective)) {
            (Some(s), Some(b)) if s != 0.0 => format!("  ({:+.2} %)", 100.0 * change(b, s)),
            _ => String::new(),
        };
        let row = |name: &str, a: String, b: Option<String>| {
            format!("{name:<22} {a:>12} {:>12}", b.unwrap_or_else(|| "-".into()))
        };
        let _ = writeln!(
            t,
            "{}{gain}",
            row(
                label,
                four_digits(self.start.yearly_kwh),
                figures.map(|f| four_digits(f.yearly_kwh))
            )
        );
        let over = format!("> {}", scenario.comfort.threshold_label());
        let _ = writeln!(
            t,
            "{}",
            row(
                &over,
                percent(self.start.comfort_share),
                figures.map(|f| percent(f.comfort_share))
            )
        );
        let _ = writeln!(
            t,
            "{}",
            row(
                "bottomed out",
                percent(self.start.bottoming_share),
                figures.map(|f| percent(f.bottoming_share))
            )
        );
        if o.optimum == Some(0) {
            let _ = writeln!(t, "no design the search found does better than the start");
        }
        if !in_ranges(&request.varied, &start.values) {
            let _ = writeln!(
                t,
                "the start design is outside the ranges searched: shown beside the optimum, never as it"
            );
        }
        self.sensitivity_table(&mut t);
        t
    }

    fn sensitivity_table(&self, t: &mut String) {
        let o = self.outcome;
        let Some(at) = o.optimum else {
            return;
        };
        let best = o.evaluations[at].objective.unwrap_or(0.0);
        let _ = writeln!(
            t,
            "\nsensitivity at the optimum, one key at a time (±{:.0} %, inside the ranges):",
            100.0 * SENSITIVITY_STEP
        );
        let label = self.request.objective.label();
        let _ = writeln!(
            t,
            "{:<12} {:>12} {:>12} {:>10} {:>12} {:>12} {:>10}",
            "key", "-10 %", label, "change", "+10 %", label, "change"
        );
        let side = |i: usize, k: Option<usize>| {
            let Some(k) = k else {
                return format!("{:>12} {:>12} {:>10}", "(range end)", "-", "-");
            };
            let e = &o.evaluations[k];
            let value = e.objective.map_or("invalid".into(), four_digits);
            let delta = e.objective.map_or("-".into(), |v| {
                let mark = if e.feasible { "" } else { "*" };
                format!("{:+.2} %{mark}", 100.0 * change(v, best))
            });
            format!("{:>12} {value:>12} {delta:>10}", num(e.values[i]))
        };
        for (i, (v, [minus, plus])) in self.request.varied.iter().zip(&o.sensitivity).enumerate() {
            let _ = writeln!(t, "{:<12} {} {}", v.key, side(i, *minus), side(i, *plus));
        }
        if o.sensitivity
            .iter()
            .flatten()
            .flatten()
            .any(|&k| !o.evaluations[k].feasible)
        {
            let _ = writeln!(t, "* over a limit");
        }
    }
}

/// A figure to 4 significant digits (0.1822, 14.63, 146.3).
fn four_digits(x: f64) -> String {
    let decimals = (3.0 - x.abs().max(1e-3).log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{x:.decimals$}")
}

/// `value / reference − 1`.
fn change(value: f64, reference: f64) -> f64 {
    if reference != 0.0 {
        value / reference - 1.0
    } else {
        0.0
    }
}

/// Why the search stopped: `converged`, `max-evaluations` or `interrupted`.
fn stopped(o: &SearchOutcome) -> &'static str {
    if o.interrupted {
        "interrupted"
    } else if o.hit_budget {
        "max-evaluations"
    } else {
        "converged"
    }
}

/// Where a limit came from: its flag, or the start design.
fn from(given: Option<f64>, flag: &str) -> String {
    match given {
        Some(_) => flag.to_string(),
        None => "the start design".to_string(),
    }
}
