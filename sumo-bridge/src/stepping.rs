//! Collecting crossings from a simulation stepped one step at a time (TraCI or libsumo): the
//! loops' vehicle data after each step, deduplicated as docs/sumo-notes.md says, on one clock.

use crate::detectors::Detector;
use crate::error::Result;
use crate::traci::LoopVehicle;
use crate::vtypes::{vclass_defaults, VType};
use crate::{Cancel, Crossing};
use std::collections::{BTreeMap, HashMap, HashSet};

/// What one step tells.
#[derive(Debug, Clone, Default)]
pub struct StepData {
    /// The simulation time after the step (s).
    pub time: f64,
    /// Vehicles still running or yet to depart; 0 when the day is over.
    pub min_expected: i32,
    /// Each loop's LAST_STEP_VEHICLE_DATA.
    pub loops: Vec<(String, Vec<LoopVehicle>)>,
}

/// A simulation that can be stepped and asked about its vehicles.
pub trait Stepper {
    /// The simulation step length (s).
    fn delta_t(&mut self) -> Result<f64>;
    /// Advances one step and tells the clock and the loops' vehicles after it.
    fn step(&mut self) -> Result<StepData>;
    /// A vehicle's current speed (m/s).
    fn vehicle_speed(&mut self, id: &str) -> Result<f64>;
    /// A vType's vClass, mass and length as SUMO has them ([`vtype_with_defaults`]).
    fn vtype(&mut self, id: &str) -> Result<VType>;
}

/// A vType as SUMO reports it, with SUMO's vClass default mass where it gives none.
pub fn vtype_with_defaults(id: &str, vclass: String, mass: f64, length_m: f64) -> VType {
    let (default_mass, _) = vclass_defaults(&vclass);
    VType {
        id: id.to_string(),
        mass_kg: if mass > 0.0 { mass } else { default_mass },
        length_m,
        gui_shape: None,
        vclass,
    }
}

