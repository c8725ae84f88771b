//! One rule for every source: which vehicle of the scenario simulates a vehicle that a
//! recording or SUMO describes, and which row of the reports it lands in.
//!
//! Resolution: the vType id (`[sumo.vtypes]`), else its guiShape (`[sumo.gui_shapes]`, then the
//! library's own [`GUI_SHAPES`] table), else its vClass (docs/model.md §3.1). A recording names the scenario's vehicle (`vehicle` column) or a
//! vClass (`vclass` column). The label is the resolved vehicle's key, so the same vehicle lands
//! in the same row whatever its source; a vehicle that is counted but not simulated (a bicycle,
//! a pedestrian) is labelled with its vClass.

use anyhow::{bail, Result};
use bumpyield_core::{vclass_model, VClassModel};
use std::collections::BTreeMap;

/// The library's guiShapes (SUMO's names) and the vehicle of each: how a vType with
/// `vClass="ignoring"` (or any vClass) is simulated when the scenario maps neither its id nor
/// its shape. None: counted, not simulated.
pub const GUI_SHAPES: &[(&str, Option<&str>)] = &[
    ("passenger", Some("class-c")),
    ("passenger/sedan", Some("class-c")),
    ("passenger/hatchback", Some("class-a")),
    ("passenger/wagon", Some("class-d")),
    ("passenger/van", Some("class-e")),
    ("evehicle", Some("class-c")),
    ("delivery", Some("pickup")),
    ("truck", Some("class-f")),
    ("truck/semitrailer", Some("class-f")),
    ("truck/trailer", Some("class-f")),
    ("bus", Some("bus")),
    ("bus/coach", Some("bus")),
    ("bus/flexible", Some("bus")),
    ("bus/trolley", Some("bus")),
    ("motorcycle", Some("motorcycle")),
    ("moped", Some("motorcycle")),
    ("scooter", Some("motorcycle")),
    ("bicycle", None),
    ("pedestrian", None),
];

/// A vehicle as resolved: its key in the scenario's vehicle set (None: counted, not
/// simulated) and its label in the outputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resolved {
    pub vehicle: Option<String>,
    pub label: String,
}

impl Resolved {
    fn simulated(key: &str) -> Self {
        Self {
            vehicle: Some(key.to_string()),
            label: key.to_string(),
        }
    }
}

/// The scenario's own mapping, by vType id and by guiShape (both to vehicle keys).
#[derive(Debug, Clone, Default)]
pub struct VehicleMap {
    pub by_vtype: BTreeMap<String, String>,
    pub by_gui_shape: BTreeMap<String, String>,
}

/// What a source says of a vehicle.
pub struct Described<'a> {
    pub vtype: Option<&'a str>,
    pub gui_shape: Option<&'a str>,
    pub vclass: &'a str,
}

impl VehicleMap {
    /// Resolves a described vehicle; an error says what to add to the scenario.
    pub fn resolve(&self, d: &Described<'_>) -> Result<Resolved> {
        let chosen = d
            .vtype
            .and_then(|v| self.by_vtype.get(v))
            .or_else(|| d.gui_shape.and_then(|s| self.by_gui_shape.get(s)));
        if let Some(key) = chosen {
            return Ok(Resolved::simulated(key));
        }
        if let Some((shape, vehicle)) = d
            .gui_shape
            .and_then(|s| GUI_SHAPES.iter().find(|(name, _)| *name == s))
        {
            return Ok(match vehicle {
                Some(key) => Resolved::simulated(key),
                None => Resolved {
                    vehicle: None,
                    label: shape.to_string(),
                },
            });
        }
        by_vclass(d.vclass).or_else(|e| match d.vtype {
            Some(vtype) => bail!(
                "SUMO vType `{vtype}` (vClass `{}`, guiShape `{}`) has no vehicle model: map it in [sumo.vtypes] (by id) or [sumo.gui_shapes]",
                d.vclass,
                d.gui_shape.unwrap_or("none")
            ),
            None => Err(e),
        })
    }
}

/// vClasses that may pass a site but never drive over a speed bump's cover as a road vehicle:
/// counted, not simulated.
const NOT_ROAD_VEHICLES: &[&str] = &[
    "rail",
    "rail_urban",
    "rail_electric",
    "rail_fast",
    "tram",
    "ship",
    "cable_car",
    "subway",
    "aircraft",
    "wheelchair",
    "scooter",
    "container",
];

/// A vClass alone (docs/model.md §3.1).
pub fn by_vclass(vclass: &str) -> Result<Resolved> {
    if NOT_ROAD_VEHICLES.contains(&vclass) {
        return Ok(Resolved {
            vehicle: None,
            label: vclass.to_string(),
        });
    }
    match vclass_model(vclass) {
        Some(VClassModel::Library(name)) => Ok(Resolved::simulated(name)),
        Some(VClassModel::NotSimulated) => Ok(Resolved {
            vehicle: None,
            label: vclass.to_string(),
        }),
        None => bail!("vclass `{vclass}` has no vehicle model; give a `vehicle` column"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vehicle_gets_the_same_label_from_every_source() {
        let map = VehicleMap::default();
        let from_sumo = map
            .resolve(&Described {
                vtype: Some("car"),
                gui_shape: None,
                vclass: "passenger",
            })
            .expect("resolved");
        let from_recording = by_vclass("passenger").expect("resolved");
        assert_eq!(from_sumo, from_recording);
        assert_eq!(from_sumo.label, "class-c");
    }

    #[test]
    fn vtype_beats_gui_shape_beats_vclass() {
        let map = VehicleMap {
            by_vtype: BTreeMap::from([("van".into(), "pickup".into())]),
            by_gui_shape: BTreeMap::from([("passenger/van".into(), "class-e".into())]),
        };
        let ignoring = map
            .resolve(&Described {
                vtype: Some("ignoring1"),
                gui_shape: Some("passenger/wagon"),
                vclass: "ignoring",
            })
            .expect("by the library's guiShape table");
        assert_eq!(ignoring.label, "class-d");
        let resolve = |vtype| {
            map.resolve(&Described {
                vtype: Some(vtype),
                gui_shape: Some("passenger/van"),
                vclass: "passenger",
            })
            .expect("resolved")
            .label
        };
        assert_eq!(resolve("van"), "pickup");
        assert_eq!(resolve("other"), "class-e");
        let bike = map
            .resolve(&Described {
                vtype: None,
                gui_shape: None,
                vclass: "bicycle",
            })
            .expect("resolved");
        assert_eq!(bike.vehicle, None);
        let err = map
            .resolve(&Described {
                vtype: Some("odd1"),
                gui_shape: None,
                vclass: "custom1",
            })
            .expect_err("no model");
        assert!(err.to_string().contains("[sumo.vtypes]"), "{err}");
    }
}
