//! Pitch-plane vehicle models on N axles (docs/model.md §3) and the vehicle library of §3.1.

use crate::design::G;
use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// Most axles the solver's fixed-size state holds.
pub const MAX_AXLES: usize = 4;

/// One axle, both wheels lumped (docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axle {
    /// Offset from the centre of gravity, + forward (m).
    pub a: f64,
    /// Unsprung mass (kg).
    pub m_u: f64,
    /// Suspension stiffness, both wheels together (N/m).
    pub k_s: f64,
    /// Suspension damping, both wheels together (N·s/m).
    pub c_s: f64,
    /// Tyre stiffness, both wheels together (N/m).
    pub k_t: f64,
    /// Tyre damping, both wheels together (N·s/m; 0 in the library, and by default).
    #[serde(default)]
    pub c_t: f64,
}

/// A vehicle: sprung body in heave and pitch on `axles`, front axle first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Its name: a library name ([`VEHICLE_NAMES`]) or the scenario's, for messages and
    /// outputs.
    pub name: String,
    /// Sprung mass (kg).
    pub m_s: f64,
    /// Pitch inertia (kg·m²); unused with one axle.
    #[serde(default)]
    pub i_y: f64,
    /// Tyre radius (m).
    pub r_w: f64,
    /// The axles, front first (1 to [`MAX_AXLES`]).
    pub axles: Vec<Axle>,
    /// Where the driver sits, from the centre of gravity, + forward (m): the seat's vertical
    /// acceleration is z̈ + driver_x·θ̈ (ISO 2631-1 comfort). 0 without it (above the centre
    /// of gravity); a one-axle model has no pitch and takes 0 only.
    #[serde(default)]
    pub driver_x: f64,
}

/// Names of the library vehicles (docs/model.md §3.1).
pub const VEHICLE_NAMES: &[&str] = &[
    "thesis-quarter",
    "class-a",
    "class-c",
    "class-d",
    "class-e",
    "pickup",
    "bus",
    "class-f",
    "motorcycle",
];

/// The driver's seat of a library vehicle, from the centre of gravity, + forward (m). Not
/// measured values: where the body layout puts the driver's hip point (docs/model.md §3.1).
/// - Cars and the pickup: the hip point sits about half the wheelbase behind the front axle,
///   the centre of gravity of a front-engined car some 40 % of it: 0.3 m behind the centre of
///   gravity on these wheelbases (2.5–3.1 m).
/// - The bus: the driver sits in the front overhang, about 1.5 m ahead of the front axle
///   (a = 3.9 m).
/// - The truck (class-f): a cab-over tractor seats the driver above the front axle (a = 3.54 m).
/// - The motorcycle: the rider sits just behind the centre of gravity, 0.2 m.
/// - The quarter car has no pitch: 0.
fn library_driver_x(name: &str) -> f64 {
    match name {
        "class-a" | "class-c" | "class-d" | "class-e" | "pickup" => -0.3,
        "bus" => 5.4,
        "class-f" => 3.54,
        "motorcycle" => -0.2,
        _ => 0.0,
    }
}

fn axle(a: f64, m_u: f64, k_s: f64, c_s: f64, k_t: f64) -> Axle {
    Axle {
        a,
        m_u,
        k_s,
        c_s,
        k_t,
        c_t: 0.0,
    }
}

impl Vehicle {
    /// A library vehicle by name (docs/model.md §3.1).
    pub fn named(name: &str) -> Result<Self> {
        let (m_s, i_y, r_w, axles) = match name {
            "thesis-quarter" => (
                1527.0,
                0.0,
                0.32,
                vec![axle(0.0, 200.0, 60_000.0, 7_000.0, 440_000.0)],
            ),
            "class-a" => (
                1000.0,
                1500.0,
                0.29,
                vec![
                    axle(0.98, 75.0, 34_700.0, 2_800.0, 380_000.0),
                    axle(-1.52, 65.0, 22_200.0, 1_800.0, 380_000.0),
                ],
            ),
            "class-c" => (
                1280.0,
                2240.0,
                0.31,
                vec![
                    axle(1.08, 85.0, 43_700.0, 3_500.0, 400_000.0),
                    axle(-1.62, 75.0, 29_100.0, 2_300.0, 400_000.0),
                ],
            ),
            "class-d" => (
                1527.0,
                2980.0,
                0.32,
                vec![
                    axle(1.19, 100.0, 30_000.0, 3_500.0, 220_000.0),
                    axle(-1.64, 80.0, 30_000.0, 3_500.0, 220_000.0),
                ],
            ),
            "class-e" => (
                1780.0,
                3450.0,
                0.36,
                vec![
                    axle(1.26, 110.0, 60_400.0, 4_600.0, 480_000.0),
                    axle(-1.54, 105.0, 49_400.0, 3_800.0, 480_000.0),
                ],
            ),
            "pickup" => (
                1900.0,
                4500.0,
                0.38,
                vec![
                    axle(1.34, 140.0, 83_800.0, 4_800.0, 520_000.0),
                    axle(-1.77, 160.0, 63_200.0, 3_600.0, 520_000.0),
                ],
            ),
            "bus" => (
                10_200.0,
                84_000.0,
                0.50,
                vec![
                    axle(3.9, 700.0, 238_000.0, 14_600.0, 1_750_000.0),
                    axle(-2.1, 1_100.0, 442_000.0, 27_000.0, 3_500_000.0),
                ],
            ),
            "class-f" => (
                21_100.0,
                109_000.0,
                0.50,
                vec![
                    axle(3.54, 700.0, 400_000.0, 10_000.0, 1_750_000.0),
                    axle(-0.81, 1_100.0, 1_000_000.0, 15_000.0, 3_500_000.0),
                    axle(-2.11, 1_100.0, 1_000_000.0, 15_000.0, 3_500_000.0),
                ],
            ),
            "motorcycle" => (
                250.0,
                60.0,
                0.30,
                vec![
                    axle(0.70, 15.0, 20_000.0, 1_500.0, 150_000.0),
                    axle(-0.70, 20.0, 25_000.0, 2_000.0, 180_000.0),
                ],
            ),
            _ => {
                return Err(CoreError::UnknownName {
                    what: "vehicle",
                    name: name.to_string(),
                    known: VEHICLE_NAMES.join(", "),
                })
            }
        };
        Ok(Self {
            name: name.to_string(),
            m_s,
            i_y,
            r_w,
            axles,
            driver_x: library_driver_x(name),
        })
    }

