//! `cargo xtask memory`: the peak resident memory of `bumpyield run` on a generated scenario of
//! 50 sites × 3 200 vehicles a day (weekdays and Saturdays), against the solid-ground goal of
//! 150 MB: memory must be bounded by the work in flight, not by the number of crossings.

use anyhow::{Context, Result};
use std::fmt::Write;
use std::path::Path;
use std::process::{Command, ExitCode};

const SITES: usize = 50;
const VEHICLES_PER_DAY: u32 = 3_200;
const GOAL_MB: f64 = 150.0;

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

/// Builds the release binary, runs the scenario under GNU time and reports its peak RSS.
pub fn memory(cargo: Command, target: &Path) -> Result<ExitCode> {
    let mut build = cargo;
    build.args(["build", "--release", "--locked", "-p", "bumpyield"]);
    crate::run_checked(&mut build)?;
    crate::need_gnu_time()?;
    let dir = target.join("xtask/memory");
    let bin = target.join("release/bumpyield");
    let crate::Timed { mb, seconds } = crate::timed_run(&bin, &dir, &scenario(), &[])?;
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
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
