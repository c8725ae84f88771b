//! The harvester design of docs/model.md §2 and its derived, rack-side quantities.

use crate::error::{CoreError, Result};
use crate::profile::Profile;
use serde::{Deserialize, Serialize};

/// Standard gravity (docs/model.md: g = 9.81 m/s²).
pub const G: f64 = 9.81;

/// Every physical parameter of one harvester unit (docs/model.md §2), SI units, names as there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HarvesterDesign {
    /// Cover + connecting rod + racks, the translating mass (kg).
    pub m_b: f64,
    /// Total spring stiffness (N/m).
    pub k_b: f64,
    /// Spring preload at s = 0 (N).
    pub f_p: f64,
    /// Stroke to the bottom stop (m).
    pub s_max: f64,
    /// Pinion radius (m).
    pub r: f64,
    /// Gearbox ratio, generator turns per coupling-shaft turn.
    pub n: f64,
    /// Inertia of each pinion (kg·m²).
    pub i_p: f64,
    /// Coupling shaft + gearbox input inertia (kg·m²).
    pub i_s: f64,
    /// Generator rotor inertia (kg·m²).
    pub i_g: f64,
    /// Flywheel on the generator shaft (kg·m²).
    pub i_f: f64,
    /// Back-EMF constant (V·s/rad).
    pub k_e: f64,
    /// Torque constant (N·m/A).
    pub k_t: f64,
    /// Generator internal resistance (Ω).
    pub r_i: f64,
    /// External load (Ω).
    pub r_o: f64,
    /// Viscous loss on the generator side, seen at the rack (N·s/m).
    pub c_g: f64,
    /// Viscous loss on the cover guides (N·s/m).
    pub c_c: f64,
    /// Coefficient of restitution at the stops.
    pub e: f64,
    /// Mechanical motion rectifier (true) or direct drive (false).
    pub mmr: bool,
    /// Shape of the cover.
    pub profile: Profile,
}

/// Names of the shipped designs.
pub const DESIGN_NAMES: &[&str] = &["thesis", "thesis-direct"];

impl HarvesterDesign {
    /// The thesis prototype, docs/model.md §2's default column.
    pub fn thesis() -> Self {
        Self {
            m_b: 150.0,
            k_b: 130_000.0,
            f_p: 2_000.0,
            s_max: 0.0508,
            r: 0.0254,
            n: 50.0,
            i_p: 0.0,
            i_s: 0.0,
            i_g: 1.6e-4,
            i_f: 0.0,
            k_e: 0.10795,
            k_t: 0.10795,
            r_i: 10.0,
            r_o: 103.0,
            c_g: 0.0,
            c_c: 0.0,
            e: 0.0,
            mmr: true,
            profile: Profile::thesis(),
        }
    }

    /// A shipped design by name (`thesis`, `thesis-direct`).
    pub fn named(name: &str) -> Result<Self> {
        match name {
            "thesis" => Ok(Self::thesis()),
            "thesis-direct" => Ok(Self {
                mmr: false,
                ..Self::thesis()
            }),
            _ => Err(CoreError::UnknownName {
                what: "design",
                name: name.to_string(),
                known: DESIGN_NAMES.join(", "),
            }),
        }
    }

    /// The same design seen by a vehicle driving the other way (docs/model.md §5: l1 and l3 swap).
    pub fn mirrored(&self) -> Self {
        Self {
            profile: self.profile.mirrored(),
            ..self.clone()
        }
    }

    /// Pinion mass seen at the rack, M_p (docs/model.md §2: both pinions with MMR, one for direct drive).
    pub fn pinion_mass(&self) -> f64 {
        let pinions = if self.mmr { 2.0 } else { 1.0 };
        pinions * self.i_p / (self.r * self.r)
    }

    /// M_c = m_b + M_p, the cover side's mass (kg).
    pub fn cover_mass(&self) -> f64 {
        self.m_b + self.pinion_mass()
    }

    /// M_e = (I_s + n²(I_g + I_f)) / r², the generator side's mass seen at the rack (kg).
    pub fn generator_mass(&self) -> f64 {
        (self.i_s + self.n * self.n * (self.i_g + self.i_f)) / (self.r * self.r)
    }

    /// C_e = k_t k_e n² / (r² (R_i + R_o)), the electrical damping at the rack (N·s/m).
    pub fn electrical_damping(&self) -> f64 {
        self.k_t * self.k_e * self.n * self.n / (self.r * self.r * (self.r_i + self.r_o))
    }

    /// λ = (C_e + c_g)/M_e, the rate at which a free generator spins down (1/s, docs/model.md §2.3).
    pub fn spin_down_rate(&self) -> f64 {
        (self.electrical_damping() + self.c_g) / self.generator_mass()
    }

    /// Share of the generated power that reaches the external load, R_o / (R_i + R_o).
    pub fn load_share(&self) -> f64 {
        self.r_o / (self.r_i + self.r_o)
    }

    /// Rest position of an unloaded cover: 0 when the preload holds it up, else (m_b g − f_p)/k_b.
    pub fn rest_stroke(&self) -> f64 {
        ((self.m_b * G - self.f_p) / self.k_b).max(0.0)
    }

    /// True when the preload holds the unloaded cover against the top stop.
    pub fn preload_holds_cover(&self) -> bool {
        self.f_p >= self.m_b * G
    }

