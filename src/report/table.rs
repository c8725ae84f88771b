//! The tables printed on the terminal: `run`'s kWh per day type and per year, `compare`'s
//! ranking.

use crate::scenario::Scenario;
use crate::year::{Candidate, SiteYear};

/// The short table printed by `run`: kWh per day type and per year, per site.
pub fn table(scenario: &Scenario, years: &[SiteYear]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} ({}, {} replication(s) per day type)",
        scenario.name, scenario.calendar.year, scenario.replications
    );
    let day_types: Vec<String> = scenario.calendar.weights().keys().cloned().collect();
    let _ = writeln!(
        out,
        "{:<12}{:<12}{:>14}{:>12}",
        "site", "day type", "vehicles/day", "kWh/day"
    );
    for y in years {
        for dt in &day_types {
            let _ = writeln!(
                out,
                "{:<12}{:<12}{:>14.1}{:>12.3}",
                y.site, dt, y.vehicles_per_day[dt], y.kwh_per_day[dt]
            );
        }
    }
    let _ = writeln!(
        out,
        "{:<12}{:>12}{:>10}{:>10}{:>14}{:>14}{:>12}",
        "site",
        "kWh/year",
        "P50",
        "P90",
        "vehicles/year",
        "kWh/1000 veh",
        &format!("> {} g", scenario.comfort_threshold_g)
    );
    let fmt_opt = |x: Option<f64>| x.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into());
    for y in years {
        let _ = writeln!(
            out,
            "{:<12}{:>12.1}{:>10}{:>10}{:>14.0}{:>14.3}{:>11.1}%",
            y.site,
            y.yearly_kwh_mean,
            fmt_opt(y.yearly_kwh_p50),
            fmt_opt(y.yearly_kwh_p90),
            y.vehicles_per_year,
            y.kwh_per_1000_vehicles,
            100.0 * y.share_over_comfort
        );
    }
    out
}

/// The ranking printed by `compare`.
pub fn ranking(scenario: &Scenario, what: &str, ranking: &[Candidate]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<6}{:<20}{:>12}{:>16}{:>14}",
        "rank",
        what,
        "kWh/year",
        "vehicles/year",
        &format!("> {} g", scenario.comfort_threshold_g)
    );
    for (i, c) in ranking.iter().enumerate() {
        let _ = writeln!(
            out,
            "{:<6}{:<20}{:>12.1}{:>16.0}{:>13.1}%",
            i + 1,
            c.name,
            c.yearly_kwh,
            c.vehicles_per_year,
            100.0 * c.share_over_comfort
        );
    }
    out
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
