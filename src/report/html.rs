//! `bumpyield run --report`: one self-contained HTML file (inline SVG, no network) with the
//! scenario's year in pictures, rendered from a template.

use crate::report::figures::{self, Ranked};
use crate::report::map::{network_map, MapLane};
use crate::report::plots::{svg_string, BarFigure, ColumnFigure};
use crate::report::style::{fixed_or_dash, percent};
use crate::report::DailyEnergy;
use crate::scenario::comfort::COMFORT_BANDS;
use crate::scenario::Scenario;
use crate::year::{Candidate, SiteYear, Year};
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;

const TEMPLATE: &str = include_str!("templates/report.html");
const SCAN_TEMPLATE: &str = include_str!("templates/scan.html");
const COMPARE_TEMPLATE: &str = include_str!("templates/compare.html");

#[derive(Serialize)]
struct ClassRow {
    name: String,
    crossings: String,
    energy: String,
    comfort: String,
}

/// Renders the report of a run from its year; `ranking` is the design ranking (empty with one
/// design).
pub fn render(scenario: &Scenario, year: &Year, ranking: &[Candidate]) -> Result<String> {
    let years = &year.site_years;
    let mut charts = BTreeMap::new();
    let site_rows: Vec<Ranked<'_>> = years
        .iter()
        .map(|y| Ranked {
            name: &y.site,
            kwh: y.yearly_kwh_mean,
            p50: y.yearly_kwh_p50,
            p90: y.yearly_kwh_p90,
        })
        .collect();
    let mut site_rows = site_rows;
    site_rows.sort_by(|a, b| b.kwh.total_cmp(&a.kwh).then_with(|| a.name.cmp(b.name)));
    charts.insert(
        "site_ranking",
        figures::ranking(
            "site-ranking",
            "Yearly energy to the load per site",
            &site_rows,
        ),
    );
    if !ranking.is_empty() {
        charts.insert("design_ranking", design_ranking(ranking));
    }
    if let Some(map) = site_map(scenario, year)? {
        charts.insert("map", map);
    }
    charts.insert("monthly", month_by_month(scenario, year));
    charts.insert("calendar", figures::calendar_strip(&scenario.calendar));
    plotted_charts(scenario, year, &mut charts)?;
    let sites: Vec<minijinja::Value> = years.iter().map(|y| site_context(scenario, y)).collect();
    let ranking_rows = ranking_table(ranking);
    render_page(
        "report.html",
        TEMPLATE,
        minijinja::context! {
            scenario => scenario_context(scenario),
            sites => sites,
            totals => minijinja::context! {
                kwh => format!("{:.1}", years.iter().map(|y| y.yearly_kwh_mean).sum::<f64>()),
                p50 => fixed_or_dash(year.all_sites_kwh_p50, 1),
                p90 => fixed_or_dash(year.all_sites_kwh_p90, 1),
                vehicles => format!("{:.0}", years.iter().map(|y| y.vehicles_per_year).sum::<f64>()),
            },
            classes => class_rows(year),
            comfort_bands => comfort_bands(&year.classes),
            charts => charts,
            ranking => ranking_rows,
            speed_unit => scenario.speed_unit.label(),
            defaults => scenario.defaults,
            worth => worth_context(year),
        },
    )
}

/// A ranking's rows as the report's and the compare page's tables show them.
fn ranking_table(ranking: &[Candidate]) -> Vec<minijinja::Value> {
    ranking
        .iter()
        .enumerate()
        .map(|(i, c)| {
            minijinja::context! {
                rank => i + 1, name => c.name, kwh => format!("{:.1}", c.yearly_kwh),
                p50 => fixed_or_dash(c.yearly_kwh_p50, 1), p90 => fixed_or_dash(c.yearly_kwh_p90, 1),
                vehicles => format!("{:.0}", c.vehicles_per_year),
                comfort => percent(c.share_over_comfort),
            }
        })
        .collect()
}

