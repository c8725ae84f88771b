//! Vehicle types from SUMO route or additional files: vClass, mass, length, guiShape, with
//! SUMO's defaults per vClass where a vType gives none (SUMO's mass excludes the driver).

use crate::error::Result;
use crate::xml::{for_each_element, open};
use std::collections::BTreeMap;
use std::path::Path;

/// One vehicle type.
#[derive(Debug, Clone, PartialEq)]
pub struct VType {
    /// The vType's id in the route file.
    pub id: String,
    /// Its SUMO vClass (`passenger` where it gives none): it picks the vehicle model unless a
    /// scenario maps the vType (docs/model.md §3.1).
    pub vclass: String,
    /// Its `mass` (kg, without the driver), or the vClass default ([`vclass_defaults`]).
    pub mass_kg: f64,
    /// Its `length`, bumper to bumper (m), or the vClass default.
    pub length_m: f64,
    /// Its `guiShape` (`passenger/sedan`, ...), if it sets one.
    pub gui_shape: Option<String>,
}

/// SUMO 1.28.0's default (mass kg, length m) of a vClass.
pub fn vclass_defaults(vclass: &str) -> (f64, f64) {
    match vclass {
        "delivery" => (5000.0, 6.5),
        "truck" => (4500.0, 7.1),
        "trailer" => (13000.0, 16.5),
        "bus" => (12000.0, 12.0),
        "coach" => (25000.0, 14.0),
        "motorcycle" => (200.0, 2.2),
        "moped" => (80.0, 2.1),
        "bicycle" => (10.0, 1.6),
        "pedestrian" => (70.0, 0.215),
        _ => (1500.0, 5.0),
    }
}

/// SUMO's built-in type of vehicles that name none.
pub fn default_vtype() -> VType {
    VType {
        id: "DEFAULT_VEHTYPE".into(),
        vclass: "passenger".into(),
        mass_kg: 1500.0,
        length_m: 5.0,
        gui_shape: None,
    }
}

/// The vTypes of the given files, by id.
pub fn read_vtypes(files: &[&Path]) -> Result<BTreeMap<String, VType>> {
    let mut out = BTreeMap::from([("DEFAULT_VEHTYPE".to_string(), default_vtype())]);
    for &path in files {
        for_each_element(open(path)?, path, &["vType"], &mut |e| {
            let id = e.require("id", path)?.to_string();
            let vclass = e.get("vClass").unwrap_or("passenger").to_string();
            let (mass, length) = vclass_defaults(&vclass);
            out.insert(
                id.clone(),
                VType {
                    id,
                    mass_kg: e.number("mass", path)?.unwrap_or(mass),
                    length_m: e.number("length", path)?.unwrap_or(length),
                    gui_shape: e.get("guiShape").map(String::from),
                    vclass,
                },
            );
            Ok(())
        })?;
    }
    Ok(out)
}
