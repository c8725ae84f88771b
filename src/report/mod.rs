//! Stage 5, the reports: every output of a run written from its [`Year`] (and crossings.csv
//! from the batch as it goes), into one [`OutputSet`] swapped in as a whole.

pub mod crossing;
pub mod csv;
pub mod html;
pub mod map;
pub mod plots;
pub mod summary;
pub mod table;

use crate::batch::{CrossingRow, Unit};
use crate::output::OutputSet;
use crate::scenario::Scenario;
use crate::year::{Year, YearAccumulator};
use anyhow::{Context, Result};
use std::fs::File;
use std::io::BufWriter;

/// A run's outputs as they are made: crossings streamed to crossings.csv in the staging folder,
/// the year accumulated beside them.
pub struct RunWriter<'s> {
    scenario: &'s Scenario,
    set: OutputSet,
    crossings: Option<csv::CrossingsWriter<BufWriter<File>>>,
    year: YearAccumulator<'s>,
}

impl<'s> RunWriter<'s> {
    /// `write_crossings = false` keeps crossings.csv out of the set (a design candidate of a
    /// ranking needs only its year).
    pub fn new(scenario: &'s Scenario, set: OutputSet, write_crossings: bool) -> Result<Self> {
        let crossings = if write_crossings {
            Some(csv::CrossingsWriter::new(set.create("crossings.csv")?))
        } else {
            None
        };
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

    /// Closes crossings.csv; the set and the year go on to the other writers.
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
    let text = serde_json::to_string_pretty(summary).context("cannot write summary.json")?;
    set.write("summary.json", text.as_bytes())
}