/// The "Is it worth it" section: per site the cost to traffic, the energies and the money, the
/// net-energy sentences; None without a baseline or `[economics]`.
fn worth_context(year: &Year) -> Option<minijinja::Value> {
    let worth = year.worth.as_ref()?;
    let cell =
        |x: Option<f64>, digits: usize| x.map_or_else(|| "–".into(), |v| format!("{v:.digits$}"));
    let traffic_cells = |t: Option<&crate::worth::TrafficWorth>| {
        minijinja::context! {
            delay => cell(t.map(|t| t.delay_vehicle_hours_per_year), 1),
            fuel => cell(t.map(|t| t.extra_fuel_l_per_year), 1),
            co2 => cell(t.map(|t| t.extra_co2_kg_per_year), 1),
            fuel_kwh => cell(t.map(|t| t.extra_fuel_energy_kwh_per_year), 1),
        }
    };
    let mut rows: Vec<minijinja::Value> = year
        .site_years
        .iter()
        .map(|y| {
            let w = y.worth.as_ref();
            let money = w.and_then(|w| w.money.as_ref());
            minijinja::context! {
                site => y.site,
                kwh => format!("{:.2}", y.yearly_kwh_mean),
                from_vehicles => format!("{:.2}", y.energy_from_vehicles_kwh_per_year),
                traffic => traffic_cells(w.and_then(|w| w.traffic.as_ref())),
                value => cell(money.map(|m| m.energy_value_per_year), 2),
                traffic_cost => cell(money.and_then(|m| m.traffic_cost_per_year), 0),
                npv => cell(money.map(|m| m.npv), 0),
                payback => money.map_or("–".into(), |m| m.payback_years.map_or("never".into(), |p| format!("{p:.1} years"))),
            }
        })
        .collect();
    if let Some(network) = &worth.network {
        rows.push(minijinja::context! {
            site => "network", kwh => "–", from_vehicles => "–",
            traffic => traffic_cells(Some(network)),
            value => "–", traffic_cost => "–", npv => "–", payback => "–",
        });
    }
    let sentences: Vec<&str> = year
        .site_years
        .iter()
        .filter_map(|y| y.worth.as_ref().map(|w| w.net_energy.as_str()))
        .collect();
    Some(minijinja::context! {
        rows => rows,
        sentences => sentences,
        baseline => worth.baseline.as_ref().map(|b| b.street.clone()),
        anyway => crate::worth::WHERE_IT_MAKES_SENSE,
        unpaired => worth.arrived_with_bumps_only + worth.arrived_in_baseline_only,
        with_bumps_only => worth.arrived_with_bumps_only,
        baseline_only => worth.arrived_in_baseline_only,
        economics => worth.economics.as_ref().map(|e| minijinja::context! {
            currency => e.currency, lifetime => e.lifetime_years, rate => format!("{}", 100.0 * e.discount_rate),
        }),
    })
}

/// The table of the vehicle classes: crossings per year, mean energy, share over the threshold.
fn class_rows(year: &Year) -> Vec<ClassRow> {
    year.classes
        .iter()
        .map(|(name, t)| ClassRow {
            name: name.clone(),
            crossings: format!("{:.0}", t.crossings),
            energy: format!("{:.1}", t.energy_j / t.crossings.max(1e-12)),
            comfort: percent(t.over_comfort / t.crossings.max(1e-12)),
        })
        .collect()
}

/// The designs on the same traffic, best first, with their P50–P90 whiskers.
fn design_ranking(ranking: &[Candidate]) -> String {
    let rows: Vec<Ranked<'_>> = ranking
        .iter()
        .map(|c| Ranked {
            name: &c.name,
            kwh: c.yearly_kwh,
            p50: c.yearly_kwh_p50,
            p90: c.yearly_kwh_p90,
        })
        .collect();
    figures::ranking(
        "design-ranking",
        "Yearly energy to the load per design, all sites, same traffic",
        &rows,
    )
}

