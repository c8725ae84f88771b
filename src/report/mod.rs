//! Stage 5, the reports: every output of a run written from its [`Year`] (and its crossings
//! from the batch as it goes), into one [`OutputSet`] swapped in as a whole.

pub mod crossing;
pub mod csv;
pub mod figures;
pub mod html;
pub mod map;
pub mod parquet;
pub mod plots;
pub mod style;
pub mod summary;
pub mod table;

use crate::batch::{CrossingRow, Unit};
use crate::output::OutputSet;
use crate::scenario::Scenario;
use crate::year::{Year, YearAccumulator};
use anyhow::{Context, Result};
use std::fs::File;
use std::io::BufWriter;

/// Below this a site's energy per day reads in Wh: 0.003 kWh/day would read as zero.
const WH_BELOW_KWH_PER_DAY: f64 = 0.1;

/// The unit of a site's energy per day: Wh when it makes less than 0.1 kWh on every day type,
/// else kWh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DailyEnergy {
    Wh,
    Kwh,
}

impl DailyEnergy {
    /// The unit for a site making `kwh_per_day` on its day types.
    pub fn of<'a>(kwh_per_day: impl IntoIterator<Item = &'a f64>) -> Self {
        if kwh_per_day
            .into_iter()
            .all(|kwh| *kwh < WH_BELOW_KWH_PER_DAY)
        {
            Self::Wh
        } else {
            Self::Kwh
        }
    }

    /// `kwh` in this unit, with it: `3.2 Wh`, `1.234 kWh`.
    pub fn show(self, kwh: f64) -> String {
        match self {
            Self::Wh => format!("{:.1} Wh", 1000.0 * kwh),
            Self::Kwh => format!("{kwh:.3} kWh"),
        }
    }
}

/// Where a run's crossings go (`--crossings`): a file of the output set, or none.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum CrossingsFormat {
    /// crossings.csv, a row per crossing.
    Csv,
    /// crossings.parquet: crossings.csv's columns, typed, zstd-compressed.
    Parquet,
    /// No crossings file: the year's files only.
    None,
}

impl CrossingsFormat {
    /// The name of the file the crossings go to, if any.
    pub fn file(self) -> Option<&'static str> {
        match self {
            Self::Csv => Some("crossings.csv"),
            Self::Parquet => Some("crossings.parquet"),
            Self::None => None,
        }
    }
}

/// The crossings file being written.
#[allow(clippy::large_enum_variant)] // one per run: its size does not matter
enum CrossingsFile {
    Csv(csv::CrossingsWriter<BufWriter<File>>),
    Parquet(parquet::CrossingsParquet<BufWriter<File>>),
}

impl CrossingsFile {
    /// The file of `format` in `set`, none for [`CrossingsFormat::None`].
    fn open(set: &OutputSet, format: CrossingsFormat) -> Result<Option<Self>> {
        let Some(name) = format.file() else {
            return Ok(None);
        };
        let out = set.create(name)?;
        Ok(Some(if format == CrossingsFormat::Parquet {
            Self::Parquet(parquet::CrossingsParquet::new(out)?)
        } else {
            Self::Csv(csv::CrossingsWriter::new(out))
        }))
    }

    fn add_unit(&mut self, scenario: &Scenario, unit: &Unit, rows: &[CrossingRow]) -> Result<()> {
        match self {
            Self::Csv(w) => w.add_unit(scenario, unit, rows),
            Self::Parquet(w) => w.add_unit(scenario, unit, rows),
        }
    }

    fn finish(self) -> Result<()> {
        match self {
            Self::Csv(w) => w.finish(),
            Self::Parquet(w) => w.finish(),
        }
    }
}

/// A run's outputs as they are made: crossings streamed to their file in the staging folder,
/// the year accumulated beside them.
pub struct RunWriter<'s> {
    scenario: &'s Scenario,
    set: OutputSet,
    crossings: Option<CrossingsFile>,
    year: YearAccumulator<'s>,
}

impl<'s> RunWriter<'s> {
    /// The crossings go to the file of `format`, or nowhere for [`CrossingsFormat::None`].
    pub fn new(scenario: &'s Scenario, set: OutputSet, format: CrossingsFormat) -> Result<Self> {
        let crossings = CrossingsFile::open(&set, format)?;
        Ok(Self {
            scenario,
            set,
            crossings,
            year: YearAccumulator::new(scenario),
        })
    }

    pub fn add_unit(&mut self, unit: &Unit, rows: &[CrossingRow]) -> Result<()> {
        if let Some(w) = &mut self.crossings {
            w.add_unit(self.scenario, unit, rows)?;
        }
        self.year.add_unit(unit, rows);
        Ok(())
    }

    /// Closes the crossings file; the set and the year go on to the other writers.
    pub fn finish(self) -> Result<(OutputSet, Year)> {
        if let Some(w) = self.crossings {
            w.finish()?;
        }
        Ok((self.set, self.year.finish()))
    }
}

/// The year's files: site_days.csv, sites_yearly.csv and summary.json.
pub fn write_year(
    set: &OutputSet,
    scenario: &Scenario,
    year: &Year,
    summary: &serde_json::Value,
) -> Result<()> {
    set.write("site_days.csv", &csv::site_days(scenario, year)?)?;
    set.write("sites_yearly.csv", &csv::sites_yearly(&year.site_years)?)?;
    if year.worth.is_some() {
        set.write("worth.csv", &csv::worth(year)?)?;
    }
    let text = crate::output::json_text(summary).context("cannot write summary.json")?;
    set.write("summary.json", text.as_bytes())
}