    /// Checks every parameter; the error names the first key out of range.
    pub fn validate(&self) -> Result<()> {
        let checks: [(&str, f64, bool, &'static str); 17] = [
            ("m_b", self.m_b, self.m_b > 0.0, "a mass above 0 kg"),
            ("k_b", self.k_b, self.k_b > 0.0, "a stiffness above 0 N/m"),
            (
                "f_p",
                self.f_p,
                self.f_p >= 0.0,
                "a preload of at least 0 N",
            ),
            ("s_max", self.s_max, self.s_max > 0.0, "a stroke above 0 m"),
            ("r", self.r, self.r > 0.0, "a pinion radius above 0 m"),
            ("n", self.n, self.n > 0.0, "a gear ratio above 0"),
            (
                "i_p",
                self.i_p,
                self.i_p >= 0.0,
                "an inertia of at least 0 kg·m²",
            ),
            (
                "i_s",
                self.i_s,
                self.i_s >= 0.0,
                "an inertia of at least 0 kg·m²",
            ),
            (
                "i_g",
                self.i_g,
                self.i_g >= 0.0,
                "an inertia of at least 0 kg·m²",
            ),
            (
                "i_f",
                self.i_f,
                self.i_f >= 0.0,
                "an inertia of at least 0 kg·m²",
            ),
            (
                "k_e",
                self.k_e,
                self.k_e >= 0.0,
                "a constant of at least 0 V·s/rad",
            ),
            (
                "k_t",
                self.k_t,
                self.k_t >= 0.0,
                "a constant of at least 0 N·m/A",
            ),
            (
                "r_i",
                self.r_i,
                self.r_i >= 0.0,
                "a resistance of at least 0 Ω",
            ),
            (
                "r_o",
                self.r_o,
                self.r_o >= 0.0,
                "a resistance of at least 0 Ω",
            ),
            (
                "c_g",
                self.c_g,
                self.c_g >= 0.0,
                "a damping of at least 0 N·s/m",
            ),
            (
                "c_c",
                self.c_c,
                self.c_c >= 0.0,
                "a damping of at least 0 N·s/m",
            ),
            (
                "e",
                self.e,
                (0.0..=1.0).contains(&self.e),
                "a restitution in [0, 1]",
            ),
        ];
        for (key, value, ok, expected) in checks {
            if !(ok && value.is_finite()) {
                return Err(invalid(key, value, expected));
            }
        }
        // Upper bounds: a street harvester, with room to spare (the thesis prototype is far
        // inside them); beyond them the model is not one of a speed bump any more.
        let limits: [(&str, f64, f64, &'static str); 16] = [
            ("m_b", self.m_b, 1e3, "a cover mass of at most 1000 kg"),
            ("k_b", self.k_b, 1e8, "a stiffness of at most 1e8 N/m"),
            ("f_p", self.f_p, 1e8, "a preload of at most 1e8 N"),
            ("s_max", self.s_max, 0.3, "a stroke of at most 0.3 m"),
            ("r", self.r, 1.0, "a pinion radius of at most 1 m"),
            ("n", self.n, 1e3, "a gear ratio of at most 1000"),
            ("i_p", self.i_p, 100.0, "an inertia of at most 100 kg·m²"),
            ("i_s", self.i_s, 100.0, "an inertia of at most 100 kg·m²"),
            ("i_g", self.i_g, 100.0, "an inertia of at most 100 kg·m²"),
            ("i_f", self.i_f, 100.0, "an inertia of at most 100 kg·m²"),
            ("k_e", self.k_e, 100.0, "a constant of at most 100 V·s/rad"),
            ("k_t", self.k_t, 100.0, "a constant of at most 100 N·m/A"),
            ("r_i", self.r_i, 1e7, "a resistance of at most 1e7 Ω"),
            ("r_o", self.r_o, 1e7, "a resistance of at most 1e7 Ω"),
            ("c_g", self.c_g, 1e6, "a damping of at most 1e6 N·s/m"),
            ("c_c", self.c_c, 1e6, "a damping of at most 1e6 N·s/m"),
        ];
        for (key, value, max, expected) in limits {
            if value > max {
                return Err(invalid(key, value, expected));
            }
        }
        if self.r_i + self.r_o <= 0.0 {
            return Err(invalid("r_o", self.r_o, "r_i + r_o above 0 Ω"));
        }
        if self.generator_mass() <= 0.0 {
            return Err(invalid(
                "i_g",
                self.i_g,
                "a generator side with inertia (i_s + n²(i_g + i_f) > 0)",
            ));
        }
        self.profile.validate()?;
        if self.s_max >= self.profile.height() {
            return Err(invalid(
                "s_max",
                self.s_max,
                "a stroke below the profile height h (a cover pressed flush carries no tyre)",
            ));
        }
        if self.rest_stroke() >= self.s_max {
            return Err(invalid(
                "f_p",
                self.f_p,
                "a preload that keeps the unloaded cover above the bottom stop",
            ));
        }
        Ok(())
    }
}

fn invalid(key: &str, value: f64, expected: &'static str) -> CoreError {
    CoreError::InvalidParameter {
        what: "design",
        key: key.to_string(),
        value,
        expected,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_derived_values_match_model_md() {
        let d = HarvesterDesign::thesis();
        assert!(
            (d.generator_mass() - 620.0).abs() < 0.5,
            "{}",
            d.generator_mass()
        );
        assert!((d.electrical_damping() - 400.0).abs() < 1.0);
        let lab = HarvesterDesign {
            r_o: 202.0,
            ..HarvesterDesign::thesis()
        };
        assert!((lab.electrical_damping() - 213.0).abs() < 1.0);
    }

    #[test]
    fn pinion_mass_counts_two_pinions_with_mmr_and_one_without() {
        let mmr = HarvesterDesign {
            i_p: 1e-4,
            ..HarvesterDesign::thesis()
        };
        let direct = HarvesterDesign {
            mmr: false,
            ..mmr.clone()
        };
        assert!((mmr.pinion_mass() - 2.0 * direct.pinion_mass()).abs() < 1e-12);
    }
}
