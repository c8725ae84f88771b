//! Command line. Parsing validates and never does; each command runs the pipeline's stages.
//! Exit codes: 0 ok; 1 a failed check (an energy balance over its tolerance, a site-day that
//! failed while others ran, a warning under `--strict`); 2 bad input (or an error such as a
//! full disk); 130 interrupted (Ctrl-C or SIGTERM).

mod crossing;
mod optimize;
mod progress;
mod run;
mod scan;
mod shard;
mod slurm;

use crate::cancel::{on_interrupt, Cancel};
use crate::report::CrossingsFormat;
use anyhow::{bail, Result};
use bumpyield_core::{CrossingOptions, Tyre};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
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
    /// One vehicle over one harvester (docs/model.md §5–6).
    Crossing(CrossingArgs),
    /// A grid of crossings (speeds × vehicles × designs × parameters), in parallel, to CSV.
    Sweep(SweepArgs),
    /// A scenario's year: energy per crossing, per site and day, and per year.
    Run(RunArgs),
    /// Rank a scenario's candidates (its sites, or its designs on the same traffic).
    Compare(CompareArgs),
    /// Every lane of a `[sumo]` scenario's network that passes its `[scan]` filters a
    /// candidate site, all on the same SUMO runs, ranked by yearly energy.
    Scan(ScanArgs),
    /// The design keys (--vary KEY=LO..HI) that give one site the most energy a year on its own
    /// traffic, within comfort and bottoming limits: optimize.csv, optimize.json.
    Optimize(OptimizeArgs),
    /// Merge the shards of `run --shard K/N --out DIR` into DIR: the output set an unsharded
    /// run writes, byte for byte (summary.json's `timing` aside).
    Merge(MergeArgs),
    /// Write DIR/run.sbatch (a Slurm array, one shard per task) and DIR/merge.sbatch (the
    /// merge, after every task succeeded), and with --submit submit both.
    Slurm(SlurmArgs),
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
    /// Output folder (default: bumpyield-out/<scenario folder name>-sumo).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seed of SUMO's runs, instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    /// Print what was written as JSON.
    #[arg(long)]
    json: bool,
}

/// Default of `--balance-tol`.
const DEFAULT_BALANCE_TOL: f64 = 1e-6;

#[derive(clap::Args, Debug)]
struct ScenarioArgs {
    /// Scenario folder (with scenario.toml) or file.
    scenario: PathBuf,
    /// Output folder (default: bumpyield-out/<scenario folder name>, for compare
    /// bumpyield-out/<scenario folder name>-compare, for scan ...-scan, for optimize
    /// ...-optimize). A run replaces it as
    /// a whole, or leaves it as it was and puts what it computed in DIR.partial.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the traffic streams, instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    /// Largest energy-balance residual of a crossing, relative to the work on the cover (else
    /// the run fails with exit 1, naming the crossing). Default: 10 × the scenario's rtol, at
    /// least 1e-7 (the balance closes to a few rtol: 5.4e-6 for a small car at 60 km/h at the
    /// run's default rtol of 1e-6; to about 1e-8 below rtol 1e-8).
    #[arg(long)]
    balance_tol: Option<f64>,
    /// Warnings (a source with no vehicles, traffic past midnight, ...) fail the run (exit 1).
    #[arg(long)]
    strict: bool,
    /// No progress on standard error.
    #[arg(long)]
    quiet: bool,
    /// Every crossing from the ODE, no crossing table (as `[scenario] crossing_model = "exact"`).
    #[arg(long)]
    exact: bool,
    /// Keep crossing tables in this folder and reuse them in later runs (keyed by everything
    /// a table depends on, the program's version included).
    #[arg(long, value_name = "DIR")]
    table_cache: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    #[command(flatten)]
    common: ScenarioArgs,
    /// Also write DIR/report.html: the year in pictures (with the design ranking when the
    /// scenario has several designs).
    #[arg(long)]
    report: bool,
    /// Where every crossing goes: a file in DIR, or none.
    #[arg(long, value_enum, default_value = "csv")]
    crossings: CrossingsFormat,
    /// Run share K of N of the scenario's site-days (K from 0, as SLURM_ARRAY_TASK_ID) into
    /// DIR/shards/K-of-N, for `bumpyield merge DIR`; `auto` reads SLURM_ARRAY_TASK_ID and
    /// SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX (Kubernetes) with --shards N.
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<String>,
    /// The number of shards, for `--shard auto` (needed with JOB_COMPLETION_INDEX).
    #[arg(long, value_name = "N", requires = "shard")]
    shards: Option<usize>,
    /// Also run SUMO against a baseline (the scenario's `[sumo] baseline`, else the network
    /// without its bumps) and report per site the vehicle-hours lost, the extra fuel and CO2,
    /// the net energy and, with `[economics]`, the money: worth.csv.
    #[arg(long)]
    with_baseline: bool,
}

