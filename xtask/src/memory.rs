//! `cargo xtask memory`: the peak resident memory of `bumpyield run` on a generated scenario of
//! 50 sites × 3 200 vehicles a day (weekdays and Saturdays), against the solid-ground goal of
//! 150 MB: memory must be bounded by the work in flight, not by the number of crossings. Then
//! `bumpyield scan` of the street grid (SUMO) with 1 and with 8 replications, side by side: 8
//! times the crossings over the same 48 candidates must not take 8 times the memory (goal:
//! within SCAN_GOAL_RATIO of the one-replication scan), since a scan holds aggregates per
//! candidate, and SUMO's crossings wait on disk.

use anyhow::{Context, Result};
use std::fmt::Write;
use std::path::Path;
use std::process::{Command, ExitCode};

const SITES: usize = 50;
const VEHICLES_PER_DAY: u32 = 3_200;
const GOAL_MB: f64 = 150.0;
const SCAN_REPLICATIONS: [u32; 2] = [1, 8];
const SCAN_GOAL_RATIO: f64 = 1.25;

/// The generated scenario's text.
fn scenario() -> String {
    let mut text = String::from(
        "[scenario]\nname = \"memory: 50 sites x 3200 vehicles a day\"\nseed = 1\n\
         [calendar]\nyear = 2027\n",
    );
    for s in 0..SITES {
        let _ = write!(
            text,
            "[[site]]\nid = \"s{s}\"\n[[traffic]]\nsite = \"s{s}\"\n\
             day_types = [\"weekday\", \"saturday\"]\nvehicles_per_day = {VEHICLES_PER_DAY}\n\
             profile = \"urban-street\"\n\
             mix = {{ class-c = 0.5, class-d = 0.3, pickup = 0.15, bus = 0.05 }}\n\
             speed = {{ mean = \"8mph\", sd = \"1.5mph\", min = \"4mph\", max = \"14mph\" }}\n"
        );
    }
    text
}

/// Builds the release binary, runs the scenario and the scans under GNU time and reports
/// their peak RSS.
pub fn memory(ws: &crate::Workspace) -> Result<ExitCode> {
    let home = crate::sumo_home(ws)?;
    let mut build = ws.cargo();
    build.args(["build", "--release", "--locked", "-p", "bumpyield"]);
    crate::run_checked(&mut build)?;
    crate::need_gnu_time()?;
    let target = &ws.target;
    let bin = target.join("release/bumpyield");
    let run_met = run_memory(target, &bin)?;
    let scan_met = scan_memory(ws, &bin, &home)?;
    Ok(if run_met && scan_met {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The 50-site run; whether it met its goal.
fn run_memory(target: &Path, bin: &Path) -> Result<bool> {
    let dir = target.join("xtask/memory");
    let crate::Timed { mb, seconds } = crate::timed_run(bin, &dir, &scenario(), &[])?;
    let crossings = std::fs::read_to_string(dir.join("out/crossings.csv"))
        .context("crossings.csv")?
        .lines()
        .count()
        - 1;
    println!(
        "{SITES} sites x {VEHICLES_PER_DAY} vehicles/day: {crossings} crossings, peak RSS {mb:.1} MB, {seconds:.1} s on 2 threads (goal: under {GOAL_MB} MB)"
    );
    if mb > GOAL_MB {
        eprintln!("xtask: memory: {mb:.1} MB is over the goal of {GOAL_MB} MB");
        return Ok(false);
    }
    Ok(true)
}

/// The street grid's scan at each of SCAN_REPLICATIONS; whether the largest stayed within
/// SCAN_GOAL_RATIO of the smallest.
fn scan_memory(ws: &crate::Workspace, bin: &Path, home: &Path) -> Result<bool> {
    let shipped = ws.root.join("scenarios/street-grid");
    let text = std::fs::read_to_string(shipped.join("scenario.toml")).context("street-grid")?;
    let once = "\nreplications = 1\n";
    anyhow::ensure!(
        text.contains(once),
        "scenarios/street-grid/scenario.toml: expected `replications = 1` under [calendar]"
    );
    let mut peaks = Vec::new();
    for n in SCAN_REPLICATIONS {
        let dir = ws.target.join(format!("xtask/memory-scan-{n}"));
        let _ = std::fs::remove_dir_all(&dir);
        crate::run_checked(Command::new("cp").arg("-a").arg(&shipped).arg(&dir))?;
        let scenario = text.replace(once, &format!("\nreplications = {n}\n"));
        std::fs::write(dir.join("scenario.toml"), scenario).context("the scenario")?;
        let timed = crate::timed_command(bin, &dir, "scan", &[], Some(home))?;
        let summary = crate::read_summary(&dir)?;
        let crossings = &summary["totals"]["crossings_simulated"];
        println!(
            "scan of the street grid, {n} replication(s): {crossings} crossings, peak RSS {:.1} MB, {:.1} s on 2 threads",
            timed.mb, timed.seconds
        );
        peaks.push(timed.mb);
    }
    let ratio = peaks[1] / peaks[0];
    println!(
        "  {} times the crossings took {ratio:.2} times the memory (goal: at most {SCAN_GOAL_RATIO})",
        SCAN_REPLICATIONS[1] / SCAN_REPLICATIONS[0]
    );
    if ratio > SCAN_GOAL_RATIO {
        eprintln!("xtask: memory: the scan's memory grows with its crossings ({ratio:.2}x)");
        return Ok(false);
    }
    Ok(true)
}
