//! Command line: `bumpyield crossing` and `bumpyield sweep`. Exit codes: 0 ok, 1 a failed check
//! (e.g. an energy balance over its tolerance), 2 bad input or an internal error.

use crate::inputs::{load_design, load_vehicle};
use crate::output::{csv_bytes, num, write_atomic};
use crate::report::CrossingReport;
use crate::sweep::{run_sweep, SweepSpec};
use crate::units::parse_speed;
use anyhow::{Context, Result};
use bumpyield_core::{
    simulate_crossing_observed, CrossingObserver, CrossingOptions, CrossingSample, HarvesterState,
    Tyre,
};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "bumpyield",
    version,
    about = "Energy from speed-bump harvesters, per crossing, site and year"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// One vehicle over one harvester (MODEL.md §5–6).
    Crossing(CrossingArgs),
    /// A grid of crossings (speeds × vehicles × designs × parameters), in parallel, to CSV.
    Sweep(SweepArgs),
    /// A scenario's year: energy per crossing, per site and day, and per year.
    Run(RunArgs),
    /// Rank a scenario's candidates (its sites, or its designs on the same traffic).
    Compare(CompareArgs),
    /// Helpers for running a scenario's SUMO yourself.
    #[command(subcommand)]
    Sumo(SumoCommand),
}

#[derive(Subcommand, Debug)]
enum SumoCommand {
    /// Write the scenario's SUMO network (with the bumps of `[sumo] bumps` written in) and its
    /// detectors into a folder, and print SUMO's arguments per day type, as `run` would start
    /// it: to look at the sites in sumo-gui, or to run SUMO for `[sumo] join`.
    Prepare(PrepareArgs),
}

