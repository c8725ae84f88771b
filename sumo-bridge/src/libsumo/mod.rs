//! The `libsumo` source: SUMO in this process, through libsumo (feature `libsumo`). Without the
//! feature the source still exists and says [`crate::BridgeError::LibsumoNotBuilt`], so callers need
//! no feature switches of their own.

#[cfg(feature = "libsumo")]
mod ffi;

#[cfg(feature = "libsumo")]
pub use ffi::Libsumo;

use crate::detectors::Detector;
use crate::error::Result;
use crate::sumo::SumoJob;
use crate::{Cancel, Crossing, CrossingSource};
use std::path::PathBuf;

/// Whether this build has libsumo in it (feature `libsumo`).
pub const BUILT: bool = cfg!(feature = "libsumo");

/// The `libsumo` source: SUMO in this process with an E1 induction loop per site lane.
pub struct LibsumoSource {
    /// What SUMO runs: network, routes, additional files, options.
    pub job: SumoJob,
    /// One E1 loop per site lane, written to the run's additional file.
    pub detectors: Vec<Detector>,
    /// The run's folder (its additional file; SUMO writes nothing elsewhere).
    pub work: PathBuf,
    /// Simulation end (s): stepping stops there or when no vehicle is left to come.
    pub end_s: f64,
    /// Cancelling it ends the simulation at its next step.
    pub cancel: Cancel,
}

impl CrossingSource for LibsumoSource {
    #[cfg(feature = "libsumo")]
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        // libsumo runs in this process's folder: the additional file goes by its absolute path
        // (its loops write nowhere, so the run's --output-prefix does not touch them).
        let additional =
            std::path::absolute(self.work.join("bumpyield.e1.xml")).map_err(|source| {
                crate::BridgeError::Write {
                    file: self.work.join("bumpyield.e1.xml"),
                    source,
                }
            })?;
        crate::confine::check_path(&additional)?;
        crate::sumo::write(&additional, &crate::detectors::e1_file(&self.detectors))?;
        let own = additional.to_string_lossy().into_owned();
        crate::sumo::make_outputs_folder(&self.work)?;
        let args: Vec<String> = self
            .job
            .command_line(&self.work, &[&own])?
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        let loops: Vec<String> = self.detectors.iter().map(|d| d.id.clone()).collect();
        let mut sim = Libsumo::load(&args, &loops)?;
        crate::stepping::collect_crossings(&mut sim, &self.detectors, self.end_s, &self.cancel)
    }

    #[cfg(not(feature = "libsumo"))]
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        Err(crate::BridgeError::LibsumoNotBuilt)
    }
}
