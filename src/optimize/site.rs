//! One candidate design on one site's own traffic: the batch of that site's units (every lane,
//! day type and replication, the arrivals materialised once for all candidates), its year as
//! `run` computes it, and the shares the constraints hold.

use crate::batch::tables::{TableSettings, Tables};
use crate::batch::{self, BatchSettings, CrossingRow, Unit, UnitFailure};
use crate::cancel::Cancel;
use crate::scenario::Scenario;
use crate::traffic::TrafficPlan;
use crate::year::YearAccumulator;
use anyhow::Result;
use bumpyield_core::HarvesterDesign;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What a candidate design gives on the site, per year.
#[derive(Debug, Clone, PartialEq)]
pub struct SiteFigures {
    /// Energy to the load, the mean over the replications (kWh/yr), as `run` reports it.
    pub yearly_kwh: f64,
    /// Share of the year's crossings over the scenario's comfort threshold.
    pub comfort_share: f64,
    /// Share of the year's crossings that drive the cover onto its bottom stop.
    pub bottoming_share: f64,
    pub vehicles_per_year: f64,
    /// What the crossing model used for this candidate: crossings from a table, from the ODE.
    pub crossings_from_table: u64,
    pub crossings_from_ode: u64,
    /// The year's warnings (a lane without vehicles, traffic past midnight, ...).
    pub warnings: Vec<String>,
}

/// The outcome of one candidate.
#[derive(Debug, Clone, PartialEq)]
pub enum Evaluated {
    Figures(SiteFigures),
    /// A crossing of the candidate failed (the solver, the energy-balance check): the first.
    Failed(String),
    Interrupted,
}

/// How every candidate's crossings are made: all from the ODE, or from crossing tables where
/// the site's traffic pays for building them (judged per candidate, as `run` judges a run).
pub struct CrossingSettings {
    pub exact: bool,
    pub table_tol: f64,
    pub table_cache: Option<PathBuf>,
    pub balance_tol: f64,
}

/// Evaluates candidate designs of one site on the same traffic.
pub struct SiteEvaluator<'a> {
    scenario: &'a Scenario,
    plan: &'a TrafficPlan,
    site: usize,
    units: Vec<Unit>,
    crossings: CrossingSettings,
    cancel: &'a Cancel,
}

impl<'a> SiteEvaluator<'a> {
    pub fn new(
        scenario: &'a Scenario,
        plan: &'a TrafficPlan,
        site: usize,
        crossings: CrossingSettings,
        cancel: &'a Cancel,
    ) -> Self {
        let units = batch::units(scenario)
            .into_iter()
            .filter(|u| u.site == site)
            .collect();
        Self {
            scenario,
            plan,
            site,
            units,
            crossings,
            cancel,
        }
    }

    /// The site's year with `design` on every one of its lanes (on the current rayon pool).
    pub fn evaluate(&self, design: &HarvesterDesign) -> Result<Evaluated> {
        let design_for = |_: usize| design.clone();
        let tables = self.tables(&design_for)?;
        let settings = BatchSettings {
            balance_tol: self.crossings.balance_tol,
            cancel: self.cancel,
            progress: &|_| {},
            tables: &tables,
        };
        let mut year = YearAccumulator::new(self.scenario);
        let mut bottoming = BottomingTally::new(self.scenario);
        let mut failure = None;
        let mut interrupted = false;
        batch::run(
            self.scenario,
            self.plan,
            &self.units,
            &design_for,
            &settings,
            &mut |unit, outcome| {
                match outcome {
                    Ok(rows) => {
                        year.add_unit(unit, &rows);
                        bottoming.add(unit, &rows);
                    }
                    Err(UnitFailure::Interrupted) => interrupted = true,
                    Err(e) => {
                        failure.get_or_insert(e.to_string());
                    }
                }
                Ok(())
            },
        )?;
        if interrupted || self.cancel.is_cancelled() {
            return Ok(Evaluated::Interrupted);
        }
        if let Some(message) = failure {
            return Ok(Evaluated::Failed(message));
        }
        let year = year.finish();
        let site_year = &year.site_years[self.site];
        let report = tables.report();
        Ok(Evaluated::Figures(SiteFigures {
            yearly_kwh: site_year.yearly_kwh_mean,
            comfort_share: site_year.share_over_comfort,
            bottoming_share: bottoming.share(),
            vehicles_per_year: site_year.vehicles_per_year,
            crossings_from_table: report.crossings_from_table,
            crossings_from_ode: report.crossings_from_ode,
            warnings: year.warnings,
        }))
    }

    /// The crossing tables of this candidate on the site's units (none with `exact`).
    fn tables(&self, design_for: &(dyn Fn(usize) -> HarvesterDesign + Sync)) -> Result<Tables> {
        if self.crossings.exact {
            return Ok(Tables::none("exact", self.crossings.table_tol));
        }
        let settings = TableSettings {
            table_tol: self.crossings.table_tol,
            cache: self.crossings.table_cache.as_deref(),
            balance_tol: self.crossings.balance_tol,
            cancel: self.cancel,
        };
        Tables::build(self.scenario, self.plan, &self.units, design_for, &settings)
    }
}

/// Crossings onto the bottom stop over the year, weighted as the year weights its day types:
/// each crossing of day type d stands for weighted_days(d) / replications crossings.
struct BottomingTally {
    weights: BTreeMap<String, f64>,
    bottomed: f64,
    vehicles: f64,
}

impl BottomingTally {
    fn new(scenario: &Scenario) -> Self {
        let replications = f64::from(scenario.replications);
        Self {
            weights: scenario
                .calendar
                .weights()
                .into_iter()
                .map(|(day_type, w)| (day_type, w.weighted_days / replications))
                .collect(),
            bottomed: 0.0,
            vehicles: 0.0,
        }
    }

    fn add(&mut self, unit: &Unit, rows: &[CrossingRow]) {
        let w = self.weights.get(&unit.day_type).copied().unwrap_or(0.0);
        self.vehicles += w * rows.len() as f64;
        self.bottomed += w * rows.iter().filter(|r| r.bottomed_out).count() as f64;
    }

    fn share(&self) -> f64 {
        if self.vehicles > 0.0 {
            self.bottomed / self.vehicles
        } else {
            0.0
        }
    }
}
