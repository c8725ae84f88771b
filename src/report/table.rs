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
        &format!("> {}", scenario.comfort.threshold_label())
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
        &format!("> {}", scenario.comfort.threshold_label())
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
