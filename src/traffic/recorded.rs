//! Recorded crossings as a traffic source: a CSV with time_s, site, lane, vehicle_id, vehicle
//! (a vehicle of the scenario) or vclass (SUMO's, mapped by docs/model.md §3.1; a row gives one of
//! the two), speed_mps and an optional mass_kg.

use crate::traffic::vehicle_map::{by_vclass, Resolved};
use crate::traffic::RecordedCrossing;
use crate::units::{DAY_S, MAX_CROSSING_SPEED_MPS};
use anyhow::{anyhow, bail, Result};
use bumpyield_core::Vehicle;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The columns a recording may have.
const COLUMNS: &[&str] = &[
    "time_s",
    "site",
    "lane",
    "vehicle_id",
    "vehicle",
    "vclass",
    "speed_mps",
    "mass_kg",
];

#[derive(Deserialize)]
struct Row {
    time_s: f64,
    site: String,
    lane: String,
    vehicle_id: String,
    #[serde(default)]
    vehicle: Option<String>,
    #[serde(default)]
    vclass: Option<String>,
    speed_mps: f64,
    #[serde(default)]
    mass_kg: Option<f64>,
}

/// Crossings of a file, grouped by (site, lane), each group in time order. `lanes` lists the
/// scenario's (site, lane) pairs; `vehicles` its vehicle set.
pub fn read_recorded(
    path: &Path,
    lanes: &[(String, String)],
    vehicles: &BTreeMap<String, Vehicle>,
) -> Result<BTreeMap<(String, String), Vec<RecordedCrossing>>> {
    let file = path.display();
    crate::scenario::inputs::check_input_file(path, "recorded crossings", false)?;
    let mut reader = csv::Reader::from_path(path)
        .map_err(|e| anyhow!("cannot read recorded crossings {file}: {e}"))?;
    let columns: Vec<String> = reader
        .headers()
        .map_err(|e| anyhow!("{file}: cannot read the header: {e}"))?
        .iter()
        .map(String::from)
        .collect();
    if let Some(unknown) = columns.iter().find(|c| !COLUMNS.contains(&c.as_str())) {
        bail!(
            "{file}, line 1: unknown column `{unknown}`: expected {}",
            COLUMNS.join(", ")
        );
    }
    let mut out: BTreeMap<(String, String), Vec<RecordedCrossing>> = BTreeMap::new();
    for (i, record) in reader.deserialize::<Row>().enumerate() {
        let line = i + 2;
        let row =
            record.map_err(|e| anyhow!("{file}, line {line}: {}", csv_reason(&e, &columns)))?;
        let at = |what: String| anyhow!("{file}, line {line}: {what}");
        if !lanes.contains(&(row.site.clone(), row.lane.clone())) {
            return Err(at(format!(
                "no lane `{}` at site `{}` in the scenario",
                row.lane, row.site
            )));
        }
        if !(row.time_s.is_finite() && (0.0..DAY_S).contains(&row.time_s)) {
            return Err(at(format!(
                "time_s = {}: expected seconds since midnight, from 0 to under {DAY_S}",
                row.time_s
            )));
        }
        // Slower than the crossing range: counted as stopped on the bump by the batch.
        if !(row.speed_mps.is_finite() && (0.0..=MAX_CROSSING_SPEED_MPS).contains(&row.speed_mps)) {
            return Err(at(format!(
                "speed_mps = {}: expected a speed from 0 to {MAX_CROSSING_SPEED_MPS} m/s",
                row.speed_mps
            )));
        }
        let vehicle = row.vehicle.as_deref().filter(|v| !v.is_empty());
        let vclass = row.vclass.as_deref().filter(|c| !c.is_empty());
        let Resolved { vehicle, label } = match (vehicle, vclass) {
            (Some(v), Some(c)) => {
                return Err(at(format!(
                    "both `vehicle` (`{v}`) and `vclass` (`{c}`) are given: give one, the scenario's vehicle or SUMO's vehicle class"
                )))
            }
            (Some(v), None) => {
                if !vehicles.contains_key(v) {
                    return Err(at(format!(
                        "vehicle `{v}` is not a vehicle of the scenario"
                    )));
                }
                Resolved {
                    vehicle: Some(v.to_string()),
                    label: v.to_string(),
                }
            }
            (None, Some(c)) => by_vclass(c).map_err(|e| at(e.to_string()))?,
            (None, None) => return Err(at("expected a `vehicle` or a `vclass`".into())),
        };
        if let (Some(mass), Some(v)) = (row.mass_kg, &vehicle) {
            vehicles[v]
                .with_total_mass(mass)
                .map_err(|e| at(format!("mass_kg: {e}")))?;
        }
        out.entry((row.site, row.lane))
            .or_default()
            .push(RecordedCrossing {
                time_s: row.time_s,
                vehicle_id: row.vehicle_id,
                vehicle,
                label,
                speed_mps: row.speed_mps,
                mass_kg: row.mass_kg,
            });
    }
    for list in out.values_mut() {
        list.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    }
    if out.is_empty() {
        bail!("{file}: no crossings");
    }
    Ok(out)
}

/// A CSV error in words, naming the column where there is one.
fn csv_reason(e: &csv::Error, columns: &[String]) -> String {
    match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => {
            let column = err.field().and_then(|f| columns.get(f as usize));
            match (column, err.kind()) {
                (Some(c), csv::DeserializeErrorKind::ParseFloat(_)) => {
                    format!("column `{c}`: expected a number")
                }
                (Some(c), _) => format!("column `{c}`: {err}"),
                (None, _) => err.to_string(),
            }
        }
        _ => e.to_string(),
    }
}
