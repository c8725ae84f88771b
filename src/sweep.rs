//! `bumpyield sweep`: a grid of crossings run in parallel, one CSV row per point, in grid order
//! whatever the thread count.

use crate::output::num;
use crate::report::crossing::CrossingReport;
use crate::scenario::inputs::{set_design_key, NamedDesign};
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::{simulate_crossing, CrossingOptions, HarvesterState, Tyre, Vehicle};
use rayon::prelude::*;
use toml::Value;

/// A swept design key and its values.
#[derive(Debug, Clone)]
pub struct Param {
    pub key: String,
    pub values: Vec<Value>,
}

/// Parses `key=values` (values as in `--speeds`, without units, or `true,false`).
pub fn parse_param(text: &str) -> Result<Param> {
    let (key, values) = text
        .split_once('=')
        .ok_or_else(|| anyhow!("--param `{text}`: expected KEY=VALUES, e.g. r_o=5..500:log20"))?;
    let key = key.trim().to_string();
    let tokens: Vec<&str> = values.split(',').map(str::trim).collect();
    let values = if tokens.iter().all(|t| *t == "true" || *t == "false") {
        tokens
            .iter()
            .map(|t| Value::Boolean(*t == "true"))
            .collect()
    } else {
        let plain = |u: &str| u.is_empty().then_some(1.0);
        crate::units::parse_values(values, &plain)
            .with_context(|| format!("--param {key}"))?
            .into_iter()
            .map(Value::Float)
            .collect()
    };
    Ok(Param { key, values })
}

/// Everything a sweep crosses with everything else.
pub struct SweepSpec {
    pub vehicles: Vec<Vehicle>,
    pub designs: Vec<NamedDesign>,
    pub tyres: Vec<Tyre>,
    pub speeds: Vec<f64>,
    pub params: Vec<Param>,
    pub options: CrossingOptions,
}

/// The sweep's table and the reports behind its rows.
pub struct SweepOutcome {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
    pub reports: Vec<CrossingReport>,
    /// The swept parameters' values of each report, as in its row.
    pub report_params: Vec<Vec<String>>,
    pub failures: Vec<String>,
}

/// One design variant: a base design with the swept keys set.
struct Variant {
    label: String,
    design: bumpyield_core::HarvesterDesign,
    param_cells: Vec<String>,
}

fn variants(spec: &SweepSpec) -> Result<Vec<Variant>> {
    let mut out = Vec::new();
    for base in &spec.designs {
        let mut partial = vec![Variant {
            label: base.label.clone(),
            design: base.design.clone(),
            param_cells: vec![],
        }];
        for param in &spec.params {
            if partial.len().saturating_mul(param.values.len()) > MAX_SWEEP_POINTS {
                bail!("--param: the parameter grid has more than {MAX_SWEEP_POINTS} designs");
            }
            let mut next = Vec::new();
            for v in &partial {
                for value in &param.values {
                    let design = set_design_key(&v.design, &param.key, value.clone())?;
                    let mut cells = v.param_cells.clone();
                    cells.push(match value {
                        Value::Float(f) => num(*f),
                        other => other.to_string(),
                    });
                    next.push(Variant {
                        label: v.label.clone(),
                        design,
                        param_cells: cells,
                    });
                }
            }
            partial = next;
        }
        out.extend(partial);
    }
    Ok(out)
}

/// Most crossings one sweep runs (about an hour on one core).
const MAX_SWEEP_POINTS: usize = 1_000_000;

pub fn run_sweep(spec: &SweepSpec, threads: Option<usize>) -> Result<SweepOutcome> {
    if spec.speeds.is_empty() {
        bail!("--speeds: no speeds to sweep");
    }
    for &speed in &spec.speeds {
        crate::units::check_crossing_speed(speed, "--speeds")?;
    }
    let variants = variants(spec)?;
    let grid = spec.vehicles.len() * variants.len() * spec.tyres.len() * spec.speeds.len();
    if grid > MAX_SWEEP_POINTS {
        bail!("the sweep has {grid} points (vehicles × designs × parameter values × tyres × speeds), at most {MAX_SWEEP_POINTS}");
    }
    let mut points = Vec::new();
    for vehicle in &spec.vehicles {
        for variant in &variants {
            for &tyre in &spec.tyres {
                for &speed in &spec.speeds {
                    points.push((vehicle, variant, tyre, speed));
                }
            }
        }
    }
    let simulate = || -> Vec<Result<CrossingReport, String>> {
        points
            .par_iter()
            .map(|&(vehicle, variant, tyre, speed)| {
                let start = HarvesterState::at_rest(&variant.design);
                simulate_crossing(&variant.design, vehicle, speed, tyre, &start, &spec.options)
                    .map(|r| {
                        CrossingReport::new(
                            vehicle,
                            &variant.label,
                            &variant.design,
                            tyre,
                            speed,
                            &spec.options,
                            r,
                        )
                    })
                    .map_err(|e| {
                        format!("{} at {speed:.3} m/s ({}): {e}", vehicle.name, tyre.name())
                    })
            })
            .collect()
    };
    let results = crate::batch::on_threads(threads, simulate)?;
    let axles = spec
        .vehicles
        .iter()
        .map(|v| v.axles.len())
        .max()
        .unwrap_or(1);
    let mut header: Vec<String> = spec.params.iter().map(|p| p.key.clone()).collect();
    let columns: Vec<String> = results
        .iter()
        .find_map(|r| r.as_ref().ok())
        .map(|r| r.flat(axles).into_iter().map(|(k, _)| k).collect())
        .unwrap_or_else(|| {
            ["vehicle", "design", "tyre", "speed_mps"]
                .map(String::from)
                .to_vec()
        });
    header.extend(columns.iter().cloned());
    header.push("error".into());
    let mut outcome = SweepOutcome {
        header,
        rows: vec![],
        reports: vec![],
        report_params: vec![],
        failures: vec![],
    };
    for (&(vehicle, variant, tyre, speed), result) in points.iter().zip(results) {
        let mut row = variant.param_cells.clone();
        match result {
            Ok(report) => {
                row.extend(report.flat(axles).into_iter().map(|(_, v)| v));
                row.push(String::new());
                outcome.reports.push(report);
                outcome.report_params.push(variant.param_cells.clone());
            }
            Err(message) => {
                row.extend(columns.iter().map(|c| match c.as_str() {
                    "vehicle" => vehicle.name.clone(),
                    "design" => variant.label.clone(),
                    "tyre" => tyre.name().to_string(),
                    "speed_mps" => num(speed),
                    _ => String::new(),
                }));
                row.push(message.clone());
                outcome.failures.push(message);
            }
        }
        outcome.rows.push(row);
    }
    Ok(outcome)
}