#[derive(clap::Args, Debug)]
struct PrepareArgs {
    /// Scenario folder (with scenario.toml) or file.
    scenario: PathBuf,
    /// Output folder (default: bumpyield-out/<scenario folder name>/sumo).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seed of SUMO's runs, instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    /// Print what was written as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    /// Scenario folder (with scenario.toml) or file.
    scenario: PathBuf,
    /// Output folder (default: bumpyield-out/<scenario folder name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the traffic streams, instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    /// Also write DIR/report.html: the year in pictures (with the design ranking when the
    /// scenario has several designs).
    #[arg(long)]
    report: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum CompareBy {
    Site,
    Design,
}

#[derive(clap::Args, Debug)]
struct CompareArgs {
    #[command(flatten)]
    run: RunArgs,
    /// What to rank: the sites as placed, or every design of the scenario on all its sites.
    #[arg(long, value_enum, default_value = "design")]
    by: CompareBy,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum TyreArg {
    Disc,
    Point,
}

impl From<TyreArg> for Tyre {
    fn from(t: TyreArg) -> Self {
        match t {
            TyreArg::Disc => Tyre::Disc,
            TyreArg::Point => Tyre::Point,
        }
    }
}

/// Settings shared by the commands that simulate crossings.
#[derive(clap::Args, Debug)]
struct SolverArgs {
    /// Relative tolerance of the Runge–Kutta solver.
    #[arg(long, default_value_t = CrossingOptions::default().rtol)]
    rtol: f64,
    /// Largest energy-balance residual accepted, relative to the work on the cover (else exit 1).
    #[arg(long, default_value_t = 1e-6)]
    balance_tol: f64,
}

impl SolverArgs {
    fn options(&self) -> Result<CrossingOptions> {
        if !(self.rtol > 0.0 && self.rtol < 1.0) {
            anyhow::bail!("--rtol {}: expected a tolerance between 0 and 1", self.rtol);
        }
        Ok(CrossingOptions {
            rtol: self.rtol,
            ..CrossingOptions::default()
        })
    }
}

#[derive(clap::Args, Debug)]
struct CrossingArgs {
    /// Library vehicle (class-d, bus, ...) or a vehicle TOML file.
    #[arg(long)]
    vehicle: String,
    /// Crossing speed: 5mph, 8kmh (km/h) or a bare number in m/s.
    #[arg(long, allow_hyphen_values = true)]
    speed: String,
    /// Library design (thesis, thesis-direct) or a design TOML file.
    #[arg(long, default_value = "thesis")]
    design: String,
    /// Tyre model (MODEL.md §4).
    #[arg(long, value_enum, default_value = "disc")]
    tyre: TyreArg,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Write the time history to this CSV file.
    #[arg(long)]
    series: Option<PathBuf>,
    /// Draw the crossing (stroke, speeds, power, body acceleration) to this .svg or .png file.
    #[arg(long)]
    plot: Option<PathBuf>,
    #[command(flatten)]
    solver: SolverArgs,
}

#[derive(clap::Args, Debug)]
struct SweepArgs {
    /// Vehicles, comma separated or repeated (library names or TOML files).
    #[arg(long, required = true, value_delimiter = ',')]
    vehicle: Vec<String>,
    /// Designs, comma separated or repeated.
    #[arg(long, default_value = "thesis", value_delimiter = ',')]
    design: Vec<String>,
    /// Speeds: 1..20mph:1 (step), 2..10kmh:lin5, or a list 2,5,10mph; bare numbers are m/s.
    #[arg(long)]
    speeds: String,
    /// A design key and its values, e.g. r_o=5..500:log20, i_f=0,0.001,0.01, mmr=true,false,
    /// profile.h=0.05..0.1:lin6. Repeat for a grid.
    #[arg(long)]
    param: Vec<String>,
    /// Tyre models, comma separated.
    #[arg(long, value_enum, default_value = "disc", value_delimiter = ',')]
    tyre: Vec<TyreArg>,
    /// Write the CSV here (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Draw the study (energy and peak power against speed or the swept parameter) to this
    /// .svg or .png file.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    solver: SolverArgs,
}

/// The outcome of a command that ran to the end.
pub enum Outcome {
    Ok,
    /// A check failed; the message says which.
    CheckFailed(String),
}

/// Ctrl-C ends every SUMO of the run and stops the batch (what was computed is kept, as after
/// any failure); a second Ctrl-C exits at once.
fn on_interrupt() {
    let _ = ctrlc::set_handler(|| {
        if sumo_bridge::sumo::interrupted() {
            std::process::exit(2);
        }
        eprintln!("bumpyield: interrupted, stopping (Ctrl-C again to quit at once)");
        sumo_bridge::sumo::interrupt();
    });
}

pub fn main() -> ExitCode {
    on_interrupt();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Crossing(args) => crossing(&args),
        Command::Sweep(args) => sweep(&args),
        Command::Run(args) => run(&args),
        Command::Compare(args) => compare(&args),
        Command::Sumo(SumoCommand::Prepare(args)) => sumo_prepare(&args),
    };
    match result {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::CheckFailed(msg)) => {
            eprintln!("bumpyield: check failed: {msg}");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("bumpyield: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

#[derive(Default)]
struct SeriesRecorder {
    samples: Vec<CrossingSample>,
}

impl CrossingObserver for SeriesRecorder {
    fn on_sample(&mut self, sample: &CrossingSample) {
        self.samples.push(*sample);
    }
}

fn crossing(args: &CrossingArgs) -> Result<Outcome> {
    let vehicle = load_vehicle(&args.vehicle)?;
    let design = load_design(&args.design)?;
    let speed = parse_speed(&args.speed).context("--speed")?;
    let options = args.solver.options()?;
    let tyre = Tyre::from(args.tyre);
    let start = HarvesterState::at_rest(&design.design);
    let mut recorder = SeriesRecorder::default();
    let result = simulate_crossing_observed(
        &design.design,
        &vehicle,
        speed,
        tyre,
        &start,
        &options,
        &mut recorder,
    )?;
    let report = CrossingReport::new(
        &vehicle,
        &design.label,
        &design.design,
        tyre,
        speed,
        &options,
        result,
    );
    if let Some(path) = &args.series {
        write_series(path, &recorder.samples)?;
    }
    if let Some(path) = &args.plot {
        let figure = crate::plots::CrossingFigure {
            title: format!(
                "{} at {:.1} mph ({:.1} km/h) over {} ({}), {} tyre",
                vehicle.name,
                report.speed_mph,
                report.speed_kmh,
                report.design,
                report.drive,
                report.tyre
            ),
            samples: &recorder.samples,
            axles: vehicle.axles.len(),
        };
        crate::plots::save(&figure, path).with_context(|| format!("--plot {}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.table());
    }
    Ok(balance_check(&[&report], args.solver.balance_tol))
}

fn write_series(path: &std::path::Path, samples: &[CrossingSample]) -> Result<()> {
    let header: Vec<String> = [
        "t_s",
        "front_axle_x_m",
        "stroke_m",
        "cover_speed_mps",
        "generator_speed_mps",
        "mode",
        "power_gen_w",
        "power_load_w",
        "cover_force_n",
        "body_accel_g",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = samples
        .iter()
        .map(|s| {
            vec![
                num(s.t_s),
                num(s.front_axle_x_m),
                num(s.stroke_m),
                num(s.cover_speed_mps),
                num(s.generator_speed_mps),
                s.mode.to_string(),
                num(s.power_gen_w),
                num(s.power_load_w),
                num(s.cover_force_n),
                num(s.body_accel_g),
            ]
        })
        .collect();
    write_atomic(path, &csv_bytes(&header, &rows)?)
        .with_context(|| format!("--series {}", path.display()))
}

fn balance_check(reports: &[&CrossingReport], tol: f64) -> Outcome {
    let over: Vec<String> = reports
        .iter()
        .filter(|r| r.balance_relative.is_nan() || r.balance_relative.abs() > tol)
        .map(|r| {
            format!(
                "{} at {:.3} m/s: {:.2e}",
                r.vehicle, r.speed_mps, r.balance_relative
            )
        })
        .collect();
    if over.is_empty() {
        Outcome::Ok
    } else {
        Outcome::CheckFailed(format!(
            "energy balance residual above {tol:e} of the cover work in {} crossing(s): {}",
            over.len(),
            over.join("; ")
        ))
    }
}

fn sweep(args: &SweepArgs) -> Result<Outcome> {
    let spec = SweepSpec {
        vehicles: args
            .vehicle
            .iter()
            .map(|v| load_vehicle(v))
            .collect::<Result<_>>()?,
        designs: args
            .design
            .iter()
            .map(|d| load_design(d))
            .collect::<Result<_>>()?,
        tyres: args.tyre.iter().map(|&t| Tyre::from(t)).collect(),
        speeds: crate::units::parse_values(&args.speeds, &crate::units::speed_unit)
            .context("--speeds")?,
        params: args
            .param
            .iter()
            .map(|p| crate::sweep::parse_param(p))
            .collect::<Result<_>>()?,
        options: args.solver.options()?,
    };
    let outcome = run_sweep(&spec, args.threads)?;
    if let Some(path) = &args.plot {
        let figure = crate::sweep::study_figure(&spec, &outcome);
        crate::plots::save(&figure, path).with_context(|| format!("--plot {}", path.display()))?;
    }
    let bytes = csv_bytes(&outcome.header, &outcome.rows)?;
    match &args.out {
        Some(path) => {
            write_atomic(path, &bytes).with_context(|| format!("--out {}", path.display()))?
        }
        None => {
            use std::io::Write;
            std::io::stdout().write_all(&bytes)?;
        }
    }
    if !outcome.failures.is_empty() {
        return Ok(Outcome::CheckFailed(format!(
            "{} of {} points failed (their rows carry the error): {}",
            outcome.failures.len(),
            outcome.rows.len(),
            outcome.failures.join("; ")
        )));
    }
    let reports: Vec<&CrossingReport> = outcome.reports.iter().collect();
    Ok(balance_check(&reports, args.solver.balance_tol))
}

fn load_scenario(args: &RunArgs) -> Result<(crate::scenario::Scenario, PathBuf)> {
    let scenario = crate::scenario::Scenario::load(&args.scenario, args.seed)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.scenario));
    Ok((scenario, out))
}

fn sumo_prepare(args: &PrepareArgs) -> Result<Outcome> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.scenario).join("sumo"));
    let prepared = crate::scenario::prepare_sumo(&args.scenario, args.seed, &out)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&prepared)?);
        return Ok(Outcome::Ok);
    }
    println!("network:   {}", prepared.net.display());
    println!("detectors: {}", prepared.detectors.display());
    println!("SUMO as `run` starts it, per day type (add --remote-port PORT --num-clients N for [sumo] join):");
    for (day_type, sumo_args) in &prepared.sumo_args {
        println!("  {day_type}: sumo {}", sumo_args.join(" "));
    }
    Ok(Outcome::Ok)
}