/// One site in the report: its figures of the summary, its day types (energy per day in Wh
/// when it makes less than 0.1 kWh a day) and its year by day type.
fn site_context(scenario: &Scenario, y: &SiteYear) -> minijinja::Value {
    let weights = scenario.calendar.weights();
    let unit = DailyEnergy::of(y.kwh_per_day.values());
    let by_day_type: Vec<(String, f64)> = y
        .kwh_per_day
        .iter()
        .map(|(d, v)| {
            (
                d.clone(),
                v * weights.get(d).map_or(0.0, |w| w.weighted_days),
            )
        })
        .collect();
    let chart = figures::day_types(
        &format!("day-types-{}", y.site),
        &format!("{}: kWh per year by day type, and the year", y.site),
        &by_day_type,
        &Ranked {
            name: &y.site,
            kwh: y.yearly_kwh_mean,
            p50: y.yearly_kwh_p50,
            p90: y.yearly_kwh_p90,
        },
    );
    let days: Vec<_> = y
        .kwh_per_day
        .iter()
        .map(|(d, kwh)| {
            minijinja::context! {
                day_type => d,
                days => weights.get(d).map_or(0, |w| w.days),
                vehicles => format!("{:.1}", y.vehicles_per_day.get(d).copied().unwrap_or(0.0)),
                energy_per_day => unit.show(*kwh),
            }
        })
        .collect();
    minijinja::context! {
        site => y.site, name => y.name, chart => chart, days => days,
        kwh => format!("{:.1}", y.yearly_kwh_mean),
        p50 => fixed_or_dash(y.yearly_kwh_p50, 1), p90 => fixed_or_dash(y.yearly_kwh_p90, 1),
        vehicles => format!("{:.0}", y.vehicles_per_year),
        per_1000 => format!("{:.3}", y.kwh_per_1000_vehicles),
        comfort => percent(y.share_over_comfort),
    }
}

/// The year month by month (all sites), each month's factor under it.
fn month_by_month(scenario: &Scenario, year: &Year) -> String {
    let calendar = &scenario.calendar;
    let per_day = |day_type: &str| {
        year.site_years
            .iter()
            .map(|y| y.kwh_per_day.get(day_type).copied().unwrap_or(0.0))
            .sum()
    };
    figures::monthly(
        &figures::kwh_by_month(calendar, &per_day),
        &calendar.monthly_factors,
    )
}

/// The map of a scenario whose sites are on a SUMO network: every lane in grey, each site's
/// lanes coloured by its kWh/yr and labelled; None without a network.
fn site_map(scenario: &Scenario, year: &Year) -> Result<Option<String>> {
    let Some(setup) = &scenario.sumo else {
        return Ok(None);
    };
    let net = sumo_bridge::net::read_network(&setup.demand.net).context("the map's network")?;
    let lanes: Vec<Vec<(f64, f64)>> = net.lanes.values().map(|l| l.shape.clone()).collect();
    let mut on_map = Vec::new();
    for (placement, y) in setup.placements.iter().zip(&year.site_years) {
        for (i, lane) in placement.lanes.iter().enumerate() {
            let Some(info) = net.lanes.get(lane) else {
                continue;
            };
            on_map.push(MapLane {
                shape: &info.shape,
                kwh_per_year: y.yearly_kwh_mean,
                label: (i == 0).then(|| format!("{} ({:.1} kWh/yr)", y.site, y.yearly_kwh_mean)),
            });
        }
    }
    Ok(Some(network_map(&lanes, &on_map)))
}