    /// Total mass, sprung plus unsprung (kg).
    pub fn total_mass(&self) -> f64 {
        self.m_s + self.axles.iter().map(|a| a.m_u).sum::<f64>()
    }

    /// Distance from the front axle to the last one (m).
    pub fn wheelbase(&self) -> f64 {
        match (self.axles.first(), self.axles.last()) {
            (Some(front), Some(rear)) => front.a - rear.a,
            _ => 0.0,
        }
    }

    /// Static suspension loads P_i (N): P_i = k_si(δ₀ + a_i φ) with ΣP = m_s g and Σ a_i P_i = 0
    /// (docs/model.md §3; the lever rule for two axles, the spring-weighted split for more).
    pub fn static_suspension_loads(&self) -> Vec<f64> {
        let weight = self.m_s * G;
        if self.axles.len() == 1 {
            return vec![weight];
        }
        let (mut k, mut ka, mut kaa) = (0.0, 0.0, 0.0);
        for ax in &self.axles {
            k += ax.k_s;
            ka += ax.k_s * ax.a;
            kaa += ax.k_s * ax.a * ax.a;
        }
        // [k ka; ka kaa] [δ₀ φ]ᵀ = [m_s g, 0]ᵀ
        let det = k * kaa - ka * ka;
        let delta0 = weight * kaa / det;
        let phi = -weight * ka / det;
        self.axles
            .iter()
            .map(|ax| ax.k_s * (delta0 + ax.a * phi))
            .collect()
    }

    /// Static tyre loads W_i = P_i + m_ui g (N).
    pub fn static_tyre_loads(&self) -> Vec<f64> {
        self.static_suspension_loads()
            .iter()
            .zip(&self.axles)
            .map(|(p, ax)| p + ax.m_u * G)
            .collect()
    }

    /// Checks every parameter; the error names the key (axle keys as `axles[i].k_s`).
    pub fn validate(&self) -> Result<()> {
        if self.axles.is_empty() || self.axles.len() > MAX_AXLES {
            return Err(CoreError::AxleCount {
                name: self.name.clone(),
                count: self.axles.len(),
                max: MAX_AXLES,
            });
        }
        // Road vehicles, from a scooter's body to a loaded articulated truck, with room to spare:
        // a 1e-6 kg body or a 1e300 N/m spring is no vehicle, and would stall the solver.
        within(
            "m_s",
            self.m_s,
            5.0,
            6e4,
            "a sprung mass from 5 to 60 000 kg",
        )?;
        within("r_w", self.r_w, 0.1, 1.5, "a tyre radius from 0.1 to 1.5 m")?;
        if self.axles.len() > 1 {
            within(
                "i_y",
                self.i_y,
                1.0,
                1e7,
                "a pitch inertia from 1 to 1e7 kg·m²",
            )?;
        }
        for (i, ax) in self.axles.iter().enumerate() {
            let key = |k: &str| format!("axles[{i}].{k}");
            within(
                &key("m_u"),
                ax.m_u,
                1.0,
                5e3,
                "an unsprung mass from 1 to 5000 kg",
            )?;
            within(
                &key("k_s"),
                ax.k_s,
                1e2,
                1e8,
                "a stiffness from 100 to 1e8 N/m",
            )?;
            within(
                &key("k_t"),
                ax.k_t,
                1e3,
                1e8,
                "a stiffness from 1000 to 1e8 N/m",
            )?;
            non_negative(&key("c_s"), ax.c_s)?;
            non_negative(&key("c_t"), ax.c_t)?;
            within(
                &key("c_s"),
                ax.c_s,
                0.0,
                1e6,
                "a damping from 0 to 1e6 N·s/m",
            )?;
            within(
                &key("c_t"),
                ax.c_t,
                0.0,
                1e6,
                "a damping from 0 to 1e6 N·s/m",
            )?;
            if !(ax.a.is_finite() && ax.a.abs() <= 20.0) {
                return Err(bad(
                    &key("a"),
                    ax.a,
                    "an offset within 20 m of the centre of gravity",
                ));
            }
            if i > 0 && ax.a >= self.axles[i - 1].a {
                return Err(bad(
                    &key("a"),
                    ax.a,
                    "axles listed front first (a decreasing)",
                ));
            }
        }
        self.validate_driver_x()?;
        if self.axles.len() > 1 {
            let loads = self.static_suspension_loads();
            if let Some(i) = loads.iter().position(|&p| p <= 0.0) {
                return Err(bad(
                    &format!("axles[{i}].a"),
                    self.axles[i].a,
                    "axle offsets that put the centre of gravity between the axles",
                ));
            }
        }
        Ok(())
    }
}

