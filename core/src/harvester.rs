//! The harvester's discrete modes and carried state (docs/model.md §2.1–2.2).

use crate::design::HarvesterDesign;
use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// Mode of the cover and generator train (docs/model.md §2.1 for MMR, §2.2 for direct drive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HarvesterMode {
    /// MMR: cover and generator move apart. Direct drive: the rigid train moves.
    Free,
    /// MMR only: a clutch couples cover and generator, u = σ·v; `down` means σ = +1 (clutch 1).
    Engaged {
        /// true: clutch 1, the down-stroke (σ = +1); false: clutch 2, the up-stroke (σ = −1).
        down: bool,
    },
    /// Cover held at the top stop, s = 0, v = 0.
    PinnedTop,
    /// Cover held at the bottom stop, s = s_max, v = 0.
    PinnedBottom,
}

impl HarvesterMode {
    /// Short label for time series.
    pub fn label(self) -> &'static str {
        match self {
            HarvesterMode::Free => "free",
            HarvesterMode::Engaged { down: true } => "engaged_down",
            HarvesterMode::Engaged { down: false } => "engaged_up",
            HarvesterMode::PinnedTop => "pinned_top",
            HarvesterMode::PinnedBottom => "pinned_bottom",
        }
    }

    /// Whether the cover is held at a stop (PINNED(top) or PINNED(bottom), docs/model.md §2.1).
    pub fn is_pinned(self) -> bool {
        matches!(self, HarvesterMode::PinnedTop | HarvesterMode::PinnedBottom)
    }
}

/// The harvester between crossings: stroke s (m, down +), cover speed v (m/s), generator speed
/// at the rack u (m/s; with direct drive the signed train speed, equal to v), and the mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HarvesterState {
    /// Cover stroke (m, down +, 0 at the top stop, at most s_max).
    pub s: f64,
    /// Cover speed ds/dt (m/s, down +).
    pub v: f64,
    /// Generator-side speed seen at the rack, r·ω_shaft (m/s; ≥ 0 with MMR).
    pub u: f64,
    /// The mode the state is in.
    pub mode: HarvesterMode,
}

impl HarvesterState {
    /// The unloaded harvester at rest: held at the top stop by the preload, or resting at s_eq.
    pub fn at_rest(design: &HarvesterDesign) -> Self {
        if design.preload_holds_cover() {
            Self {
                s: 0.0,
                v: 0.0,
                u: 0.0,
                mode: HarvesterMode::PinnedTop,
            }
        } else {
            Self {
                s: design.rest_stroke(),
                v: 0.0,
                u: 0.0,
                mode: HarvesterMode::Free,
            }
        }
    }

    /// Kinetic energy of the generator side, ½·M_e·u² (J).
    pub fn generator_energy(&self, design: &HarvesterDesign) -> f64 {
        0.5 * design.generator_mass() * self.u * self.u
    }

    /// Checks that the state is one the design can be in.
    pub fn validate(&self, design: &HarvesterDesign) -> Result<()> {
        let fail = |msg: String| Err(CoreError::InvalidHarvesterState(msg));
        if !(self.s.is_finite() && self.v.is_finite() && self.u.is_finite()) {
            return fail("s, v and u must be finite".into());
        }
        if self.s < 0.0 || self.s > design.s_max {
            return fail(format!(
                "stroke s = {} m outside [0, s_max = {} m]",
                self.s, design.s_max
            ));
        }
        if design.mmr && self.u < 0.0 {
            return fail(format!(
                "generator speed u = {} m/s: with MMR it is at least 0",
                self.u
            ));
        }
        match self.mode {
            HarvesterMode::PinnedTop if self.s != 0.0 || self.v != 0.0 => {
                fail("pinned at the top needs s = 0 and v = 0".into())
            }
            HarvesterMode::PinnedBottom if self.s != design.s_max || self.v != 0.0 => {
                fail("pinned at the bottom needs s = s_max and v = 0".into())
            }
            HarvesterMode::Engaged { .. } if !design.mmr => {
                fail("direct drive has no clutch to engage".into())
            }
            HarvesterMode::Engaged { down }
                if (if down { self.v } else { -self.v } - self.u).abs() > 1e-9 =>
            {
                fail("an engaged clutch needs u = σ·v".into())
            }
            _ if !design.mmr && self.u != self.v => fail("direct drive needs u = v".into()),
            _ => Ok(()),
        }
    }
}
