//! The CSV outputs, one serde row struct each, so a header and its rows cannot drift apart.
//! Numbers are written as [`Num`] writes them (12 significant digits, shortest form), a
//! crossing's figures in crossings.csv as [`Exact`] does (every bit, as crossings.parquet).

use crate::batch::{CrossingRow, Unit};
use crate::output::{Exact, Num};
use crate::scenario::{Scenario, ALL_VEHICLES};
use crate::year::{DayTotals, SiteYear, Year, J_PER_KWH};
use anyhow::{Context, Result};
use serde::Serialize;
use std::io::Write;

/// A row of crossings.csv.
#[derive(Serialize)]
pub struct CrossingCsv<'a> {
    day_type: &'a str,
    replication: u32,
    time_s: Exact,
    site: &'a str,
    lane: &'a str,
    vehicle_id: &'a str,
    vehicle: &'a str,
    speed_mps: Exact,
    waited_s: Exact,
    energy_load_j: Exact,
    energy_gen_j: Exact,
    peak_power_load_w: Exact,
    max_stroke_m: Exact,
    bottomed_out: bool,
    peak_body_accel_g: Exact,
    tyre_work_j: Exact,
    wk_peak_ms2: Exact,
    mtvv_ms2: Exact,
    vdv_ms175: Exact,
}

/// crossings.csv's header, as [`CrossingCsv`] serialises it (pinned by a test): written by
/// itself when a run has no crossing at all.
pub const CROSSINGS_HEADER: &[&str] = &[
    "day_type",
    "replication",
    "time_s",
    "site",
    "lane",
    "vehicle_id",
    "vehicle",
    "speed_mps",
    "waited_s",
    "energy_load_j",
    "energy_gen_j",
    "peak_power_load_w",
    "max_stroke_m",
    "bottomed_out",
    "peak_body_accel_g",
    "tyre_work_j",
    "wk_peak_ms2",
    "mtvv_ms2",
    "vdv_ms175",
];

impl<'a> CrossingCsv<'a> {
    pub fn new(scenario: &'a Scenario, unit: &'a Unit, r: &'a CrossingRow) -> Self {
        let site = &scenario.sites[unit.site];
        Self {
            day_type: &unit.day_type,
            replication: unit.replication,
            time_s: Exact(r.time_s),
            site: &site.id,
            lane: &site.lanes[unit.lane].id,
            vehicle_id: &r.vehicle_id,
            vehicle: &r.vehicle,
            speed_mps: Exact(r.speed_mps),
            waited_s: Exact(r.waited_s),
            energy_load_j: Exact(r.energy_load_j),
            energy_gen_j: Exact(r.energy_gen_j),
            peak_power_load_w: Exact(r.peak_power_load_w),
            max_stroke_m: Exact(r.max_stroke_m),
            bottomed_out: r.bottomed_out,
            peak_body_accel_g: Exact(r.peak_body_accel_g),
            tyre_work_j: Exact(r.tyre_work_j),
            wk_peak_ms2: Exact(r.wk_peak_ms2),
            mtvv_ms2: Exact(r.mtvv_ms2),
            vdv_ms175: Exact(r.vdv_ms175),
        }
    }
}

/// crossings.csv, written row by row as the batch hands over each unit.
pub struct CrossingsWriter<W: Write> {
    writer: csv::Writer<W>,
    rows: usize,
}

impl<W: Write> CrossingsWriter<W> {
    pub fn new(out: W) -> Self {
        Self {
            writer: csv::Writer::from_writer(out),
            rows: 0,
        }
    }

    pub fn add_unit(
        &mut self,
        scenario: &Scenario,
        unit: &Unit,
        rows: &[CrossingRow],
    ) -> Result<()> {
        for r in rows {
            self.writer
                .serialize(CrossingCsv::new(scenario, unit, r))
                .context("cannot write crossings.csv")?;
        }
        self.rows += rows.len();
        Ok(())
    }

    pub fn finish(mut self) -> Result<()> {
        if self.rows == 0 {
            self.writer.write_record(CROSSINGS_HEADER)?;
        }
        self.writer.flush().context("cannot write crossings.csv")?;
        Ok(())
    }
}

/// A row of site_days.csv.
#[derive(Serialize)]
struct SiteDayCsv<'a> {
    site: &'a str,
    day_type: &'a str,
    replication: u32,
    vehicle: &'a str,
    vehicles: usize,
    energy_load_kwh: Num,
    energy_gen_kwh: Num,
    over_comfort: usize,
}

