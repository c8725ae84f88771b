//! The SUMO bridge of bumpyield: where vehicles cross the harvesters, from SUMO.
//!
//! - [`config`]: a SUMO configuration (`.sumocfg`) as SUMO reads it.
//! - [`net`]: the lanes of a `.net.xml`, and sites placed on them.
//! - [`detectors`]: the `instantInductionLoop`s a run needs.
//! - [`instant`]: crossings from instant-loop output (a file, or a live stream).
//! - [`vtypes`]: vehicle types from route files, with SUMO's defaults.
//! - [`traci`]: a TraCI client (codec and a live co-simulation source). SUMO's TraCI server
//!   listens on all interfaces; the default source, `sumo-output`, opens no port.
//! - [`sumo`]: finding and running SUMO, in the run's folder; [`watchdog`]: a hung SUMO is
//!   told from a busy one.
//! - [`tripinfo`]: vehicles' trips and their fuel and CO2, from `--tripinfo-output`.
//! - [`confine`]: what a scenario may not make SUMO do (write outside the run's folder).
//! - [`libsumo`]: SUMO in process (feature `libsumo`; the only module with `unsafe` code, in
//!   its FFI part).

#![warn(missing_docs)]

mod cancel;
pub mod config;
pub mod confine;
pub mod detectors;
pub mod error;
pub mod instant;
pub mod libsumo;
pub mod net;
pub mod prepare;
pub mod stepping;
pub mod sumo;
pub mod traci;
pub mod tripinfo;
pub mod vtypes;
pub mod watchdog;
mod xml;

pub use cancel::Cancel;
pub use error::{BridgeError, Result};

/// A vehicle crossing a harvester site, on one clock: seconds of simulation time as SUMO's output
/// files label them (TraCI times are one step later and are shifted to this clock).
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// The harvester site's name (the scenario's `[[site]]`), whose detector saw the vehicle.
    pub site: String,
    /// The SUMO lane id the vehicle was on when its front reached the site (the first lane, if
    /// it changed lanes over the loop).
    pub lane: String,
    /// SUMO's vehicle id.
    pub vehicle_id: String,
    /// The vehicle's vType id (`DEFAULT_VEHTYPE` where SUMO names none).
    pub vtype: String,
    /// The vType's SUMO vClass (`passenger`, `bus`, ...): it picks the vehicle model unless the
    /// scenario maps the vType (docs/model.md §3.1).
    pub vclass: String,
    /// The vType's `guiShape`, if it sets one (a scenario may map vClass + guiShape to a model).
    pub gui_shape: Option<String>,
    /// The vType's mass, or SUMO's default for its vClass (kg, without the driver).
    pub mass_kg: f64,
    /// Vehicle length, bumper to bumper (m), as SUMO reports it or from the vType.
    pub length_m: f64,
    /// Speed at the site (m/s).
    pub speed_mps: f64,
    /// When the vehicle's front reached the site (s of simulation time, SUMO's time interpolated
    /// between steps).
    pub time_s: f64,
}

/// Where crossings come from.
pub trait CrossingSource {
    /// Runs (or reads) one simulation and returns its crossings in time order.
    fn crossings(&mut self) -> Result<Vec<Crossing>>;
}
