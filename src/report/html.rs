//! `bumpyield run --report`: one self-contained HTML file (inline SVG, no network) with the
//! scenario's year in pictures, rendered from a template.

use crate::report::plots::{svg_string, BarFigure, ColumnFigure};
use crate::scenario::comfort::COMFORT_BANDS;
use crate::scenario::Scenario;
use crate::year::{Candidate, Year, SPEED_BIN_KMH};
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;

const TEMPLATE: &str = include_str!("templates/report.html");
const SCAN_TEMPLATE: &str = include_str!("templates/scan.html");

#[derive(Serialize)]
struct ClassRow {
    name: String,
    crossings: String,
    energy: String,
    comfort: String,
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// Renders the report of a run from its year.
pub fn render(scenario: &Scenario, year: &Year, ranking: &[Candidate]) -> Result<String> {
    let weights = scenario.calendar.weights();
    let classes = &year.classes;
    let hourly = &year.hourly;
    let speeds = &year.speeds;
    let years = &year.site_years;
    let class_rows: Vec<ClassRow> = classes
        .iter()
        .map(|(name, t)| ClassRow {
            name: name.clone(),
            crossings: format!("{:.0}", t.crossings),
            energy: format!("{:.1}", t.energy_j / t.crossings.max(1e-12)),
            comfort: pct(t.over_comfort / t.crossings.max(1e-12)),
        })
        .collect();
    let bars = |title: &str, y: &str, bars: Vec<(String, f64)>| {
        svg_string(&BarFigure {
            title: title.into(),
            y_label: y.into(),
            bars,
            marks: vec![],
        })
    };
    let mut charts = BTreeMap::new();
    charts.insert(
        "energy_by_class",
        bars(
            "Mean energy to the load per crossing",
            "J per crossing",
            classes
                .iter()
                .map(|(n, t)| (n.clone(), t.energy_j / t.crossings.max(1e-12)))
                .collect(),
        )?,
    );
    charts.insert(
        "comfort",
        bars(
            &format!("Crossings over {}", scenario.comfort.threshold_label()),
            "share of crossings (%)",
            classes
                .iter()
                .map(|(n, t)| (n.clone(), 100.0 * t.over_comfort / t.crossings.max(1e-12)))
                .collect(),
        )?,
    );
    let columns = |title: &str, x: &str, y: &str, columns: Vec<(f64, f64, f64)>| {
        svg_string(&ColumnFigure {
            title: title.into(),
            x_label: x.into(),
            y_label: y.into(),
            columns,
        })
    };
    charts.insert(
        "speeds",
        columns(
            "Crossing speeds over the year",
            "speed at the bump (km/h)",
            "crossings per year",
            speeds
                .iter()
                .map(|(&b, &n)| (b as f64 * SPEED_BIN_KMH, (b + 1) as f64 * SPEED_BIN_KMH, n))
                .collect(),
        )?,
    );
    charts.insert(
        "crossings_by_hour",
        columns(
            "Crossings per hour, mean day of the year (all sites)",
            "hour of the day",
            "crossings per hour",
            hourly
                .iter()
                .enumerate()
                .map(|(h, v)| (h as f64, h as f64 + 1.0, v.0))
                .collect(),
        )?,
    );
    charts.insert(
        "energy_by_hour",
        columns(
            "Energy to the load per hour, mean day of the year (all sites)",
            "hour of the day",
            "Wh per hour",
            hourly
                .iter()
                .enumerate()
                .map(|(h, v)| (h as f64, h as f64 + 1.0, v.1 / 3600.0))
                .collect(),
        )?,
    );
    if !ranking.is_empty() {
        charts.insert(
            "ranking",
            bars(
                "Yearly energy per design candidate",
                "kWh per year",
                ranking
                    .iter()
                    .map(|c| (c.name.clone(), c.yearly_kwh))
                    .collect(),
            )?,
        );
    }
    let mut sites = Vec::new();
    for y in years {
        let mut marks = vec![];
        if let (Some(p50), Some(p90)) = (y.yearly_kwh_p50, y.yearly_kwh_p90) {
            marks.push((format!("P50 {p50:.1} kWh"), p50));
            marks.push((format!("P90 {p90:.1} kWh"), p90));
        }
        let mut bars: Vec<(String, f64)> = y
            .kwh_per_day
            .iter()
            .map(|(d, v)| {
                (
                    d.clone(),
                    v * weights.get(d).map_or(0.0, |w| w.weighted_days),
                )
            })
            .collect();
        bars.push(("year".into(), y.yearly_kwh_mean));
        let chart = svg_string(&BarFigure {
            title: format!("{}: kWh per year by day type, and the year's total", y.site),
            y_label: "kWh per year".into(),
            bars,
            marks,
        })?;
        let days: Vec<_> = y
            .kwh_per_day
            .iter()
            .map(|(d, kwh)| {
                minijinja::context! {
                    day_type => d,
                    days => weights.get(d).map_or(0, |w| w.days),
                    vehicles => format!("{:.1}", y.vehicles_per_day.get(d).copied().unwrap_or(0.0)),
                    kwh_per_day => format!("{kwh:.3}"),
                }
            })
            .collect();
        sites.push(minijinja::context! {
            site => y.site, name => y.name, chart => chart, days => days,
            kwh => format!("{:.1}", y.yearly_kwh_mean),
            p50 => y.yearly_kwh_p50.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into()),
            p90 => y.yearly_kwh_p90.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into()),
            vehicles => format!("{:.0}", y.vehicles_per_year),
            per_1000 => format!("{:.3}", y.kwh_per_1000_vehicles),
            comfort => pct(y.share_over_comfort),
        });
    }
    let ranking_rows: Vec<_> = ranking
        .iter()
        .enumerate()
        .map(|(i, c)| minijinja::context! { rank => i + 1, name => c.name, kwh => format!("{:.1}", c.yearly_kwh), comfort => pct(c.share_over_comfort) })
        .collect();
    render_page(
        "report.html",
        TEMPLATE,
        minijinja::context! {
            scenario => scenario_context(scenario),
            sites => sites,
            totals => minijinja::context! {
                kwh => format!("{:.1}", years.iter().map(|y| y.yearly_kwh_mean).sum::<f64>()),
                vehicles => format!("{:.0}", years.iter().map(|y| y.vehicles_per_year).sum::<f64>()),
            },
            classes => class_rows,
            comfort_bands => comfort_bands(&year.classes),
            charts => charts,
            ranking => ranking_rows,
            defaults => scenario.defaults,
        },
    )
}

