//! Recorded crossings as a traffic source: a CSV with time_s, site, lane, vehicle_id, vehicle
//! (a vehicle of the scenario) or vclass (SUMO's, mapped by MODEL.md §3.1), speed_mps and an
//! optional mass_kg.

use crate::traffic::RecordedCrossing;
use anyhow::{anyhow, bail, Result};
use bumpyield_core::{vclass_model, VClassModel, Vehicle};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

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
    let mut reader = csv::Reader::from_path(path)
        .map_err(|e| anyhow!("cannot read recorded crossings {file}: {e}"))?;
    let columns: Vec<String> = reader
        .headers()
        .map_err(|e| anyhow!("{file}: cannot read the header: {e}"))?
        .iter()
        .map(String::from)
        .collect();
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
        if !(row.time_s.is_finite() && row.time_s >= 0.0) {
            return Err(at(format!(
                "time_s = {}: expected seconds since midnight, at least 0",
                row.time_s
            )));
        }
        if !(row.speed_mps.is_finite() && row.speed_mps > 0.0) {
            return Err(at(format!(
                "speed_mps = {}: expected a speed above 0 m/s",
                row.speed_mps
            )));
        }
        let (vehicle, label) = match (&row.vehicle, &row.vclass) {
            (Some(v), _) if !v.is_empty() => {
                if !vehicles.contains_key(v) {
                    return Err(at(format!(
                        "vehicle `{v}` is not a vehicle of the scenario"
                    )));
                }
                (Some(v.clone()), v.clone())
            }
            (_, Some(c)) if !c.is_empty() => match vclass_model(c) {
                Some(VClassModel::Library(name)) => (Some(name.to_string()), c.clone()),
                Some(VClassModel::NotSimulated) => (None, c.clone()),
                None => {
                    return Err(at(format!(
                        "vclass `{c}` has no vehicle model; give a `vehicle` column"
                    )))
                }
            },
            _ => return Err(at("expected a `vehicle` or a `vclass`".into())),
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
