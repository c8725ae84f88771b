//! Crossings from `instantInductionLoop` output (docs/sumo-notes.md: one element per event, in event
//! order; a lane change on the loop gives a leave without occupancy on the old lane and an enter
//! at the same time on the new one, with or without a gap).

use crate::detectors::Detector;
use crate::error::Result;
use crate::vtypes::{default_vtype, VType};
use crate::xml::{for_each_element, xml_error};
use crate::Crossing;
use std::collections::{BTreeMap, HashMap};
use std::io::BufRead;
use std::path::Path;

/// Reads the crossings of an instant-loop output stream: one per (site, vehicle, pass), at the
/// first lane the vehicle entered, with the time and speed SUMO interpolated at the loop.
pub fn read_instant_output<R: BufRead>(
    source: R,
    file: &Path,
    detectors: &[Detector],
    vtypes: &BTreeMap<String, VType>,
) -> Result<Vec<Crossing>> {
    let by_id: HashMap<&str, &Detector> = detectors.iter().map(|d| (d.id.as_str(), d)).collect();
    // (site, vehicle) → the time of a leave without occupancy (a lane change on the loop).
    let mut changing: HashMap<(String, String), f64> = HashMap::new();
    let mut out = Vec::new();
    let fallback = default_vtype();
    for_each_element(source, file, &["instantOut"], &mut |e| {
        let id = e.require("id", file)?;
        let Some(detector) = by_id.get(id) else {
            return Ok(()); // another detector of the user's
        };
        let vehicle = e.require("vehID", file)?.to_string();
        let time = e
            .number("time", file)?
            .ok_or_else(|| xml_error(file, e.line, "<instantOut> without a time"))?;
        let key = (detector.site.clone(), vehicle.clone());
        match e.require("state", file)? {
            "leave" => {
                if e.get("occupancy").is_none() {
                    changing.insert(key, time);
                }
            }
            "enter" => {
                // A lane change on the loop: the leave without occupancy on the old lane and
                // this enter at the same time are one pass (the enter may carry a gap: to the
                // last vehicle this lane's loop saw).
                let continued = changing
                    .remove(&key)
                    .is_some_and(|t| (t - time).abs() < 1e-6);
                if continued {
                    return Ok(());
                }
                let speed = e
                    .number("speed", file)?
                    .ok_or_else(|| xml_error(file, e.line, "<instantOut> without a speed"))?;
                let type_id = e.get("type").unwrap_or("DEFAULT_VEHTYPE").to_string();
                let vtype = vtypes.get(&type_id).unwrap_or(&fallback);
                out.push(Crossing {
                    site: detector.site.clone(),
                    lane: detector.lane.clone(),
                    vehicle_id: vehicle,
                    vtype: type_id,
                    vclass: vtype.vclass.clone(),
                    gui_shape: vtype.gui_shape.clone(),
                    mass_kg: vtype.mass_kg,
                    length_m: e.number("length", file)?.unwrap_or(vtype.length_m),
                    speed_mps: speed,
                    time_s: time,
                });
            }
            "stay" => {}
            other => {
                return Err(xml_error(
                    file,
                    e.line,
                    format!("state `{other}`: expected enter, stay or leave"),
                ))
            }
        }
        Ok(())
    })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detector(lane: &str) -> Detector {
        Detector {
            id: format!("bump_gate_{lane}"),
            site: "gate".into(),
            lane: lane.into(),
            pos_m: 40.0,
        }
    }

    const OUTPUT: &str = r#"<instantE1>
<instantOut id="bump_gate_in_0" time="2.67" state="enter" vehID="car.0" speed="2.21" length="4.50" type="car" gap="3.0"/>
<instantOut id="bump_gate_in_0" time="3.00" state="stay" vehID="car.0" speed="2.21" length="4.50" type="car"/>
<instantOut id="bump_gate_in_0" time="4.00" state="leave" vehID="car.0" speed="2.25" length="4.50" type="car"/>
<instantOut id="bump_gate_in_1" time="4.00" state="enter" vehID="car.0" speed="2.25" length="4.50" type="car" gap="1.3"/>
<instantOut id="bump_gate_in_1" time="6.10" state="leave" vehID="car.0" speed="2.3" length="4.50" type="car" occupancy="2.1"/>
<instantOut id="other" time="7.00" state="enter" vehID="x" speed="9" length="4.50" type="car"/>
<instantOut id="bump_gate_in_1" time="9.50" state="enter" vehID="bus.1" speed="2.0" length="12" type="bus" gap="1.0"/>
</instantE1>"#;

    #[test]
    fn one_crossing_per_vehicle_pass_with_lane_changes_merged() {
        let vtypes = BTreeMap::from([(
            "bus".to_string(),
            VType {
                id: "bus".into(),
                vclass: "bus".into(),
                mass_kg: 12000.0,
                length_m: 12.0,
                gui_shape: None,
            },
        )]);
        let ds = [detector("in_0"), detector("in_1")];
        let got =
            read_instant_output(OUTPUT.as_bytes(), Path::new("instant.xml"), &ds, &vtypes).unwrap();
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(
            (got[0].lane.as_str(), got[0].time_s, got[0].speed_mps),
            ("in_0", 2.67, 2.21)
        );
        assert_eq!(got[0].vclass, "passenger");
        assert_eq!((got[1].vclass.as_str(), got[1].mass_kg), ("bus", 12000.0));
    }

    #[test]
    fn malformed_output_names_the_line() {
        let bad = "<instantE1>\n<instantOut id=\"bump_gate_in_0\" time=\"x\" state=\"enter\" vehID=\"a\" speed=\"1\"/>\n</instantE1>";
        let err = read_instant_output(
            bad.as_bytes(),
            Path::new("i.xml"),
            &[detector("in_0")],
            &BTreeMap::new(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("i.xml, line 2"), "{err}");
        let truncated = "<instantE1>\n<instantOut id=\"bump_gate_in_0\" time=\"1\" state=\"enter\" vehID=\"a\" speed=\"1\"/>\n</other>";
        assert!(read_instant_output(
            truncated.as_bytes(),
            Path::new("i.xml"),
            &[detector("in_0")],
            &BTreeMap::new()
        )
        .is_err());
    }
}
