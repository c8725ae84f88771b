//! The CSV outputs, one serde row struct each, so a header and its rows cannot drift apart.
//! Numbers are written as [`Num`] writes them (the shortest form that reads back the same).

use crate::batch::{CrossingRow, Unit};
use crate::output::Num;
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
    time_s: Num,
    site: &'a str,
    lane: &'a str,
    vehicle_id: &'a str,
    vehicle: &'a str,
    speed_mps: Num,
    waited_s: Num,
    energy_load_j: Num,
    energy_gen_j: Num,
    peak_power_load_w: Num,
    max_stroke_m: Num,
    bottomed_out: bool,
    peak_body_accel_g: Num,
    tyre_work_j: Num,
    wk_peak_ms2: Num,
    mtvv_ms2: Num,
    vdv_ms175: Num,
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
            time_s: Num(r.time_s),
            site: &site.id,
            lane: &site.lanes[unit.lane].id,
            vehicle_id: &r.vehicle_id,
            vehicle: &r.vehicle,
            speed_mps: Num(r.speed_mps),
            waited_s: Num(r.waited_s),
            energy_load_j: Num(r.energy_load_j),
            energy_gen_j: Num(r.energy_gen_j),
            peak_power_load_w: Num(r.peak_power_load_w),
            max_stroke_m: Num(r.max_stroke_m),
            bottomed_out: r.bottomed_out,
            peak_body_accel_g: Num(r.peak_body_accel_g),
            tyre_work_j: Num(r.tyre_work_j),
            wk_peak_ms2: Num(r.wk_peak_ms2),
            mtvv_ms2: Num(r.mtvv_ms2),
            vdv_ms175: Num(r.vdv_ms175),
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

/// A row of a ranking; its second column is named after what is ranked.
#[derive(Serialize)]
struct RankingCsv<'a> {
    rank: usize,
    name: &'a str,
    yearly_kwh_mean: Num,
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
        "vehicles_per_year",
        "share_over_comfort",
    ])?;
    for (i, c) in ranking.iter().enumerate() {
        w.serialize(RankingCsv {
            rank: i + 1,
            name: &c.name,
            yearly_kwh_mean: Num(c.yearly_kwh),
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
            time_s: Num(1.0),
            site: "s",
            lane: "l",
            vehicle_id: "v",
            vehicle: "class-d",
            speed_mps: Num(2.0),
            waited_s: Num(0.0),
            energy_load_j: Num(1.0),
            energy_gen_j: Num(1.0),
            peak_power_load_w: Num(1.0),
            max_stroke_m: Num(0.01),
            bottomed_out: false,
            peak_body_accel_g: Num(0.1),
            tyre_work_j: Num(2.0),
            wk_peak_ms2: Num(1.5),
            mtvv_ms2: Num(0.5),
            vdv_ms175: Num(0.8),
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
