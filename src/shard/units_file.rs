//! `units.bin`: a shard's units and their rows, every figure as its exact bits, so that `merge`
//! hands the writers the very rows the batch made. Little-endian: a magic line, then per unit
//! its index and row count, then its rows. The writer returns the file's size and SHA-256 for
//! the shard's manifest; the reader checks both once it has read the last unit, so a file
//! damaged or edited since (one flipped bit, bytes cut or added) is refused by `merge`.

use crate::batch::{CrossingRow, NotSimulated, Source};
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::OdeReason;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::{BufRead, BufReader, Read, Write};

const MAGIC: &[u8; 16] = b"bumpyield-units3";

/// A file's size and SHA-256, as a shard's manifest records them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileDigest {
    pub bytes: u64,
    pub sha256: String,
}

/// The bytes that pass through it, counted and hashed.
struct Digesting<T> {
    inner: T,
    hash: Sha256,
    bytes: u64,
}

impl<T> Digesting<T> {
    fn new(inner: T) -> Self {
        Self {
            inner,
            hash: Sha256::new(),
            bytes: 0,
        }
    }

    fn seen(&mut self, bytes: &[u8]) {
        self.hash.update(bytes);
        self.bytes += bytes.len() as u64;
    }

    fn digest(self) -> FileDigest {
        FileDigest {
            bytes: self.bytes,
            sha256: crate::scenario::hex(&self.hash.finalize()),
        }
    }
}

impl<W: Write> Write for Digesting<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.seen(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<R: Read> Read for Digesting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.seen(&buf[..n]);
        Ok(n)
    }
}

/// Writes units one after the other.
pub struct UnitsWriter<W: Write> {
    out: Digesting<W>,
}

impl<W: Write> UnitsWriter<W> {
    pub fn new(out: W) -> Result<Self> {
        let mut out = Digesting::new(out);
        out.write_all(MAGIC)?;
        Ok(Self { out })
    }

    /// Unit `index` of the scenario and its rows.
    pub fn add_unit(&mut self, index: usize, rows: &[CrossingRow]) -> Result<()> {
        let o = &mut self.out;
        o.write_all(&(index as u64).to_le_bytes())?;
        o.write_all(&(rows.len() as u64).to_le_bytes())?;
        for r in rows {
            for x in [r.time_s, r.waited_s] {
                o.write_all(&x.to_bits().to_le_bytes())?;
            }
            for s in [&r.vehicle_id, &r.vehicle] {
                o.write_all(&(s.len() as u64).to_le_bytes())?;
                o.write_all(s.as_bytes())?;
            }
            for x in [
                r.speed_mps,
                r.energy_load_j,
                r.energy_gen_j,
                r.peak_power_load_w,
                r.max_stroke_m,
                r.peak_body_accel_g,
                r.tyre_work_j,
                r.wk_peak_ms2,
                r.mtvv_ms2,
                r.vdv_ms175,
            ] {
                o.write_all(&x.to_bits().to_le_bytes())?;
            }
            o.write_all(&[u8::from(r.bottomed_out), source_code(r.source)])?;
        }
        Ok(())
    }

    /// Flushes the file; its size and SHA-256.
    pub fn finish(mut self) -> Result<FileDigest> {
        self.out.flush()?;
        Ok(self.out.digest())
    }
}

/// Reads the units back, one at a time.
pub struct UnitsReader<R: Read> {
    input: BufReader<Digesting<R>>,
    name: String,
}

impl<R: Read> UnitsReader<R> {
    /// `name` says which file it is, in errors.
    pub fn new(input: R, name: String) -> Result<Self> {
        let mut input = BufReader::new(Digesting::new(input));
        let mut magic = [0u8; 16];
        input
            .read_exact(&mut magic)
            .with_context(|| format!("{name}: not a bumpyield units file"))?;
        if &magic != MAGIC {
            bail!("{name}: not a bumpyield units file (or of another version)");
        }
        Ok(Self { input, name })
    }

    /// The next unit's index and rows, None at the end.
    pub fn next_unit(&mut self) -> Result<Option<(usize, Vec<CrossingRow>)>> {
        if self.input.fill_buf()?.is_empty() {
            return Ok(None);
        }
        let name = self.name.clone();
        self.read_unit()
            .map(Some)
            .with_context(|| format!("{name}: cut short or damaged"))
    }

