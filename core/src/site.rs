//! A harvester carried from one crossing to the next (docs/model.md §5), with the generator's
//! analytic decay in between (§2.3).

use crate::crossing::{simulate_crossing, CrossingOptions, CrossingResult};
use crate::design::HarvesterDesign;
use crate::error::{CoreError, Result};
use crate::harvester::HarvesterState;
use crate::table::TabulatedCrossing;
use crate::tyre::Tyre;
use crate::vehicle::Vehicle;

/// One harvester unit over a sequence of crossings in time order.
#[derive(Debug, Clone)]
pub struct SiteState {
    design: HarvesterDesign,
    /// The harvester as the last crossing left it, at time `end_s`.
    state: HarvesterState,
    end_s: f64,
    /// From this time on the harvester is clear: the cover at rest, only the generator spinning down.
    clear_s: f64,
}

impl SiteState {
    /// A harvester at rest, with its generator still.
    pub fn new(design: HarvesterDesign) -> Self {
        let state = HarvesterState::at_rest(&design);
        Self {
            design,
            state,
            end_s: f64::NEG_INFINITY,
            clear_s: f64::NEG_INFINITY,
        }
    }

    /// The harvester design installed at the site.
    pub fn design(&self) -> &HarvesterDesign {
        &self.design
    }

    /// From this time on the harvester is clear for the next vehicle (−∞ before any crossing).
    pub fn clear_s(&self) -> f64 {
        self.clear_s
    }

    /// The harvester at time `t_s` (at or after the last crossing cleared it): the cover at
    /// rest and the generator decayed as u₀·e^(−λ(t − t₀)), λ = (C_e + c_g)/M_e (docs/model.md §2.3).
    pub fn state_at(&self, t_s: f64) -> Result<HarvesterState> {
        if t_s < self.clear_s {
            return Err(CoreError::HarvesterBusy {
                arrival_s: t_s,
                clear_s: self.clear_s,
            });
        }
        let mut state = self.state;
        if self.end_s.is_finite() && state.u != 0.0 && self.design.mmr {
            state.u *= (-self.design.spin_down_rate() * (t_s - self.end_s)).exp();
        }
        Ok(state)
    }

    /// Runs the crossing of a vehicle whose front axle is at x_0 at time `arrival_s`, starting
    /// from the harvester as earlier crossings left it. Its energy counts what it adds: the
    /// generator's tail to rest in full, less what the harvester already held on arrival.
    pub fn cross(
        &mut self,
        arrival_s: f64,
        vehicle: &Vehicle,
        speed_mps: f64,
        tyre: Tyre,
        options: &CrossingOptions,
    ) -> Result<CrossingResult> {
        let start = self.state_at(arrival_s)?;
        let result = simulate_crossing(&self.design, vehicle, speed_mps, tyre, &start, options)?;
        self.state = result.end_state;
        self.end_s = arrival_s + result.duration_s;
        self.clear_s = arrival_s + result.clear_s;
        Ok(result)
    }

    /// Carries the harvester over a crossing served by a table (module `table`) that started at
    /// `arrival_s` from the state [`SiteState::state_at`] gave: clear of the vehicle at
    /// `arrival_s + t.clear_s`, the cover at rest and the generator at `t.u_clear_mps`.
    pub fn carry_tabulated(&mut self, arrival_s: f64, t: &TabulatedCrossing) {
        let mut state = HarvesterState::at_rest(&self.design);
        if self.design.mmr {
            state.u = t.u_clear_mps.max(0.0);
        }
        self.state = state;
        self.end_s = arrival_s + t.clear_s;
        self.clear_s = self.end_s;
    }

    /// Generator kinetic energy left at time `t_s` (J); below 1e-9 J with the cover at rest, the
    /// next crossing is independent of the earlier ones (docs/model.md §5).
    pub fn generator_energy_at(&self, t_s: f64) -> Result<f64> {
        Ok(self.state_at(t_s)?.generator_energy(&self.design))
    }
}
