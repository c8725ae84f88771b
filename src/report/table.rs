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
    let (comfort, w) = comfort_column(scenario, 12);
    let _ = writeln!(
        out,
        "{:<12}{:>12}{:>10}{:>10}{:>14}{:>14}{comfort:>w$}",
        "site", "kWh/year", "P50", "P90", "vehicles/year", "kWh/1000 veh",
    );
    let fmt_opt = |x: Option<f64>| x.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into());
    for y in years {
        let _ = writeln!(
            out,
            "{:<12}{:>12.1}{:>10}{:>10}{:>14.0}{:>14.3}{:>pct$.1}%",
            y.site,
            y.yearly_kwh_mean,
            fmt_opt(y.yearly_kwh_p50),
            fmt_opt(y.yearly_kwh_p90),
            y.vehicles_per_year,
            y.kwh_per_1000_vehicles,
            100.0 * y.share_over_comfort,
            pct = w - 1
        );
    }
    out
}

/// The comfort column's header ("> 0.5 g", "> VDV 1.7 m/s^1.75") and its width: at least
/// `least`, and a space wider than the header.
fn comfort_column(scenario: &Scenario, least: usize) -> (String, usize) {
    let header = format!("> {}", scenario.comfort.threshold_label());
    let width = least.max(header.chars().count() + 1);
    (header, width)
}

/// The ranking printed by `compare`.
pub fn ranking(scenario: &Scenario, what: &str, ranking: &[Candidate]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let (comfort, w) = comfort_column(scenario, 14);
    let _ = writeln!(
        out,
        "{:<6}{:<20}{:>12}{:>16}{comfort:>w$}",
        "rank", what, "kWh/year", "vehicles/year",
    );
    for (i, c) in ranking.iter().enumerate() {
        let _ = writeln!(
            out,
            "{:<6}{:<20}{:>12.1}{:>16.0}{:>pct$.1}%",
            i + 1,
            c.name,
            c.yearly_kwh,
            c.vehicles_per_year,
            100.0 * c.share_over_comfort,
            pct = w - 1
        );
    }
    out
}