    /// Checks that the file ends after the units read and is the one its manifest recorded.
    pub fn finish(mut self, recorded: &FileDigest) -> Result<()> {
        let name = &self.name;
        if !self.input.fill_buf()?.is_empty() {
            bail!("{name}: bytes after its last site-day: damaged, or not this shard's file");
        }
        let found = self.input.into_inner().digest();
        if &found != recorded {
            bail!(
                "{name}: {} bytes with SHA-256 {}, where the shard's manifest recorded {} bytes with SHA-256 {}: the file was damaged or changed since the shard wrote it; run the shard again",
                found.bytes,
                found.sha256,
                recorded.bytes,
                recorded.sha256
            );
        }
        Ok(())
    }

    fn read_unit(&mut self) -> Result<(usize, Vec<CrossingRow>)> {
        let index = self.u64()? as usize;
        let n = self.u64()?;
        let mut rows = Vec::new();
        for _ in 0..n {
            rows.push(self.row()?);
        }
        Ok((index, rows))
    }

    fn row(&mut self) -> Result<CrossingRow> {
        let time_s = self.f64()?;
        let waited_s = self.f64()?;
        let vehicle_id = self.string()?;
        let vehicle = self.string()?;
        let mut x = [0.0; 10];
        for v in &mut x {
            *v = self.f64()?;
        }
        let mut flags = [0u8; 2];
        self.input.read_exact(&mut flags)?;
        Ok(CrossingRow {
            time_s,
            waited_s,
            vehicle_id,
            vehicle,
            speed_mps: x[0],
            energy_load_j: x[1],
            energy_gen_j: x[2],
            peak_power_load_w: x[3],
            max_stroke_m: x[4],
            bottomed_out: flags[0] != 0,
            peak_body_accel_g: x[5],
            tyre_work_j: x[6],
            wk_peak_ms2: x[7],
            mtvv_ms2: x[8],
            vdv_ms175: x[9],
            source: source_of(flags[1])?,
        })
    }

    fn u64(&mut self) -> Result<u64> {
        let mut b = [0u8; 8];
        self.input.read_exact(&mut b)?;
        Ok(u64::from_le_bytes(b))
    }

    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }

    fn string(&mut self) -> Result<String> {
        let len = self.u64()?;
        if len > 1 << 20 {
            bail!("a name of {len} bytes");
        }
        let mut b = vec![0u8; len as usize];
        self.input.read_exact(&mut b)?;
        Ok(String::from_utf8(b)?)
    }
}

/// A row's source as one byte: 0 a table; 1, 2, 3 counted (too light, stopped, too fast);
/// FIRST_ODE_CODE + the reason's place in [`OdeReason::ALL`] the ODE.
fn source_code(source: Source) -> u8 {
    match source {
        Source::Table => 0,
        Source::Counted(NotSimulated::TooLight) => 1,
        Source::Counted(NotSimulated::Stopped) => 2,
        Source::Counted(NotSimulated::TooFast) => 3,
        Source::Ode(why) => FIRST_ODE_CODE + why.index() as u8,
    }
}

const FIRST_ODE_CODE: u8 = 4;

fn source_of(code: u8) -> Result<Source> {
    Ok(match code {
        0 => Source::Table,
        1 => Source::Counted(NotSimulated::TooLight),
        2 => Source::Counted(NotSimulated::Stopped),
        3 => Source::Counted(NotSimulated::TooFast),
        c => Source::Ode(
            *OdeReason::ALL
                .get(usize::from(c - FIRST_ODE_CODE))
                .ok_or_else(|| anyhow!("unknown source {c} of a crossing's figures"))?,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_source_of_a_rows_figures_reads_back_as_written() {
        let counted = [
            NotSimulated::TooLight,
            NotSimulated::Stopped,
            NotSimulated::TooFast,
        ];
        let sources = [Source::Table]
            .into_iter()
            .chain(counted.map(Source::Counted))
            .chain(OdeReason::ALL.map(Source::Ode));
        for source in sources {
            assert_eq!(
                source_of(source_code(source)).expect("a known code"),
                source
            );
        }
        let unknown = FIRST_ODE_CODE + OdeReason::ALL.len() as u8;
        let err = source_of(unknown).expect_err("past the last reason");
        assert!(err.to_string().contains("unknown source"), "{err}");
    }
}