/// bumpyield-out/<scenario folder or file name>.
fn default_out(scenario: &Path) -> PathBuf {
    let name = std::fs::canonicalize(scenario)
        .ok()
        .and_then(|p| p.file_stem().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "scenario".into());
    PathBuf::from("bumpyield-out").join(name)
}

fn timing(started: std::time::Instant, threads: Option<usize>) -> serde_json::Value {
    serde_json::json!({
        "run_time_s": started.elapsed().as_secs_f64(),
        "threads": threads.unwrap_or_else(rayon::current_num_threads),
    })
}

fn run(args: &RunArgs) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let (scenario, out) = load_scenario(args)?;
    let design_of = |site: usize| scenario.designs[&scenario.sites[site].design].clone();
    let results = crate::run::run_batch(&scenario, args.threads, &design_of)?;
    if !results.failures.is_empty() {
        // Keep what was computed: the crossings of every site-day that ran, and what failed.
        crate::run::write_crossings(&out, &scenario, &results)?;
        write_atomic(
            &out.join("errors.txt"),
            (results.failures.join("\n") + "\n").as_bytes(),
        )?;
        anyhow::bail!(
            "{} of {} site-days failed (first: {}); the crossings of the others are in {}, the errors in {}",
            results.failures.len(),
            results.units.len(),
            results.failures[0],
            out.join("crossings.csv").display(),
            out.join("errors.txt").display()
        );
    }
    let years = crate::run::site_years(&scenario, &results);
    crate::run::write_outputs(
        &out,
        &scenario,
        &results,
        &years,
        timing(started, args.threads),
    )?;
    if args.report {
        let ranking = if scenario.designs.len() > 1 {
            crate::run::rank_designs(&scenario, args.threads)?
        } else {
            Vec::new()
        };
        let page = crate::html_report::render(&scenario, &results, &years, &ranking)?;
        write_atomic(&out.join("report.html"), page.as_bytes())?;
    }
    print!("{}", crate::run::table(&scenario, &years));
    println!("outputs in {}", out.display());
    Ok(Outcome::Ok)
}

