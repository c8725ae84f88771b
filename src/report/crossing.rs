//! What a crossing reports: the JSON object of `bumpyield crossing --json`, the readable table,
//! and the flat CSV row of `bumpyield sweep`.

use crate::report::style::percent;
use crate::units::{KMH, MPH};
use bumpyield_core::{CrossingOptions, CrossingResult, HarvesterDesign, Tyre, Vehicle};
use serde::Serialize;
use serde_json::{Map, Value};
use std::fmt::Write;

/// One crossing with the inputs that produced it, every default included.
#[derive(Debug, Clone, Serialize)]
pub struct CrossingReport {
    pub vehicle: String,
    pub design: String,
    pub drive: &'static str,
    pub tyre: &'static str,
    pub speed_mps: f64,
    pub speed_kmh: f64,
    pub speed_mph: f64,
    pub rtol: f64,
    #[serde(flatten)]
    pub result: CrossingResult,
    /// Balance residual relative to the work done on the cover.
    pub balance_relative: f64,
    /// Share of the work done on the cover (tyres + gravity) that reaches the load: the figure
    /// of merit of docs/model.md §7.
    pub load_share_of_cover_work: f64,
}

impl CrossingReport {
    pub fn new(
        vehicle: &Vehicle,
        design_label: &str,
        design: &HarvesterDesign,
        tyre: Tyre,
        speed_mps: f64,
        options: &CrossingOptions,
        result: CrossingResult,
    ) -> Self {
        let cover_work = result.tyre_work_j + result.gravity_work_j;
        let scale = cover_work.abs().max(1.0);
        Self {
            vehicle: vehicle.name.clone(),
            design: design_label.to_string(),
            drive: if design.mmr { "mmr" } else { "direct" },
            tyre: tyre.name(),
            speed_mps,
            speed_kmh: speed_mps / KMH,
            speed_mph: speed_mps / MPH,
            rtol: options.rtol,
            balance_relative: result.balance_residual_j / scale,
            load_share_of_cover_work: if cover_work > 0.0 {
                result.energy_load_j / cover_work
            } else {
                0.0
            },
            result,
        }
    }

    /// A short readable table.
    pub fn table(&self) -> String {
        let r = &self.result;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{} over design {} ({}), {} tyre, {:.3} m/s ({:.2} km/h, {:.2} mph)",
            self.vehicle,
            self.design,
            self.drive,
            self.tyre,
            self.speed_mps,
            self.speed_kmh,
            self.speed_mph
        );
        let forces: Vec<String> = r
            .peak_tyre_force_n
            .iter()
            .map(|f| format!("{f:.0}"))
            .collect();
        let rows: [(&str, String); 17] = [
            ("energy to load", format!("{:.2} J", r.energy_load_j)),
            ("energy generated", format!("{:.2} J", r.energy_gen_j)),
            (
                "peak power to load",
                format!("{:.1} W", r.peak_power_load_w),
            ),
            (
                "peak power generated",
                format!("{:.1} W", r.peak_power_gen_w),
            ),
            ("work of tyres on cover", format!("{:.2} J", r.tyre_work_j)),
            (
                "share reaching the load",
                percent(self.load_share_of_cover_work),
            ),
            ("impact loss", format!("{:.2} J", r.impact_loss_j)),
            (
                "max stroke",
                format!(
                    "{:.4} m{}",
                    r.max_stroke_m,
                    if r.bottomed_out {
                        " (bottomed out)"
                    } else {
                        ""
                    }
                ),
            ),
            (
                "peak body acceleration",
                format!("{:.3} g", r.peak_body_accel_g),
            ),
            // ISO 2631-1 at the driver's seat, Wk-weighted.
            ("seat Wk peak", format!("{:.3} m/s²", r.wk_peak_ms2)),
            ("seat MTVV (1 s RMS)", format!("{:.3} m/s²", r.mtvv_ms2)),
            ("seat VDV", format!("{:.3} m/s^1.75", r.vdv_ms175)),
            (
                "peak tyre force per axle",
                format!("{} N", forces.join(", ")),
            ),
            (
                "tyre lift-off",
                if r.liftoff { "yes".into() } else { "no".into() },
            ),
            ("duration", format!("{:.3} s", r.duration_s)),
            ("generator tail after", format!("{:.2} J", r.tail_gen_j)),
            (
                "energy balance residual",
                format!(
                    "{:.2e} J ({:.1e} of the cover work)",
                    r.balance_residual_j, self.balance_relative
                ),
            ),
        ];
        for (name, value) in rows {
            let _ = writeln!(out, "  {name:<26}{value}");
        }
        out
    }

    /// The report as flat (column, value) pairs; per-axle arrays become one column per axle,
    /// padded to `axles`, nested objects `parent_child` columns.
    pub fn flat(&self, axles: usize) -> Vec<(String, String)> {
        let mut out = Vec::new();
        if let Ok(Value::Object(map)) = serde_json::to_value(self) {
            flatten("", &map, axles, &mut out);
        }
        out
    }
}

fn flatten(prefix: &str, map: &Map<String, Value>, axles: usize, out: &mut Vec<(String, String)>) {
    for (key, value) in map {
        let name = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}_{key}")
        };
        match value {
            Value::Object(inner) => flatten(&name, inner, axles, out),
            Value::Array(items) => {
                let stem = name.strip_suffix("_n").unwrap_or(&name).to_string();
                for i in 0..axles {
                    let cell = items.get(i).map(scalar).unwrap_or_default();
                    out.push((format!("{stem}_axle{}_n", i + 1), cell));
                }
            }
            other => out.push((name, scalar(other))),
        }
    }
}

fn scalar(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => String::new(),
        other => other.to_string(),
    }
}