/// The share of simulated crossings in each ISO 2631-1 Annex C band of their MTVV.
fn comfort_bands(classes: &BTreeMap<String, crate::year::Tally>) -> Vec<minijinja::Value> {
    let mut counts = [0.0; COMFORT_BANDS.len()];
    for t in classes.values() {
        for (sum, n) in counts.iter_mut().zip(&t.comfort_bands) {
            *sum += n;
        }
    }
    let total: f64 = counts.iter().sum();
    COMFORT_BANDS
        .iter()
        .zip(counts)
        .map(|(&(_, band), n)| minijinja::context! { band => band, share => pct(n / total.max(1e-12)) })
        .collect()
}

/// The scenario as the templates show it.
fn scenario_context(scenario: &Scenario) -> minijinja::Value {
    minijinja::context! {
        name => scenario.name, year => scenario.calendar.year, replications => scenario.replications,
        seed => scenario.seed, rtol => format!("{:e}", scenario.options.rtol), file => scenario.file.display().to_string(),
        hash => scenario.hash, program => format!("bumpyield {}", env!("CARGO_PKG_VERSION")),
        comfort_threshold => scenario.comfort.threshold_label(),
        comfort_measure => scenario.comfort.metric.describe(),
    }
}

/// Renders `template` (named `name`) with `context`, HTML escaped.
fn render_page(name: &str, template: &str, context: minijinja::Value) -> Result<String> {
    let mut env = minijinja::Environment::new();
    env.set_auto_escape_callback(|_| minijinja::AutoEscape::Html);
    env.add_template(name, template)
        .context("report template")?;
    env.get_template(name)
        .context("report template")?
        .render(context)
        .context("cannot render the report")
}

/// What the scan report says besides its rows.
pub struct ScanPage<'a> {
    pub design: &'a str,
    /// The filters and the loop's position, in words.
    pub filters: String,
    pub position: String,
    pub without_vehicles: usize,
    /// The candidates labelled and listed.
    pub top: usize,
    /// Every default applied (the scenario's and the scan's).
    pub defaults: &'a [String],
}

/// `bumpyield scan --report`: the network map with the candidates coloured by kWh/yr and the
/// best `page.top` labelled, and the ranking as a table and bars.
pub fn render_scan(
    scenario: &Scenario,
    rows: &[crate::scan::ScanRow],
    map: &str,
    page: &ScanPage<'_>,
) -> Result<String> {
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map(f).unwrap_or_else(|| "-".into());
    let best = &rows[..page.top.min(rows.len())];
    let ranking: Vec<_> = best
        .iter()
        .map(|r| minijinja::context! {
            rank => r.rank, lane => r.lane, kwh => format!("{:.2}", r.kwh_per_year),
            p50 => opt(r.kwh_p50, &|v| format!("{v:.2}")), p90 => opt(r.kwh_p90, &|v| format!("{v:.2}")),
            vehicles => format!("{:.0}", r.vehicles_per_year), per_1000 => format!("{:.3}", r.kwh_per_1000_vehicles),
            comfort => pct(r.share_over_comfort), speed => opt(r.mean_speed_mps, &|v| format!("{:.1}", v * 3.6)),
        })
        .collect();
    let bars: Vec<(String, f64)> = best
        .iter()
        .map(|r| (r.lane.clone(), r.kwh_per_year))
        .collect();
    render_page(
        "scan.html",
        SCAN_TEMPLATE,
        minijinja::context! {
            scenario => scenario_context(scenario),
            scan => minijinja::context! {
                design => page.design, candidates => rows.len(), filters => page.filters,
                position => page.position, without_vehicles => page.without_vehicles, top => best.len(),
                kwh => format!("{:.1}", rows.iter().map(|r| r.kwh_per_year).sum::<f64>()),
            },
            map => map,
            bars => crate::report::map::ranking_bars(&bars),
            ranking => ranking,
            defaults => page.defaults,
        },
    )
}
