//! Stage 5, the worth: what each site's bumps cost traffic against the baseline (SUMO's paired
//! runs, [`crate::traffic::baseline`]), the net energy said plainly, and money
//! (`[economics]`). It reads the year and fills each site's [`SiteWorth`].

use crate::scenario::sumo::Baseline;
use crate::scenario::Scenario;
use crate::traffic::baseline::{BaselineRun, TrafficCost};
use crate::year::{SiteYear, J_PER_KWH};
use serde::Serialize;

/// What a site's bumps cost the vehicles in a year (mean over the replications), against the
/// baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrafficWorth {
    /// The vehicles the figures per crossing are per: the site's crossings, or the network's
    /// vehicles that arrived in both runs.
    pub vehicles_per_year: f64,
    pub delay_vehicle_hours_per_year: f64,
    pub extra_fuel_l_per_year: f64,
    pub extra_co2_kg_per_year: f64,
    /// The extra fuel at its heating value: the energy the vehicles burn for the bump.
    pub extra_fuel_energy_kwh_per_year: f64,
    /// The same per vehicle that crossed (or, for the network, per vehicle that arrived).
    pub delay_s_per_crossing: f64,
    pub extra_fuel_ml_per_crossing: f64,
    pub extra_co2_g_per_crossing: f64,
}

/// A site's worth in money, per `[economics]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Money {
    pub energy_value_per_year: f64,
    /// Time and fuel lost, priced; None without a baseline (not counted then).
    pub traffic_cost_per_year: Option<f64>,
    pub maintenance_per_year: f64,
    pub capital_cost: f64,
    /// Net present value over the lifetime at the discount rate.
    pub npv: f64,
    /// Capital over the yearly net; None (null) when the yearly net is not positive: never.
    pub payback_years: Option<f64>,
}

/// A site's worth, flattened into its record in summary.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SiteWorth {
    #[serde(flatten)]
    pub traffic: Option<TrafficWorth>,
    #[serde(flatten)]
    pub money: Option<Money>,
    /// Which is larger: the energy to the load, the energy taken from the vehicles, the extra
    /// fuel's energy.
    pub net_energy: String,
}