#[derive(clap::Args, Debug)]
struct SlurmArgs {
    /// Scenario folder (with scenario.toml) or file.
    scenario: PathBuf,
    /// Array tasks: the number of shards.
    #[arg(long)]
    tasks: usize,
    /// Output folder (the shards go to DIR/shards, the merged set to DIR, Slurm's logs to
    /// DIR/slurm-logs).
    #[arg(long)]
    out: PathBuf,
    /// Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per task and for the merge (HH:MM:SS).
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task: each task runs that many threads.
    #[arg(long)]
    cpus_per_task: Option<usize>,
    /// Memory per task and for the merge (as Slurm takes it: 4G).
    #[arg(long)]
    mem: Option<String>,
    /// Another #SBATCH line, such as --account=ACC (repeat for more).
    #[arg(long, allow_hyphen_values = true)]
    sbatch_arg: Vec<String>,
    /// Seed of the traffic streams, instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    /// Where every crossing goes, as `run --crossings`.
    #[arg(long, value_enum, default_value = "csv")]
    crossings: CrossingsFormat,
    /// Submit the array with sbatch, and the merge to run after it succeeded.
    #[arg(long)]
    submit: bool,
}

#[derive(clap::Args, Debug)]
struct MergeArgs {
    /// The --out folder of the shards (holding shards/K-of-N).
    dir: PathBuf,
    /// Warnings fail the merge (exit 1), as `run --strict`: the merged set goes to DIR.partial.
    #[arg(long)]
    strict: bool,
}

#[derive(clap::Args, Debug)]
struct ScanArgs {
    #[command(flatten)]
    common: ScenarioArgs,
    /// Candidates labelled on the map and printed (default: `[scan] top`, else 20).
    #[arg(long)]
    top: Option<usize>,
    /// Also write DIR/report.html: the network map with the candidates coloured by kWh/yr, and
    /// the ranking.
    #[arg(long)]
    report: bool,
    /// Where every candidate's crossings go: crossings.csv, crossings.parquet or nowhere.
    #[arg(long, value_enum, default_value = "none")]
    crossings: CrossingsFormat,
    /// Run share K of N of the candidates' site-days into DIR/shards/K-of-N, for `bumpyield
    /// merge DIR` (as `run --shard`).
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<String>,
    /// The number of shards, for `--shard auto` (needed with JOB_COMPLETION_INDEX).
    #[arg(long, value_name = "N", requires = "shard")]
    shards: Option<usize>,
}

/// What `optimize` maximises.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum ObjectiveArg {
    /// The site's yearly energy to the load (kWh/yr).
    Kwh,
    /// The net present value: needs the scenario's [economics] table.
    Npv,
}

