//! The tables printed on the terminal: `run`'s energy per day type and per year, `compare`'s
//! ranking. Each column is as wide as its widest cell, so a long site id never runs into the
//! next column.

use crate::report::style::{fixed_or_dash, percent};
use crate::report::DailyEnergy;
use crate::scenario::Scenario;
use crate::year::{Candidate, Year};

/// Columns between two cells.
const GAP: usize = 2;

/// `rows` (the header first) as text columns, each as wide as its widest cell: the columns
/// numbered in `left` (names) aligned left, the others (numbers) right.
pub fn columns(rows: &[Vec<String>], left: &[usize]) -> String {
    let n = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..n)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|cell| cell.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::new();
        for (c, cell) in row.iter().enumerate() {
            if c > 0 {
                line.push_str(&" ".repeat(GAP));
            }
            let pad = " ".repeat(widths[c] - cell.chars().count());
            if left.contains(&c) {
                line.push_str(cell);
                line.push_str(&pad);
            } else {
                line.push_str(&pad);
                line.push_str(cell);
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

fn cells<const N: usize>(texts: [&str; N]) -> Vec<String> {
    texts.iter().map(|t| (*t).to_string()).collect()
}

/// The short table printed by `run`: energy per day type (in Wh for a site that makes less
/// than 0.1 kWh a day) and per year, per site and for all sites.
pub fn table(scenario: &Scenario, year: &Year) -> String {
    let years = &year.site_years;
    let mut out = format!(
        "{} ({}, {} per day type)\n",
        scenario.name,
        scenario.calendar.year,
        crate::output::count(scenario.replications, "replication")
    );
    let day_types: Vec<String> = scenario.calendar.weights().keys().cloned().collect();
    let mut days = vec![cells(["site", "day type", "vehicles/day", "energy/day"])];
    for y in years {
        let unit = DailyEnergy::of(y.kwh_per_day.values());
        for dt in &day_types {
            days.push(vec![
                y.site.clone(),
                dt.clone(),
                format!("{:.1}", y.vehicles_per_day[dt]),
                unit.show(y.kwh_per_day[dt]),
            ]);
        }
    }
    out.push_str(&columns(&days, &[0, 1]));
    let comfort = format!("> {}", scenario.comfort.threshold_label());
    let mut sites = vec![cells([
        "site",
        "kWh/year",
        "P50",
        "P90",
        "vehicles/year",
        "kWh/1000 veh",
        &comfort,
    ])];
    for y in years {
        sites.push(vec![
            y.site.clone(),
            format!("{:.1}", y.yearly_kwh_mean),
            fixed_or_dash(y.yearly_kwh_p50, 1),
            fixed_or_dash(y.yearly_kwh_p90, 1),
            format!("{:.0}", y.vehicles_per_year),
            format!("{:.3}", y.kwh_per_1000_vehicles),
            percent(y.share_over_comfort),
        ]);
    }
    if years.len() > 1 {
        let all = year.as_candidate("all sites");
        sites.push(vec![
            all.name,
            format!("{:.1}", all.yearly_kwh),
            fixed_or_dash(all.yearly_kwh_p50, 1),
            fixed_or_dash(all.yearly_kwh_p90, 1),
            format!("{:.0}", all.vehicles_per_year),
            String::new(),
            percent(all.share_over_comfort),
        ]);
    }
    out.push_str(&columns(&sites, &[0]));
    out
}

/// The ranking printed by `compare`; `what` names what is ranked (`site`, `design`).
pub fn ranking(scenario: &Scenario, what: &str, ranking: &[Candidate]) -> String {
    let comfort = format!("> {}", scenario.comfort.threshold_label());
    let mut rows = vec![cells([
        "rank",
        what,
        "kWh/year",
        "P50",
        "P90",
        "vehicles/year",
        &comfort,
    ])];
    for (i, c) in ranking.iter().enumerate() {
        rows.push(vec![
            (i + 1).to_string(),
            c.name.clone(),
            format!("{:.1}", c.yearly_kwh),
            fixed_or_dash(c.yearly_kwh_p50, 1),
            fixed_or_dash(c.yearly_kwh_p90, 1),
            format!("{:.0}", c.vehicles_per_year),
            percent(c.share_over_comfort),
        ]);
    }
    columns(&rows, &[0, 1])
}

/// What `run` prints after the energy when the run has a baseline or `[economics]`: per site
/// the cost to traffic and the money, then each site's net energy in a sentence.
pub fn worth(year: &crate::year::Year) -> String {
    use std::fmt::Write;
    let Some(worth) = &year.worth else {
        return String::new();
    };
    let mut rows: Vec<[String; 6]> = vec![[
        "site".into(),
        "veh-h lost/yr".into(),
        "extra fuel l/yr".into(),
        "extra CO2 kg/yr".into(),
        "NPV".into(),
        "payback".into(),
    ]];
    let num =
        |x: Option<f64>, digits: usize| x.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"));
    let traffic_cells = |t: Option<&crate::worth::TrafficWorth>| {
        [
            num(t.map(|t| t.delay_vehicle_hours_per_year), 1),
            num(t.map(|t| t.extra_fuel_l_per_year), 1),
            num(t.map(|t| t.extra_co2_kg_per_year), 1),
        ]
    };
    for y in &year.site_years {
        let w = y.worth.as_ref();
        let money = w.and_then(|w| w.money.as_ref());
        let [delay, fuel, co2] = traffic_cells(w.and_then(|w| w.traffic.as_ref()));
        let payback = match money {
            None => "-".into(),
            Some(m) => m
                .payback_years
                .map_or("never".into(), |p| format!("{p:.1} yr")),
        };
        rows.push([
            y.site.clone(),
            delay,
            fuel,
            co2,
            num(money.map(|m| m.npv), 0),
            payback,
        ]);
    }
    if let Some(network) = &worth.network {
        let [delay, fuel, co2] = traffic_cells(Some(network));
        rows.push(["network".into(), delay, fuel, co2, "-".into(), "-".into()]);
    }
    let widths: Vec<usize> = (0..6)
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0) + 2)
        .collect();
    let mut out = String::new();
    if let Some(e) = &worth.economics {
        let currency = if e.currency.is_empty() {
            "money units"
        } else {
            &e.currency
        };
        let _ = writeln!(
            out,
            "worth (NPV in {currency} over {} years at {} %):",
            e.lifetime_years,
            100.0 * e.discount_rate
        );
    } else {
        let _ = writeln!(out, "cost to traffic against the baseline:");
    }
    for r in &rows {
        let _ = write!(out, "{:<w$}", r[0], w = widths[0]);
        for (cell, w) in r.iter().zip(&widths).skip(1) {
            let _ = write!(out, "{cell:>w$}");
        }
        out.push('\n');
    }
    for y in &year.site_years {
        if let Some(w) = &y.worth {
            let _ = writeln!(out, "{}", w.net_energy);
        }
    }
    if worth.baseline.is_some() {
        let _ = writeln!(out, "{}", crate::worth::WHERE_IT_MAKES_SENSE);
        if worth.arrived_with_bumps_only + worth.arrived_in_baseline_only > 0 {
            let _ = writeln!(
                out,
                "not paired (arrived in one run only, over all SUMO runs): {} with the bumps, {} in the baseline",
                worth.arrived_with_bumps_only, worth.arrived_in_baseline_only
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_site_id_widens_its_column() {
        let rows = vec![
            cells(["site", "kWh/year"]),
            cells(["entry", "14.6"]),
            cells(["a_very_long_lane_id_from_osm_0", "123456.7"]),
        ];
        let text = columns(&rows, &[0]);
        insta::assert_snapshot!(text, @r"
        site                            kWh/year
        entry                               14.6
        a_very_long_lane_id_from_osm_0  123456.7
        ");
    }
}
