//! `cargo xtask city-year [--sites N]`: issue #14's city-year benchmark. A generated synthetic
//! scenario of N sites (default 200) × 10 000 vehicles a day × 4 day types × 10 replications
//! (80 M crossings at 200 sites), run by the release binary with `--crossings none` on 2
//! threads under GNU time: wall time, peak RSS and how the crossing tables served. Then the
//! same traffic on N/100 sites (at least 1: the same density per lane, 1/100 of the volume),
//! once with tables and once `--exact`, side by side: the yearly kWh difference and the
//! speed-up. Goals: under 60 s and 1 GB; table vs exact within 1e-4.

use anyhow::{bail, Context, Result};
use std::fmt::Write;
use std::path::Path;
use std::process::{Command, ExitCode};

const VEHICLES_PER_DAY: u32 = 10_000;
const REPLICATIONS: u32 = 10;
const GOAL_S: f64 = 60.0;
const GOAL_MB: f64 = 1024.0;

/// The generated scenario's text: `sites` urban sites, the same recipe each.
fn scenario(sites: usize) -> String {
    let mut text = format!(
        "[scenario]\nname = \"city-year: {sites} sites x {VEHICLES_PER_DAY} vehicles a day\"\n\
         seed = 1\n[calendar]\nyear = 2027\nreplications = {REPLICATIONS}\n\
         holidays = [\"2027-01-01\", \"2027-05-31\", \"2027-07-05\", \"2027-09-06\", \
         \"2027-11-25\", \"2027-12-24\"]\n"
    );
    for s in 0..sites {
        let _ = write!(
            text,
            "[[site]]\nid = \"s{s}\"\n[[traffic]]\nsite = \"s{s}\"\n\
             day_types = [\"weekday\", \"saturday\", \"sunday\", \"holiday\"]\n\
             vehicles_per_day = {VEHICLES_PER_DAY}\nprofile = \"urban-street\"\n\
             mix = {{ class-c = 0.45, class-d = 0.3, class-e = 0.1, pickup = 0.1, bus = 0.03, motorcycle = 0.02 }}\n\
             speed = {{ mean = \"9mph\", sd = \"2mph\", min = \"3mph\", max = \"18mph\" }}\n"
        );
    }
    text
}

/// What one run measured.
struct Measured {
    seconds: f64,
    mb: f64,
    summary: serde_json::Value,
}

/// Runs `bin run` on `sites` sites in `dir` under GNU time, crossings left out.
fn measure(bin: &Path, dir: &Path, sites: usize, extra: &[&str]) -> Result<Measured> {
    let mut args = vec!["--crossings", "none"];
    args.extend_from_slice(extra);
    let timed = crate::timed_run(bin, dir, &scenario(sites), &args)?;
    Ok(Measured {
        seconds: timed.seconds,
        mb: timed.mb,
        summary: crate::read_summary(dir)?,
    })
}

fn kwh(m: &Measured) -> f64 {
    m.summary["totals"]["yearly_kwh_mean"]
        .as_f64()
        .unwrap_or(f64::NAN)
}

/// Wall seconds of one stage of the run (summary.json `timing.stages_s`).
fn stage_s(m: &Measured, stage: &str) -> f64 {
    m.summary["timing"]["stages_s"][stage]
        .as_f64()
        .unwrap_or(0.0)
}

/// Where a run's wall time went, and the crossings each way.
fn costs(m: &Measured) -> String {
    let t = &m.summary["crossing_tables"];
    format!(
        "  stages: tables {:.1} s ({} exact crossings to build {} panels, {} with spin), crossings {:.1} s ({} from tables, {} from the ODE), the rest (loading, traffic recipes, outputs) {:.1} s",
        stage_s(m, "tables"),
        t["exact_crossings_for_tables"],
        t["panels"],
        t["panels_with_spin"],
        stage_s(m, "crossings"),
        t["crossings_from_table"],
        t["crossings_from_ode"],
        m.seconds - stage_s(m, "tables") - stage_s(m, "crossings"),
    ) + &ode_reasons(t)
}

/// The ODE's crossings by why no table served them, the non-zero ones.
fn ode_reasons(tables: &serde_json::Value) -> String {
    let Some(reasons) = tables["crossings_from_ode_by_reason"].as_object() else {
        return String::new();
    };
    let named: Vec<String> = reasons
        .iter()
        .filter(|(_, n)| n.as_u64() != Some(0))
        .map(|(why, n)| format!("{why} {n}"))
        .collect();
    format!(
        "\n  the ODE's crossings by why no table served them: {}",
        named.join(", ")
    )
}

fn crossings(m: &Measured) -> u64 {
    m.summary["totals"]["crossings_simulated"]
        .as_u64()
        .unwrap_or(0)
}

pub fn city_year(cargo: Command, target: &Path, args: &[std::ffi::OsString]) -> Result<ExitCode> {
    let sites = match args {
        [] => 200,
        [flag, n] if flag == "--sites" => n
            .to_str()
            .and_then(|n| n.parse().ok())
            .filter(|&n| n > 0)
            .context("--sites N: a number of sites above 0")?,
        _ => bail!("usage: cargo xtask city-year [--sites N]"),
    };
    let mut build = cargo;
    build.args(["build", "--release", "--locked", "-p", "bumpyield"]);
    crate::run_checked(&mut build)?;
    crate::need_gnu_time()?;
    let bin = target.join("release/bumpyield");
    let root = target.join("xtask/city-year");
    let full = measure(&bin, &root.join("full"), sites, &[])?;
    println!(
        "city-year, {sites} sites: {} crossings in {:.1} s on 2 threads, peak RSS {:.0} MB (goals: under {GOAL_S} s and {GOAL_MB} MB)\n{}",
        crossings(&full),
        full.seconds,
        full.mb,
        costs(&full)
    );
    let small = (sites / 100).max(1);
    let table = measure(&bin, &root.join("small-table"), small, &[])?;
    let exact = measure(&bin, &root.join("small-exact"), small, &["--exact"])?;
    let diff = (kwh(&table) - kwh(&exact)).abs() / kwh(&exact).abs();
    let ode_per_core = crossings(&exact) as f64 / stage_s(&exact, "crossings") / 2.0;
    println!(
        "1/100 of the volume ({small} sites, {} crossings): table {:.1} s, exact {:.1} s ({:.2}x); yearly kWh {:.6} vs {:.6}, relative difference {diff:.2e} (goal: at most 1e-4)\n  table run: {}\n  exact run: the ODE at {ode_per_core:.0} crossings a second per core",
        crossings(&exact),
        table.seconds,
        exact.seconds,
        exact.seconds / table.seconds,
        kwh(&table),
        kwh(&exact),
        costs(&table).trim_start()
    );
    let met = full.seconds < GOAL_S && full.mb < GOAL_MB && diff <= 1e-4;
    Ok(if met {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
