//! summary.json: the run's inputs, settings, totals, every default applied and every warning.

use crate::report::CrossingsFormat;
use crate::scenario::Scenario;
use crate::traffic::TrafficPlan;
use crate::year::Year;
use serde_json::{json, Map, Value};

/// The version of summary.json's layout: raised when a key is renamed, moved or removed (a key
/// added leaves it), so that scripts reading the file can tell.
pub const SCHEMA_VERSION: u32 = 1;

/// What a run was asked for beyond its scenario.
pub struct RunSettings {
    pub balance_tol: f64,
    /// Whether `--balance-tol` was left to its default.
    pub balance_tol_defaulted: bool,
    /// How the crossing tables served the run.
    pub tables: crate::batch::tables::TableReport,
    /// `--crossings`: where the crossings went.
    pub crossings: CrossingsFormat,
}

/// The summary of a finished run. `timing` is the only part that varies between identical runs.
pub fn summary(
    scenario: &Scenario,
    plan: &TrafficPlan,
    year: &Year,
    settings: &RunSettings,
    warnings: &[String],
    timing: Value,
) -> Value {
    let years = &year.site_years;
    let day_types: Map<String, Value> = scenario
        .calendar
        .weights()
        .iter()
        .map(|(k, w)| {
            (
                k.clone(),
                json!({"days": w.days, "weighted_days": w.weighted_days}),
            )
        })
        .collect();
    let mut defaults = scenario.defaults.clone();
    if settings.balance_tol_defaulted {
        defaults.push(format!(
            "--balance-tol = {:e} (10 × rtol, at least 1e-7)",
            settings.balance_tol
        ));
    }
    let mut summary = json!({
        "schema_version": SCHEMA_VERSION,
        "scenario": scenario.name,
        "file": scenario.file.display().to_string(),
        "scenario_sha256": scenario.hash,
        "program": format!("bumpyield {}", env!("CARGO_PKG_VERSION")),
        "year": scenario.calendar.year,
        "seed": scenario.seed,
        "replications": scenario.replications,
        "comfort": scenario.comfort,
        "rtol": scenario.options.rtol,
        "balance_tol": settings.balance_tol,
        "crossing_tables": settings.tables,
        "crossings": crossings(settings.crossings),
        "day_types": day_types,
        "totals": {
            "yearly_kwh_mean": years.iter().map(|y| y.yearly_kwh_mean).sum::<f64>(),
            "vehicles_per_year": years.iter().map(|y| y.vehicles_per_year).sum::<f64>(),
            "crossings_simulated": year.rows - year.not_simulated.total(),
            "crossings_not_simulated": year.not_simulated,
        },
        "sites": years,
        "defaults_applied": defaults,
        "warnings": warnings,
        "notes": [
            "Monthly factors scale a day's energy and vehicles with its month's volume factor.",
            "P90 is the yearly energy exceeded in 90 % of the replications.",
            "Every crossing's energy balance was checked within balance_tol of the work on the cover (for a crossing from a table: every exact crossing the table was built from).",
            "Everything but `timing` is identical for the same scenario and seed, whatever the thread count."
        ],
        "timing": timing,
    });
    // As a site's: left out with one replication, so that a null never stands for a number.
    if let (Some(p50), Some(p90)) = (year.all_sites_kwh_p50, year.all_sites_kwh_p90) {
        summary["totals"]["yearly_kwh_p50"] = json!(p50);
        summary["totals"]["yearly_kwh_p90"] = json!(p90);
    }
    if let Some(worth) = &year.worth {
        summary["worth"] = json!(worth);
    }
    if let Some(setup) = &scenario.sumo {
        if let Some(version) = &plan.sumo_version {
            summary["sumo_version"] = json!(version);
        }
        summary["sumo_inputs_sha256"] = json!(setup.demand.inputs_sha256);
        summary["sumo_runs"] = json!(plan.sumo_runs);
    }
    summary
}

/// summary.json's `crossings`: the `--crossings` format and the file written, if any.
fn crossings(format: CrossingsFormat) -> Value {
    let mut entry = json!({ "format": format });
    if let Some(file) = format.file() {
        entry["file"] = json!(file);
    }
    entry
}