/// site_days.csv: per site, day type and replication, all vehicles first, then each class.
pub fn site_days(scenario: &Scenario, year: &Year) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for ((s, day_type, rep), classes) in &year.days {
        let mut ordered: Vec<(&String, &DayTotals)> = classes.iter().collect();
        ordered.sort_by_key(|(c, _)| (c.as_str() != ALL_VEHICLES, c.as_str()));
        for (class, t) in ordered {
            w.serialize(SiteDayCsv {
                site: &scenario.sites[*s].id,
                day_type,
                replication: *rep,
                vehicle: class,
                vehicles: t.vehicles,
                energy_load_kwh: Num(t.energy_load_j / J_PER_KWH),
                energy_gen_kwh: Num(t.energy_gen_j / J_PER_KWH),
                over_comfort: t.over_comfort,
            })?;
        }
    }
    w.into_inner().context("cannot finish site_days.csv")
}

/// A row of sites_yearly.csv.
#[derive(Serialize)]
struct SiteYearCsv<'a> {
    site: &'a str,
    name: &'a str,
    design: &'a str,
    lanes: usize,
    vehicles_per_year: Num,
    yearly_kwh_mean: Num,
    yearly_kwh_p50: Option<Num>,
    yearly_kwh_p90: Option<Num>,
    kwh_per_1000_vehicles: Num,
    share_over_comfort: Num,
}

/// sites_yearly.csv: a row per site.
pub fn sites_yearly(years: &[SiteYear]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for y in years {
        w.serialize(SiteYearCsv {
            site: &y.site,
            name: &y.name,
            design: &y.design,
            lanes: y.lanes,
            vehicles_per_year: Num(y.vehicles_per_year),
            yearly_kwh_mean: Num(y.yearly_kwh_mean),
            yearly_kwh_p50: y.yearly_kwh_p50.map(Num),
            yearly_kwh_p90: y.yearly_kwh_p90.map(Num),
            kwh_per_1000_vehicles: Num(y.kwh_per_1000_vehicles),
            share_over_comfort: Num(y.share_over_comfort),
        })?;
    }
    w.into_inner().context("cannot finish sites_yearly.csv")
}

/// A row of worth.csv: a site's (or the network's) cost to traffic, net energy and money.
#[derive(Serialize)]
struct WorthCsv<'a> {
    site: &'a str,
    lanes: Option<usize>,
    vehicles_per_year: Num,
    kwh_per_year: Option<Num>,
    energy_from_vehicles_kwh_per_year: Option<Num>,
    delay_vehicle_hours_per_year: Option<Num>,
    extra_fuel_l_per_year: Option<Num>,
    extra_co2_kg_per_year: Option<Num>,
    extra_fuel_energy_kwh_per_year: Option<Num>,
    delay_s_per_crossing: Option<Num>,
    extra_fuel_ml_per_crossing: Option<Num>,
    extra_co2_g_per_crossing: Option<Num>,
    energy_value_per_year: Option<Num>,
    traffic_cost_per_year: Option<Num>,
    maintenance_per_year: Option<Num>,
    capital_cost: Option<Num>,
    npv: Option<Num>,
    payback_years: Option<Num>,
}

impl<'a> WorthCsv<'a> {
    fn traffic(site: &'a str, vehicles: f64, t: Option<&crate::worth::TrafficWorth>) -> Self {
        Self {
            site,
            lanes: None,
            vehicles_per_year: Num(vehicles),
            kwh_per_year: None,
            energy_from_vehicles_kwh_per_year: None,
            delay_vehicle_hours_per_year: t.map(|t| Num(t.delay_vehicle_hours_per_year)),
            extra_fuel_l_per_year: t.map(|t| Num(t.extra_fuel_l_per_year)),
            extra_co2_kg_per_year: t.map(|t| Num(t.extra_co2_kg_per_year)),
            extra_fuel_energy_kwh_per_year: t.map(|t| Num(t.extra_fuel_energy_kwh_per_year)),
            delay_s_per_crossing: t.map(|t| Num(t.delay_s_per_crossing)),
            extra_fuel_ml_per_crossing: t.map(|t| Num(t.extra_fuel_ml_per_crossing)),
            extra_co2_g_per_crossing: t.map(|t| Num(t.extra_co2_g_per_crossing)),
            energy_value_per_year: None,
            traffic_cost_per_year: None,
            maintenance_per_year: None,
            capital_cost: None,
            npv: None,
            payback_years: None,
        }
    }
}