fn compare(args: &CompareArgs) -> Result<Outcome> {
    let started = std::time::Instant::now();
    let (scenario, out) = load_scenario(&args.run)?;
    let ranking = match args.by {
        CompareBy::Site => crate::run::rank_sites(&scenario, args.run.threads)?,
        CompareBy::Design => crate::run::rank_designs(&scenario, args.run.threads)?,
    };
    let what = if args.by == CompareBy::Site {
        "site"
    } else {
        "design"
    };
    println!(
        "{:<6}{:<20}{:>12}{:>16}{:>14}",
        "rank",
        what,
        "kWh/year",
        "vehicles/year",
        &format!("> {} g", scenario.comfort_threshold_g)
    );
    let mut rows = Vec::new();
    for (i, c) in ranking.iter().enumerate() {
        println!(
            "{:<6}{:<20}{:>12.1}{:>16.0}{:>13.1}%",
            i + 1,
            c.name,
            c.yearly_kwh,
            c.vehicles_per_year,
            100.0 * c.share_over_comfort
        );
        rows.push(vec![
            (i + 1).to_string(),
            c.name.clone(),
            num(c.yearly_kwh),
            num(c.vehicles_per_year),
            num(c.share_over_comfort),
        ]);
    }
    let header: Vec<String> = [
        "rank",
        what,
        "yearly_kwh_mean",
        "vehicles_per_year",
        "share_over_comfort",
    ]
    .map(String::from)
    .to_vec();
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    write_atomic(&out.join("compare.csv"), &csv_bytes(&header, &rows)?)?;
    eprintln!(
        "compare.csv in {} ({:.1} s)",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(Outcome::Ok)
}
