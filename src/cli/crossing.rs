//! `bumpyield crossing` and `bumpyield sweep`: one crossing, and a grid of them.

use super::{CrossingArgs, Outcome, SweepArgs};
use crate::output::write_file;
use crate::report::crossing::CrossingReport;
use crate::scenario::inputs::{load_design, load_vehicle};
use crate::sweep::{run_sweep, SweepSpec};
use crate::units::parse_speed;
use anyhow::{Context, Result};
use bumpyield_core::{
    simulate_crossing_observed, CrossingObserver, CrossingSample, HarvesterState, Tyre,
};

#[derive(Default)]
struct SeriesRecorder {
    samples: Vec<CrossingSample>,
}

impl CrossingObserver for SeriesRecorder {
    fn on_sample(&mut self, sample: &CrossingSample) {
        self.samples.push(*sample);
    }
}

pub fn crossing(args: &CrossingArgs) -> Result<Outcome> {
    let vehicle = load_vehicle(&args.vehicle)?;
    let design = load_design(&args.design)?;
    let speed = parse_speed(&args.speed, "--speed")?;
    let options = args.solver.options()?;
    for (flag, path) in [("--series", &args.series), ("--plot", &args.plot)] {
        if let Some(path) = path {
            crate::output::check_file_target(path, flag)?;
        }
    }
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
    if let Some(what) = not_finite(&report, &recorder.samples) {
        // Nothing that is not a number reaches an output.
        return Ok(Outcome::CheckFailed(format!(
            "{} at {speed:.3} m/s: {what} is not a finite number; nothing was written",
            vehicle.name
        )));
    }
    if let Some(path) = &args.series {
        write_series(path, &recorder.samples)?;
    }
    if let Some(path) = &args.plot {
        let figure = crate::report::plots::CrossingFigure {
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
        crate::report::plots::save(&figure, path, "--plot")?;
    }
    if args.json {
        super::run::say(&(crate::output::json_text(&report)? + "\n"))?;
    } else {
        super::run::say(&report.table())?;
    }
    Ok(balance_check(&[&report], args.solver.balance_tol))
}

/// The first figure of a crossing (or of its time history) that is not finite, if any.
fn not_finite(report: &CrossingReport, samples: &[CrossingSample]) -> Option<&'static str> {
    let r = &report.result;
    let figures = [
        ("energy_gen_j", r.energy_gen_j),
        ("energy_load_j", r.energy_load_j),
        ("peak_power_load_w", r.peak_power_load_w),
        ("max_stroke_m", r.max_stroke_m),
        ("tyre_work_j", r.tyre_work_j),
        ("peak_body_accel_g", r.peak_body_accel_g),
        ("wk_peak_ms2", r.wk_peak_ms2),
        ("mtvv_ms2", r.mtvv_ms2),
        ("vdv_ms175", r.vdv_ms175),
        ("balance_residual_j", r.balance_residual_j),
    ];
    if let Some((name, _)) = figures.iter().find(|(_, x)| !x.is_finite()) {
        return Some(name);
    }
    samples
        .iter()
        .any(|s| {
            ![
                s.stroke_m,
                s.cover_speed_mps,
                s.generator_speed_mps,
                s.power_load_w,
                s.body_accel_g,
            ]
            .iter()
            .all(|x| x.is_finite())
        })
        .then_some("the time history")
}

fn write_series(path: &std::path::Path, samples: &[CrossingSample]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for s in samples {
        w.serialize(crate::report::csv::SeriesCsv::from(s))?;
    }
    let bytes = w.into_inner().context("--series: cannot finish the CSV")?;
    write_file(path, &bytes, "--series")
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
            "energy balance residual above {tol:e} of the cover work in {}: {}",
            crate::output::count(over.len() as u64, "crossing"),
            over.join("; ")
        ))
    }
}

pub fn sweep(args: &SweepArgs) -> Result<Outcome> {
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
    for (flag, path) in [("--out", &args.out), ("--plot", &args.plot)] {
        if let Some(path) = path {
            crate::output::check_file_target(path, flag)?;
        }
    }
    let threads = super::checked_threads(args.threads)?;
    let outcome = run_sweep(&spec, threads)?;
    if let Some(path) = &args.plot {
        let mut figure = crate::sweep::study_figure(&spec, &outcome);
        figure.log_y = args.log_y;
        crate::report::plots::save(&figure, path, "--plot")?;
    }
    let bytes = csv_bytes(&outcome.header, &outcome.rows)?;
    match &args.out {
        Some(path) => write_file(path, &bytes, "--out")?,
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

/// Serialises rows with a header to CSV bytes (the sweep's columns depend on its vehicles).
fn csv_bytes(header: &[String], rows: &[Vec<String>]) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(header)?;
    for row in rows {
        writer.write_record(row)?;
    }
    writer.into_inner().context("cannot finish CSV")
}