/// worth.csv: a row per site, then the whole network's (its cost to traffic only; empty
/// cells where the run has no baseline or no `[economics]`, and `payback_years` empty for
/// never).
pub fn worth(year: &Year) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for y in &year.site_years {
        let worth = y.worth.as_ref();
        let money = worth.and_then(|w| w.money.as_ref());
        w.serialize(WorthCsv {
            lanes: Some(y.lanes),
            kwh_per_year: Some(Num(y.yearly_kwh_mean)),
            energy_from_vehicles_kwh_per_year: Some(Num(y.energy_from_vehicles_kwh_per_year)),
            energy_value_per_year: money.map(|m| Num(m.energy_value_per_year)),
            traffic_cost_per_year: money.and_then(|m| m.traffic_cost_per_year.map(Num)),
            maintenance_per_year: money.map(|m| Num(m.maintenance_per_year)),
            capital_cost: money.map(|m| Num(m.capital_cost)),
            npv: money.map(|m| Num(m.npv)),
            payback_years: money.and_then(|m| m.payback_years.map(Num)),
            ..WorthCsv::traffic(
                &y.site,
                y.vehicles_per_year,
                worth.and_then(|w| w.traffic.as_ref()),
            )
        })?;
    }
    if let Some(network) = year.worth.as_ref().and_then(|w| w.network.as_ref()) {
        w.serialize(WorthCsv::traffic(
            "network",
            network.vehicles_per_year,
            Some(network),
        ))?;
    }
    w.into_inner().context("cannot finish worth.csv")
}

/// A row of a ranking; its second column is named after what is ranked.
#[derive(Serialize)]
struct RankingCsv<'a> {
    rank: usize,
    name: &'a str,
    yearly_kwh_mean: Num,
    yearly_kwh_p50: Option<Num>,
    yearly_kwh_p90: Option<Num>,
    vehicles_per_year: Num,
    share_over_comfort: Num,
}

/// A ranking as CSV; the second column is named after what is ranked (`site` or `design`).
pub fn ranking(what: &str, ranking: &[crate::year::Candidate]) -> Result<Vec<u8>> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record([
        "rank",
        what,
        "yearly_kwh_mean",
        "yearly_kwh_p50",
        "yearly_kwh_p90",
        "vehicles_per_year",
        "share_over_comfort",
    ])?;
    for (i, c) in ranking.iter().enumerate() {
        w.serialize(RankingCsv {
            rank: i + 1,
            name: &c.name,
            yearly_kwh_mean: Num(c.yearly_kwh),
            yearly_kwh_p50: c.yearly_kwh_p50.map(Num),
            yearly_kwh_p90: c.yearly_kwh_p90.map(Num),
            vehicles_per_year: Num(c.vehicles_per_year),
            share_over_comfort: Num(c.share_over_comfort),
        })?;
    }
    w.into_inner().context("cannot finish the ranking")
}

/// A row of `crossing --series`: one sample of a crossing's time history.
#[derive(Serialize)]
pub struct SeriesCsv {
    t_s: Num,
    front_axle_x_m: Num,
    stroke_m: Num,
    cover_speed_mps: Num,
    generator_speed_mps: Num,
    mode: &'static str,
    power_gen_w: Num,
    power_load_w: Num,
    cover_force_n: Num,
    body_accel_g: Num,
}

impl From<&bumpyield_core::CrossingSample> for SeriesCsv {
    fn from(s: &bumpyield_core::CrossingSample) -> Self {
        Self {
            t_s: Num(s.t_s),
            front_axle_x_m: Num(s.front_axle_x_m),
            stroke_m: Num(s.stroke_m),
            cover_speed_mps: Num(s.cover_speed_mps),
            generator_speed_mps: Num(s.generator_speed_mps),
            mode: s.mode,
            power_gen_w: Num(s.power_gen_w),
            power_load_w: Num(s.power_load_w),
            cover_force_n: Num(s.cover_force_n),
            body_accel_g: Num(s.body_accel_g),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crossings_header_is_the_rows_own() {
        let row = CrossingCsv {
            day_type: "weekday",
            replication: 0,
            time_s: Exact(1.0),
            site: "s",
            lane: "l",
            vehicle_id: "v",
            vehicle: "class-d",
            speed_mps: Exact(2.0),
            waited_s: Exact(0.0),
            energy_load_j: Exact(1.0),
            energy_gen_j: Exact(1.0),
            peak_power_load_w: Exact(1.0),
            max_stroke_m: Exact(0.01),
            bottomed_out: false,
            peak_body_accel_g: Exact(0.1),
            tyre_work_j: Exact(2.0),
            wk_peak_ms2: Exact(1.5),
            mtvv_ms2: Exact(0.5),
            vdv_ms175: Exact(0.8),
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(row).expect("row");
        let text = String::from_utf8(w.into_inner().expect("bytes")).expect("utf-8");
        assert_eq!(
            text.lines().next(),
            Some(CROSSINGS_HEADER.join(",").as_str())
        );
    }
}
