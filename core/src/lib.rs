//! bumpyield-core: the physics of a speed-bump energy harvester crossed by vehicles, as
//! specified in docs/model.md, and the hybrid ODE solver it runs on. No I/O.
//!
//! - [`HarvesterDesign`]: the rack, pinions, MMR, gearbox and generator (docs/model.md §2).
//! - [`Vehicle`]: pitch-plane vehicles on N axles and the vehicle library (§3).
//! - [`Tyre`]: point or disc ground input (§4).
//! - [`simulate_crossing`]: one crossing (§5) with the results of §6.
//! - [`SiteState`]: a harvester carried from one crossing to the next.

#![warn(missing_docs)]

pub mod comfort;
pub mod crossing;
pub mod design;
pub mod error;
mod flat_road;
pub mod harvester;
pub mod profile;
mod seat;
pub mod site;
pub mod solver;
pub mod table;
pub mod tyre;
pub mod vehicle;

pub use crossing::{
    simulate_crossing, simulate_crossing_observed, CrossingObserver, CrossingOptions,
    CrossingResult, CrossingSample,
};
pub use design::{HarvesterDesign, DESIGN_NAMES, G};
pub use error::{CoreError, Result};
pub use harvester::{HarvesterMode, HarvesterState};
pub use profile::Profile;
pub use site::SiteState;
pub use table::{Lookup, OdeReason, Panel, PanelStats, TableInputs, TabulatedCrossing};
pub use tyre::Tyre;
pub use vehicle::{vclass_model, Axle, VClassModel, Vehicle, MAX_AXLES, VEHICLE_NAMES};