/// Steps to the end of the day (or `end_s`) and returns the crossings at the detectors: one per
/// (site, vehicle, pass), deduplicated by (loop, vehicle, entry time), on the output-file clock
/// (entry times of stepped clients are one step later, docs/sumo-notes.md, except a lane
/// change onto a loop: SUMO gives that one at the step's start, the file's time). Stops with
/// [`crate::BridgeError::Cancelled`] at the first step after `cancel` is cancelled.
///
/// Lane changes on a site: SUMO moves a vehicle first and changes its lane after, so its front
/// reached the site on the lane it left. That step's data has the vehicle leaving the old
/// lane's loop at the step's time and entering the new lane's loop at the step's start; the
/// second record is the same pass, not a crossing (whenever the change happens while the
/// vehicle is on the loop, a queue standing on it included).
pub fn collect_crossings(
    sim: &mut dyn Stepper,
    detectors: &[Detector],
    end_s: f64,
    cancel: &Cancel,
) -> Result<Vec<Crossing>> {
    let step = sim.delta_t()?;
    let by_id: HashMap<&str, &Detector> = detectors.iter().map(|d| (d.id.as_str(), d)).collect();
    let mut seen: HashSet<(String, String, u64)> = HashSet::new();
    let mut vtypes: BTreeMap<String, VType> = BTreeMap::new();
    let mut out = Vec::new();
    loop {
        cancel.check()?;
        let data = sim.step()?;
        // (site, vehicle, loop) of the vehicles that left a loop at this step's time.
        let left_now: HashSet<(&str, &str, &str)> = data
            .loops
            .iter()
            .filter_map(|(loop_id, vehicles)| by_id.get(loop_id.as_str()).map(|d| (d, vehicles)))
            .flat_map(|(d, vehicles)| {
                vehicles
                    .iter()
                    .filter(|v| (v.leave_s - data.time).abs() < 1e-9)
                    .map(move |v| (d.site.as_str(), v.id.as_str(), d.id.as_str()))
            })
            .collect();
        // On the loop at the step's start: moved onto its lane there (a lane change), not
        // driven onto the loop during the step. SUMO gives that entry on the output-file clock.
        let on_at_start = |v: &LoopVehicle| (v.entry_s - (data.time - step)).abs() < 1e-9;
        let lane_change = |detector: &Detector, v: &LoopVehicle| {
            on_at_start(v)
                && left_now.iter().any(|&(site, id, other)| {
                    site == detector.site && id == v.id && other != detector.id
                })
        };
        let mut found = Vec::new();
        for (loop_id, vehicles) in &data.loops {
            let Some(detector) = by_id.get(loop_id.as_str()) else {
                continue;
            };
            for v in vehicles {
                if seen.insert((detector.id.clone(), v.id.clone(), v.entry_s.to_bits()))
                    && !lane_change(detector, v)
                {
                    found.push((*detector, v.clone()));
                }
            }
        }
        for (detector, v) in found {
            let time_s = if on_at_start(&v) {
                v.entry_s
            } else {
                v.entry_s - step
            };
            let speed_mps = sim.vehicle_speed(&v.id)?;
            if !vtypes.contains_key(&v.vtype) {
                let vt = sim.vtype(&v.vtype)?;
                vtypes.insert(v.vtype.clone(), vt);
            }
            let vt = &vtypes[&v.vtype];
            out.push(Crossing {
                site: detector.site.clone(),
                lane: detector.lane.clone(),
                vehicle_id: v.id.clone(),
                vtype: v.vtype.clone(),
                vclass: vt.vclass.clone(),
                gui_shape: None,
                mass_kg: vt.mass_kg,
                length_m: v.length_m,
                speed_mps,
                time_s,
            });
        }
        if data.min_expected <= 0 || data.time >= end_s {
            break;
        }
    }
    out.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BridgeError;

    /// A simulation that never ends and cancels the run at its third step.
    struct Endless {
        steps: u32,
        cancel: Cancel,
    }

    impl Stepper for Endless {
        fn delta_t(&mut self) -> Result<f64> {
            Ok(1.0)
        }
        fn step(&mut self) -> Result<StepData> {
            self.steps += 1;
            if self.steps == 3 {
                self.cancel.cancel();
            }
            Ok(StepData {
                time: f64::from(self.steps),
                min_expected: 1,
                loops: Vec::new(),
            })
        }
        fn vehicle_speed(&mut self, _: &str) -> Result<f64> {
            Ok(0.0)
        }
        fn vtype(&mut self, id: &str) -> Result<VType> {
            Ok(vtype_with_defaults(id, "passenger".into(), 0.0, 5.0))
        }
    }

    /// Steps through recorded loop data, one entry a step.
    struct Recorded(Vec<StepData>);

    impl Stepper for Recorded {
        fn delta_t(&mut self) -> Result<f64> {
            Ok(1.0)
        }
        fn step(&mut self) -> Result<StepData> {
            Ok(self.0.remove(0))
        }
        fn vehicle_speed(&mut self, _: &str) -> Result<f64> {
            Ok(9.313433)
        }
        fn vtype(&mut self, id: &str) -> Result<VType> {
            Ok(vtype_with_defaults(id, "passenger".into(), 0.0, 5.0))
        }
    }

    /// A car of the Bologna Pasubio scenario (seed 42) that changes from lane 8_3 to 8_2 while
    /// it stands on both lanes' loops (sites of their own): SUMO's instant loops say enter
    /// 1236.881102 on 8_3, then leave 8_3 and enter 8_2 at 1237.0.
    #[test]
    fn a_lane_change_onto_a_site_is_on_the_loops_clock() {
        let car = |entry_s, leave_s| LoopVehicle {
            id: "Pertini_22_393".into(),
            length_m: 5.0,
            entry_s,
            leave_s,
            vtype: "passenger3".into(),
        };
        let step = |time, loops| StepData {
            time,
            min_expected: 1,
            loops,
        };
        let mut sim = Recorded(vec![
            step(
                1238.0,
                vec![
                    ("l2".into(), vec![car(1237.0, -1.0)]),
                    ("l3".into(), vec![car(1237.881102, 1238.0)]),
                ],
            ),
            step(1239.0, vec![("l2".into(), vec![car(1237.0, 1238.325186)])]),
        ]);
        let site = |lane: &str| Detector {
            id: lane.into(),
            site: lane.into(),
            lane: lane.into(),
            pos_m: 1.7,
        };
        let got = collect_crossings(&mut sim, &[site("l2"), site("l3")], 1239.0, &Cancel::new())
            .expect("crossings");
        let times: Vec<(&str, f64)> = got.iter().map(|c| (c.site.as_str(), c.time_s)).collect();
        assert_eq!(times.len(), 2, "{times:?}");
        assert_eq!(times[0].0, "l3");
        assert!((times[0].1 - 1236.881102).abs() < 1e-9, "{times:?}");
        assert_eq!(times[1], ("l2", 1237.0));
    }

    #[test]
    fn a_cancelled_run_stops_at_the_next_step() {
        let cancel = Cancel::new();
        let mut sim = Endless {
            steps: 0,
            cancel: cancel.clone(),
        };
        let result = collect_crossings(&mut sim, &[], f64::INFINITY, &cancel);
        assert!(matches!(result, Err(BridgeError::Cancelled)), "{result:?}");
        assert_eq!(sim.steps, 3);
    }
}