/// The charts drawn by [`crate::report::plots`]: energy per crossing by class, speeds, the
/// hourly profiles and comfort, each given its id.
fn plotted_charts(
    scenario: &Scenario,
    year: &Year,
    charts: &mut BTreeMap<&'static str, String>,
) -> Result<()> {
    let classes = &year.classes;
    let bars = |id: &str, title: &str, y: &str, bars: Vec<(String, f64)>| {
        let svg = svg_string(&BarFigure {
            title: title.into(),
            y_label: y.into(),
            bars,
            marks: vec![],
        })?;
        Ok::<_, anyhow::Error>(figures::with_id(&svg, id))
    };
    let share = |t: &crate::year::Tally| t.crossings.max(1e-12);
    charts.insert(
        "per_class",
        bars(
            "per-class",
            "Mean energy to the load per crossing",
            "J per crossing",
            classes
                .iter()
                .map(|(n, t)| (n.clone(), t.energy_j / share(t)))
                .collect(),
        )?,
    );
    charts.insert(
        "comfort",
        bars(
            "comfort",
            &format!("Crossings over {}", scenario.comfort.threshold_label()),
            "share of crossings (%)",
            classes
                .iter()
                .map(|(n, t)| (n.clone(), 100.0 * t.over_comfort / share(t)))
                .collect(),
        )?,
    );
    let columns = |id: &str, title: &str, x: &str, y: &str, columns: Vec<(f64, f64, f64)>| {
        let svg = svg_string(&ColumnFigure {
            title: title.into(),
            x_label: x.into(),
            y_label: y.into(),
            columns,
        })?;
        Ok::<_, anyhow::Error>(figures::with_id(&svg, id))
    };
    let unit = scenario.speed_unit;
    charts.insert(
        "speeds",
        columns(
            "speeds",
            "Crossing speeds over the year",
            &format!("speed at the bump ({})", unit.label()),
            "crossings per year",
            year.speeds
                .iter()
                .map(|(&b, &n)| (b as f64 * unit.bin(), (b + 1) as f64 * unit.bin(), n))
                .collect(),
        )?,
    );
    let hours = |f: &dyn Fn(&(f64, f64)) -> f64| -> Vec<(f64, f64, f64)> {
        year.hourly
            .iter()
            .enumerate()
            .map(|(h, v)| (h as f64, h as f64 + 1.0, f(v)))
            .collect()
    };
    charts.insert(
        "hourly",
        columns(
            "hourly",
            "Crossings per hour, mean day of the year (all sites)",
            "hour of the day",
            "crossings per hour",
            hours(&|v| v.0),
        )?,
    );
    charts.insert(
        "hourly_energy",
        columns(
            "hourly-energy",
            "Energy to the load per hour, mean day of the year (all sites)",
            "hour of the day",
            "Wh per hour",
            hours(&|v| v.1 / 3600.0),
        )?,
    );
    Ok(())
}

/// `bumpyield compare --report`: the ranking of the sites (`what` = "site") or the designs on
/// the same traffic, as a table and as bars with their P50–P90 whiskers, under the warnings
/// the comparison earned.
pub fn render_compare(
    scenario: &Scenario,
    what: &str,
    ranking: &[Candidate],
    warnings: &[String],
) -> Result<String> {
    let rows: Vec<Ranked<'_>> = ranking
        .iter()
        .map(|c| Ranked {
            name: &c.name,
            kwh: c.yearly_kwh,
            p50: c.yearly_kwh_p50,
            p90: c.yearly_kwh_p90,
        })
        .collect();
    let chart = if what == "site" {
        figures::ranking("site-ranking", "Yearly energy to the load per site", &rows)
    } else {
        design_ranking(ranking)
    };
    let table = ranking_table(ranking);
    render_page(
        "compare.html",
        COMPARE_TEMPLATE,
        minijinja::context! {
            scenario => scenario_context(scenario),
            what => what,
            ranking => table,
            chart => chart,
            warnings => warnings,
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
        .map(|(&(_, band), n)| minijinja::context! { band => band, share => percent(n / total.max(1e-12)) })
        .collect()
}

/// The scenario as the templates show it.
fn scenario_context(scenario: &Scenario) -> minijinja::Value {
    minijinja::context! {
        name => scenario.name, year => scenario.calendar.year,
        replications => crate::output::count(scenario.replications, "replication"),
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
    let best = &rows[..page.top.min(rows.len())];
    let unit = scenario.speed_unit;
    let ranking: Vec<_> = best
        .iter()
        .map(|r| minijinja::context! {
            rank => r.rank, lane => r.lane, kwh => format!("{:.2}", r.kwh_per_year),
            p50 => fixed_or_dash(r.kwh_p50, 2), p90 => fixed_or_dash(r.kwh_p90, 2),
            vehicles => format!("{:.0}", r.vehicles_per_year), per_1000 => format!("{:.3}", r.kwh_per_1000_vehicles),
            comfort => percent(r.share_over_comfort), speed => fixed_or_dash(r.mean_speed_mps.map(|v| v / unit.mps()), 1),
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
                speed_unit => unit.label(),
                kwh => format!("{:.1}", rows.iter().map(|r| r.kwh_per_year).sum::<f64>()),
            },
            map => map,
            bars => crate::report::map::ranking_bars(&bars),
            ranking => ranking,
            defaults => page.defaults,
        },
    )
}