#[derive(clap::Args, Debug)]
struct OptimizeArgs {
    #[command(flatten)]
    common: ScenarioArgs,
    /// The site whose design is searched (its [[site]] id), on its own traffic.
    #[arg(long)]
    site: String,
    /// A design key and its range, e.g. r_o=10..500 or i_g=4e-5..6.4e-4 (a range over a decade
    /// is searched on a log scale). Repeat for more keys: Nelder–Mead for up to 3, a particle
    /// swarm beyond.
    #[arg(long, required = true, allow_hyphen_values = true)]
    vary: Vec<String>,
    /// What the search maximises.
    #[arg(long, value_enum, default_value = "kwh")]
    objective: ObjectiveArg,
    /// Largest share of the year's crossings over the scenario's comfort threshold (default:
    /// the start design's share: no less comfortable than the site's own design).
    #[arg(long, allow_hyphen_values = true)]
    max_comfort_share: Option<f64>,
    /// Largest share of the year's crossings that drive the cover onto its bottom stop
    /// (default: the start design's share).
    #[arg(long, allow_hyphen_values = true)]
    max_bottoming_share: Option<f64>,
    /// Most designs evaluated by the search, the start design included (the sensitivity's 2 per
    /// key come on top).
    #[arg(long, default_value_t = 100)]
    max_evaluations: usize,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum CompareBy {
    Site,
    Design,
}

#[derive(clap::Args, Debug)]
struct CompareArgs {
    #[command(flatten)]
    run: ScenarioArgs,
    /// What to rank: the sites as placed (DIR/compare-sites.csv), or every design of the
    /// scenario on all its sites (DIR/compare-designs.csv).
    #[arg(long, value_enum, default_value = "design")]
    by: CompareBy,
    /// Also write DIR/compare-sites.html or DIR/compare-designs.html: the ranking as a table
    /// and a chart with P50–P90 whiskers.
    #[arg(long)]
    report: bool,
    /// Print the ranking as one JSON object on standard output instead of the table.
    #[arg(long)]
    json: bool,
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
    #[arg(long, default_value_t = DEFAULT_BALANCE_TOL)]
    balance_tol: f64,
}

impl SolverArgs {
    fn options(&self) -> Result<CrossingOptions> {
        let accepted = crate::scenario::RTOLS;
        if !accepted.contains(&self.rtol) {
            bail!(
                "--rtol {:e}: expected a tolerance from {:e} to {:e}, as a scenario's `rtol`",
                self.rtol,
                accepted.start(),
                accepted.end()
            );
        }
        checked_balance_tol(self.balance_tol)?;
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
    /// Tyre model (docs/model.md §4).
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
    /// With --plot: energy and power on logarithmic axes, for studies that mix a motorcycle
    /// with a 24 t truck.
    #[arg(long, requires = "plot")]
    log_y: bool,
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
    /// Ctrl-C or SIGTERM: every SUMO ended, temporaries removed, partial results kept apart.
    Interrupted,
}

/// Most worker threads accepted.
const MAX_THREADS: usize = 1024;

fn checked_threads(threads: Option<usize>) -> Result<Option<usize>> {
    match threads {
        Some(n) if !(1..=MAX_THREADS).contains(&n) => {
            bail!("--threads {n}: expected 1 to {MAX_THREADS}")
        }
        other => Ok(other),
    }
}

fn checked_balance_tol(tol: f64) -> Result<f64> {
    if !(tol > 0.0 && tol < 1.0) {
        bail!("--balance-tol {tol}: expected a share of the cover work between 0 and 1");
    }
    Ok(tol)
}

use crate::batch::on_threads;

pub fn main() -> ExitCode {
    let cancel = Cancel::default();
    on_interrupt(&cancel);
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Crossing(args) => crossing::crossing(&args),
        Command::Sweep(args) => crossing::sweep(&args),
        Command::Run(args) => run::run(&args, &cancel),
        Command::Compare(args) => run::compare(&args, &cancel),
        Command::Scan(args) => scan::scan(&args, &cancel),
        Command::Optimize(args) => optimize::optimize(&args, &cancel),
        Command::Merge(args) => shard::merge(&args, &cancel),
        Command::Slurm(args) => slurm::slurm(&args),
        Command::Sumo(SumoCommand::Prepare(args)) => run::sumo_prepare(&args),
    };
    match result {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::CheckFailed(msg)) => {
            crate::note!("bumpyield: check failed: {msg}");
            ExitCode::from(1)
        }
        Ok(Outcome::Interrupted) => ExitCode::from(130),
        Err(_) if cancel.is_cancelled() => {
            crate::note!("bumpyield: interrupted");
            ExitCode::from(130)
        }
        Err(e) => {
            crate::note!("bumpyield: error: {}", crate::error_text(&e));
            ExitCode::from(2)
        }
    }
}
