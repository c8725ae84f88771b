//! SUMO's crossings between the traffic stage and the batch, kept on disk: each SUMO run's
//! crossings are written out as soon as the run ends, lane after lane, and a lane-day holds
//! only where its crossings are. A year of SUMO runs over every lane of a network (`scan`)
//! then holds a few numbers per lane and run in memory, not every crossing; a unit reads its
//! own lane-day back when the batch runs it.
//!
//! The file is CSV (the `csv` crate's, whose floats read back bit for bit) in a temporary
//! folder that lives as long as the traffic plan, removed on interrupt like SUMO's own.

use super::RecordedCrossing;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The folder the spooled runs are written in; removed when the last lane-day reading from
/// it is gone.
#[derive(Debug)]
pub struct Spool {
    dir: tempfile::TempDir,
}

impl Spool {
    pub fn new() -> Result<Arc<Self>> {
        let dir = tempfile::tempdir().context("temporary folder for SUMO's crossings")?;
        crate::cancel::register_temporary(dir.path());
        Ok(Arc::new(Self { dir }))
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for Spool {
    fn drop(&mut self) {
        crate::cancel::unregister_temporary(self.dir.path());
    }
}

/// One crossing as spooled: a [`RecordedCrossing`], field for field.
#[derive(Serialize, Deserialize)]
struct Spooled {
    time_s: f64,
    vehicle_id: String,
    vehicle: Option<String>,
    label: String,
    speed_mps: f64,
    mass_kg: Option<f64>,
}

/// Where one lane-day's crossings are in its run's file.
#[derive(Debug, Clone)]
pub struct SpooledDay {
    /// Keeps the folder while the day can be read.
    _spool: Arc<Spool>,
    file: Arc<PathBuf>,
    offset: u64,
    bytes: u64,
    crossings: usize,
}

impl PartialEq for SpooledDay {
    fn eq(&self, other: &Self) -> bool {
        (&self.file, self.offset, self.bytes) == (&other.file, other.offset, other.bytes)
    }
}

/// Writes one SUMO run's lanes, each a time-ordered list of crossings, into a file of
/// `spool` named `name`; gives each lane's place in it, in the order given.
pub fn write_run(
    spool: &Arc<Spool>,
    name: &str,
    lanes: &[&[RecordedCrossing]],
) -> Result<Vec<SpooledDay>> {
    let path = Arc::new(spool.path().join(name));
    let file = std::fs::File::create(path.as_path())
        .with_context(|| format!("cannot write {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    let mut days = Vec::with_capacity(lanes.len());
    let mut offset = 0;
    for lane in lanes {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        for c in lane.iter() {
            w.serialize(Spooled {
                time_s: c.time_s,
                vehicle_id: c.vehicle_id.clone(),
                vehicle: c.vehicle.clone(),
                label: c.label.clone(),
                speed_mps: c.speed_mps,
                mass_kg: c.mass_kg,
            })?;
        }
        let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
        out.write_all(&bytes)
            .with_context(|| format!("cannot write {}", path.display()))?;
        days.push(SpooledDay {
            _spool: Arc::clone(spool),
            file: Arc::clone(&path),
            offset,
            bytes: bytes.len() as u64,
            crossings: lane.len(),
        });
        offset += bytes.len() as u64;
    }
    out.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(days)
}

impl SpooledDay {
    /// The lane-day's crossings, in time order, as they were written.
    pub fn read(&self) -> Result<Vec<RecordedCrossing>> {
        let what = || format!("SUMO's crossings kept in {}", self.file.display());
        let mut file = std::fs::File::open(self.file.as_path()).with_context(what)?;
        file.seek(SeekFrom::Start(self.offset)).with_context(what)?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(std::io::BufReader::new(file.take(self.bytes)));
        let mut out = Vec::with_capacity(self.crossings);
        for record in reader.deserialize::<Spooled>() {
            let c = record.with_context(what)?;
            out.push(RecordedCrossing {
                time_s: c.time_s,
                vehicle_id: c.vehicle_id,
                vehicle: c.vehicle,
                label: c.label,
                speed_mps: c.speed_mps,
                mass_kg: c.mass_kg,
            });
        }
        anyhow::ensure!(
            out.len() == self.crossings,
            "{}: {} crossings read back, {} written",
            what(),
            out.len(),
            self.crossings
        );
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crossing(
        time_s: f64,
        id: &str,
        vehicle: Option<&str>,
        mass: Option<f64>,
    ) -> RecordedCrossing {
        RecordedCrossing {
            time_s,
            vehicle_id: id.into(),
            vehicle: vehicle.map(str::to_string),
            label: vehicle.unwrap_or("bicycle").into(),
            speed_mps: 0.1 + time_s / 7.0,
            mass_kg: mass,
        }
    }

    #[test]
    fn lanes_read_back_bit_for_bit_in_their_order() {
        let spool = Spool::new().expect("spool");
        let a = vec![
            crossing(1.0 / 3.0, "car,\"1\"", Some("class-c"), None),
            crossing(86_399.999_999_9, "bus 2", Some("bus"), Some(12_345.678_9)),
        ];
        let b: Vec<RecordedCrossing> = Vec::new();
        let c = vec![crossing(7.25e-3, "", None, None)];
        let days = write_run(&spool, "run-0.csv", &[&a, &b, &c]).expect("written");
        assert_eq!(days.len(), 3);
        assert_eq!(days[0].read().expect("a"), a);
        assert_eq!(days[1].read().expect("b"), b);
        assert_eq!(days[2].read().expect("c"), c);
        let folder = spool.path().to_path_buf();
        drop((days, spool));
        assert!(!folder.exists(), "the spool's folder is removed with it");
    }
}