/// The study's picture: energy and peak power against the swept speed, or against the swept
/// parameter when there is one speed; one series per combination of everything else, named by
/// what varies; the title names what is held fixed.
pub fn study_figure(spec: &SweepSpec, outcome: &SweepOutcome) -> crate::report::plots::StudyFigure {
    let swept_param = (spec.speeds.len() == 1)
        .then(|| spec.params.iter().position(|p| p.values.len() > 1))
        .flatten();
    let mut series: Vec<(String, Vec<crate::report::plots::StudyPoint>)> = Vec::new();
    for (report, params) in outcome.reports.iter().zip(&outcome.report_params) {
        let mut label = Vec::new();
        if spec.vehicles.len() > 1 {
            label.push(report.vehicle.clone());
        }
        if spec.designs.len() > 1 {
            label.push(report.design.clone());
        }
        if spec.tyres.len() > 1 {
            label.push(format!("{} tyre", report.tyre));
        }
        for (i, (p, v)) in spec.params.iter().zip(params).enumerate() {
            if Some(i) != swept_param && p.values.len() > 1 {
                label.push(format!("{}={v}", p.key));
            }
        }
        let x = match swept_param {
            Some(i) => params[i].parse().unwrap_or(f64::NAN),
            None => report.speed_mph,
        };
        let label = if label.is_empty() {
            report.vehicle.clone()
        } else {
            label.join(", ")
        };
        let point = crate::report::plots::StudyPoint {
            x,
            energy_j: report.result.energy_load_j,
            peak_w: report.result.peak_power_gen_w,
        };
        match series.iter_mut().find(|(l, _)| *l == label) {
            Some((_, points)) => points.push(point),
            None => series.push((label, vec![point])),
        }
    }
    let (x_label, log_x) = match swept_param {
        Some(i) => {
            let key = &spec.params[i].key;
            let xs: Vec<f64> = spec.params[i]
                .values
                .iter()
                .filter_map(|v| v.as_float())
                .collect();
            let (lo, hi) = xs
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(*v), b.max(*v)));
            (
                format!("{key} ({})", design_key_unit(key)),
                lo > 0.0 && hi / lo >= 20.0,
            )
        }
        None => ("crossing speed (mph)".to_string(), false),
    };
    let mut title = format!(
        "Energy to the load and peak generated power per crossing ({} points)",
        outcome.reports.len()
    );
    let fixed = fixed_inputs(spec, outcome);
    if !fixed.is_empty() {
        title = format!("{title}\n{fixed}");
    }
    crate::report::plots::StudyFigure {
        title,
        x_label,
        log_x,
        log_y: false,
        series,
    }
}

/// The inputs a study holds fixed, in words: "class-d at 5.0 mph (8.0 km/h) over thesis (mmr),
/// disc tyre, i_f=0.002".
fn fixed_inputs(spec: &SweepSpec, outcome: &SweepOutcome) -> String {
    let mut head = Vec::new();
    if let [vehicle] = &spec.vehicles[..] {
        head.push(vehicle.name.clone());
    }
    if let [speed] = spec.speeds[..] {
        head.push(format!(
            "at {:.1} mph ({:.1} km/h)",
            speed / crate::units::MPH,
            speed / crate::units::KMH
        ));
    }
    if let [design] = &spec.designs[..] {
        let drives: std::collections::BTreeSet<&str> =
            outcome.reports.iter().map(|r| r.drive).collect();
        match drives.iter().collect::<Vec<_>>()[..] {
            [drive] => head.push(format!("over {} ({drive})", design.label)),
            _ => head.push(format!("over {}", design.label)),
        }
    }
    let mut parts = vec![head.join(" ")];
    if let [tyre] = spec.tyres[..] {
        parts.push(format!("{} tyre", tyre.name()));
    }
    for p in spec.params.iter().filter(|p| p.values.len() == 1) {
        let value = match &p.values[0] {
            Value::Float(f) => num(*f),
            other => other.to_string(),
        };
        parts.push(format!("{}={value}", p.key));
    }
    parts.retain(|p| !p.is_empty());
    parts.join(", ")
}

/// The unit of a design key (docs/model.md §2), for axis labels.
fn design_key_unit(key: &str) -> &'static str {
    match key {
        "m_b" => "kg",
        "k_b" => "N/m",
        "f_p" => "N",
        "s_max" | "r" => "m",
        "i_p" | "i_s" | "i_g" | "i_f" => "kg·m²",
        "k_e" => "V·s/rad",
        "k_t" => "N·m/A",
        "r_i" | "r_o" => "Ω",
        "c_g" | "c_c" => "N·s/m",
        k if k.starts_with("profile.") => "m",
        _ => "-",
    }
}