impl Vehicle {
    /// The driver within the 20 m of the centre of gravity that the axles may span; a
    /// one-axle model, without pitch, has the driver above the centre of gravity.
    fn validate_driver_x(&self) -> Result<()> {
        let x = self.driver_x;
        if self.axles.len() == 1 && x != 0.0 {
            return Err(bad(
                "driver_x",
                x,
                "0 on a one-axle vehicle (it has no pitch)",
            ));
        }
        if !(x.is_finite() && x.abs() <= 20.0) {
            return Err(bad(
                "driver_x",
                x,
                "a seat within 20 m of the centre of gravity",
            ));
        }
        Ok(())
    }
}

fn within(key: &str, value: f64, lo: f64, hi: f64, expected: &'static str) -> Result<()> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(bad(key, value, expected))
    }
}

fn bad(key: &str, value: f64, expected: &'static str) -> CoreError {
    CoreError::InvalidParameter {
        what: "vehicle",
        key: key.to_string(),
        value,
        expected,
    }
}

fn non_negative(key: &str, value: f64) -> Result<()> {
    if value >= 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(bad(key, value, "a damping of at least 0 N·s/m"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_library_vehicle_is_valid() {
        for name in VEHICLE_NAMES {
            Vehicle::named(name)
                .and_then(|v| v.validate())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn truck_static_loads_balance_force_and_moment() {
        let truck = Vehicle::named("class-f").expect("library vehicle");
        let p = truck.static_suspension_loads();
        let force: f64 = p.iter().sum();
        let moment: f64 = p.iter().zip(&truck.axles).map(|(p, ax)| p * ax.a).sum();
        assert!((force - truck.m_s * G).abs() < 1e-6 * force);
        assert!(moment.abs() < 1e-6 * force);
        assert!(p.iter().all(|&p| p > 0.0));
        // The spring rule: the two rear axles have equal springs, so their deflections differ
        // only by the pitch; their loads are not simply equal halves.
        assert!((p[1] - p[2]).abs() > 1.0);
    }

    #[test]
    fn two_axle_loads_follow_the_lever_rule() {
        let car = Vehicle::named("class-d").expect("library vehicle");
        let p = car.static_suspension_loads();
        let front = car.m_s * G * 1.64 / (1.19 + 1.64);
        assert!((p[0] - front).abs() < 1e-6);
    }
}

/// What a SUMO vehicle class crosses the harvester as (docs/model.md §3.1's default mapping).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VClassModel {
    /// Simulated as this library vehicle.
    Library(&'static str),
    /// Counted, but too light to move the cover (bicycles, pedestrians).
    NotSimulated,
}

/// docs/model.md §3.1: passenger, private, taxi, evehicle, hov → class-c; delivery → pickup; truck,
/// trailer → class-f; bus, coach → bus; motorcycle, moped → motorcycle; bicycle and pedestrian
/// are not simulated. None for a vClass the mapping does not know.
pub fn vclass_model(vclass: &str) -> Option<VClassModel> {
    use VClassModel::{Library, NotSimulated};
    Some(match vclass {
        "passenger" | "private" | "taxi" | "evehicle" | "hov" => Library("class-c"),
        "delivery" => Library("pickup"),
        "truck" | "trailer" => Library("class-f"),
        "bus" | "coach" => Library("bus"),
        "motorcycle" | "moped" => Library("motorcycle"),
        "bicycle" | "pedestrian" => NotSimulated,
        _ => return None,
    })
}

impl Vehicle {
    /// The same vehicle with m_s and I_y scaled so that its total mass is `total_kg`
    /// (docs/model.md §3.1: a SUMO vType's mass).
    pub fn with_total_mass(&self, total_kg: f64) -> Result<Self> {
        let unsprung: f64 = self.axles.iter().map(|a| a.m_u).sum();
        if !(total_kg.is_finite() && total_kg > unsprung) {
            return Err(bad(
                "mass",
                total_kg,
                "a total mass above the unsprung masses",
            ));
        }
        let k = (total_kg - unsprung) / self.m_s;
        Ok(Self {
            m_s: self.m_s * k,
            i_y: self.i_y * k,
            ..self.clone()
        })
    }
}