/// The run's worth beyond its sites: in summary.json's `worth`.
#[derive(Debug, Clone, Serialize)]
pub struct Worth {
    /// What the bumps were compared with.
    pub baseline: Option<BaselineRecord>,
    /// Every vehicle that arrived in both runs, whether it crossed a site or not.
    pub network: Option<TrafficWorth>,
    /// Vehicles that arrived in one run only, over all SUMO runs: not paired, not counted.
    pub arrived_with_bumps_only: usize,
    pub arrived_in_baseline_only: usize,
    pub economics: Option<crate::scenario::economics::Economics>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BaselineRecord {
    /// "no bumps", or "bump edges at <speed> m/s".
    pub street: String,
    pub speed_limit_mps: Option<f64>,
    pub fuel_density_kg_per_l: f64,
    pub fuel_heating_value_mj_per_kg: f64,
}

/// Fills each site's worth in `site_years` and gives the run's; None when the run has neither a
/// baseline nor `[economics]`.
pub fn assess(
    scenario: &Scenario,
    runs: &[BaselineRun],
    site_years: &mut [SiteYear],
) -> Option<Worth> {
    let baseline = scenario.sumo.as_ref().and_then(|s| s.baseline.as_ref());
    if baseline.is_none() && scenario.economics.is_none() {
        return None;
    }
    let yearly = |cost: &dyn Fn(&BaselineRun) -> Option<&TrafficCost>| -> TrafficCost {
        yearly_cost(scenario, runs, cost)
    };
    for (i, site) in site_years.iter_mut().enumerate() {
        let traffic = baseline.map(|b| {
            let cost = yearly(&|r| r.sites.get(i));
            traffic_worth(b, &cost, site.vehicles_per_year)
        });
        let money = scenario
            .economics
            .as_ref()
            .map(|e| money(e, site, traffic.as_ref()));
        let net_energy = net_energy(site, traffic.as_ref());
        site.worth = Some(SiteWorth {
            traffic,
            money,
            net_energy,
        });
    }
    let network = baseline.map(|b| {
        let cost = yearly(&|r| Some(&r.network));
        traffic_worth(b, &cost, cost.vehicles)
    });
    Some(Worth {
        baseline: baseline.map(|b| BaselineRecord {
            street: match b.speed_limit_mps {
                None => "no bumps".into(),
                Some(v) => format!("bump edges at {} m/s", v),
            },
            speed_limit_mps: b.speed_limit_mps,
            fuel_density_kg_per_l: b.fuel_density_kg_per_l,
            fuel_heating_value_mj_per_kg: b.fuel_heating_value_mj_per_kg,
        }),
        network,
        arrived_with_bumps_only: runs.iter().map(|r| r.arrived_with_bumps_only).sum(),
        arrived_in_baseline_only: runs.iter().map(|r| r.arrived_in_baseline_only).sum(),
        economics: scenario.economics.clone(),
    })
}

/// A cost over the year: each day type's days (weighted by the monthly factors) times its mean
/// over the replications, as the year's energy is reckoned.
fn yearly_cost(
    scenario: &Scenario,
    runs: &[BaselineRun],
    cost: &dyn Fn(&BaselineRun) -> Option<&TrafficCost>,
) -> TrafficCost {
    let reps = f64::from(scenario.replications);
    let mut total = TrafficCost::default();
    for (day_type, w) in scenario.calendar.weights() {
        for run in runs.iter().filter(|r| r.day_type == day_type) {
            let Some(c) = cost(run) else { continue };
            let k = w.weighted_days / reps;
            total.vehicles += k * c.vehicles;
            total.delay_s += k * c.delay_s;
            total.fuel_mg += k * c.fuel_mg;
            total.co2_mg += k * c.co2_mg;
        }
    }
    total
}

fn traffic_worth(baseline: &Baseline, cost: &TrafficCost, crossings: f64) -> TrafficWorth {
    let fuel_kg = cost.fuel_mg * 1e-6;
    let per = |x: f64| if crossings > 0.0 { x / crossings } else { 0.0 };
    TrafficWorth {
        vehicles_per_year: crossings,
        delay_vehicle_hours_per_year: cost.delay_s / 3600.0,
        extra_fuel_l_per_year: fuel_kg / baseline.fuel_density_kg_per_l,
        extra_co2_kg_per_year: cost.co2_mg * 1e-6,
        extra_fuel_energy_kwh_per_year: fuel_kg * baseline.fuel_heating_value_mj_per_kg * 1e6
            / J_PER_KWH,
        delay_s_per_crossing: per(cost.delay_s),
        extra_fuel_ml_per_crossing: per(1e3 * fuel_kg / baseline.fuel_density_kg_per_l),
        extra_co2_g_per_crossing: per(cost.co2_mg * 1e-3),
    }
}

fn money(
    e: &crate::scenario::economics::Economics,
    site: &SiteYear,
    traffic: Option<&TrafficWorth>,
) -> Money {
    let lanes = site.lanes as f64;
    let energy_value_per_year = site.yearly_kwh_mean * e.electricity_price_per_kwh;
    let traffic_cost_per_year = traffic.and_then(|t| {
        Some(
            t.delay_vehicle_hours_per_year * e.value_of_time_per_vehicle_hour?
                + t.extra_fuel_l_per_year * e.fuel_price_per_l?,
        )
    });
    let maintenance_per_year = e.maintenance_per_lane_per_year * lanes;
    let capital_cost = e.capital_cost_per_lane * lanes;
    let net = energy_value_per_year - traffic_cost_per_year.unwrap_or(0.0) - maintenance_per_year;
    Money {
        energy_value_per_year,
        traffic_cost_per_year,
        maintenance_per_year,
        capital_cost,
        npv: net * e.present_value_factor() - capital_cost,
        payback_years: (net > 0.0).then(|| capital_cost / net),
    }
}

/// The site's energies in one sentence: which is larger, and by how much.
fn net_energy(site: &SiteYear, traffic: Option<&TrafficWorth>) -> String {
    let kwh = |x: f64| format!("{} kWh/yr", round3(x));
    let load = site.yearly_kwh_mean;
    let taken = site.energy_from_vehicles_kwh_per_year;
    let mut text = format!(
        "{}: the vehicles put {} into the cover, of which {} ({:.0} %) reaches the load",
        site.site,
        kwh(taken),
        kwh(load),
        if taken > 0.0 {
            100.0 * load / taken
        } else {
            0.0
        }
    );
    if let Some(t) = traffic {
        let fuel = t.extra_fuel_energy_kwh_per_year;
        let relation = if fuel > load && load > 0.0 {
            format!("{:.0} times the energy to the load", fuel / load)
        } else if fuel > load {
            "more than the energy to the load".to_string()
        } else {
            "less than the energy to the load".to_string()
        };
        text.push_str(&format!(
            "; slowing down for it makes them burn {} more fuel ({} l/yr), {relation}",
            kwh(fuel),
            round3(t.extra_fuel_l_per_year)
        ));
    }
    text.push('.');
    text
}

/// Three significant digits, for sentences.
fn round3(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(2 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// The one sentence on where a bump makes sense anyway, said with every baseline run.
pub const WHERE_IT_MAKES_SENSE: &str = "A bump harvests energy the vehicles would otherwise keep; it makes sense where they must slow down in any case (a gate, a pedestrian crossing, a parking entrance): compare with that by `[sumo] baseline = { speed = \"8mph\" }`, which keeps the bump's edge at that speed limit instead of removing it.";
