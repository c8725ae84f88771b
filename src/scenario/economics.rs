//! `[economics]`: the prices a site's worth is reckoned in. Prices are local and change, so
//! bumpyield sets none by default: the electricity price, the harvester's capital cost and its
//! lifetime are required, and the fuel price and the value of time with a baseline (they
//! price the bumps' cost to traffic). Only the maintenance (none unless given) and the discount
//! rate have defaults, recorded under `defaults_applied`.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// The discount rate when none is given: the social discount rate the European Commission's
/// "Guide to Cost-Benefit Analysis of Investment Projects" (2014, §2.8.1) recommends for
/// public investment outside the Cohesion Fund countries (5 % within them).
pub const DEFAULT_DISCOUNT_RATE: f64 = 0.03;

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEconomics {
    currency: Option<String>,
    electricity_price_per_kwh: Option<f64>,
    fuel_price_per_l: Option<f64>,
    value_of_time_per_vehicle_hour: Option<f64>,
    capital_cost_per_lane: Option<f64>,
    maintenance_per_lane_per_year: Option<f64>,
    lifetime_years: Option<f64>,
    discount_rate: Option<f64>,
}

/// `[economics]`, checked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Economics {
    /// A label for the amounts (no conversion is made).
    pub currency: String,
    pub electricity_price_per_kwh: f64,
    /// Needed only with a baseline: None without one.
    pub fuel_price_per_l: Option<f64>,
    pub value_of_time_per_vehicle_hour: Option<f64>,
    pub capital_cost_per_lane: f64,
    pub maintenance_per_lane_per_year: f64,
    pub lifetime_years: f64,
    pub discount_rate: f64,
}

/// A price: required (`None` says which key is missing), finite, at least 0, at most `max`.
fn price(key: &str, value: Option<f64>, max: f64, why: &str) -> Result<f64> {
    match value {
        None => bail!("key `economics.{key}`: missing ({why}); bumpyield sets no default price"),
        Some(v) if (0.0..=max).contains(&v) => Ok(v),
        Some(v) => bail!("key `economics.{key}`: expected a number from 0 to {max}, got {v}"),
    }
}

impl Economics {
    /// `[economics]` checked; `baseline`: whether the run prices a cost to traffic.
    pub(crate) fn checked(
        raw: &RawEconomics,
        baseline: bool,
        defaults: &mut dyn FnMut(&str, String),
    ) -> Result<Self> {
        let for_traffic = |key: &str, value: Option<f64>, max: f64| -> Result<Option<f64>> {
            match (value, baseline) {
                (None, false) => Ok(None),
                _ => price(
                    key,
                    value,
                    max,
                    "it prices the bumps' cost to traffic against the baseline",
                )
                .map(Some),
            }
        };
        let lifetime_years = price(
            "lifetime_years",
            raw.lifetime_years,
            100.0,
            "the years the harvester serves",
        )?;
        if lifetime_years < 1.0 {
            bail!("key `economics.lifetime_years`: expected 1 to 100 years, got {lifetime_years}");
        }
        let discount_rate = match raw.discount_rate {
            None => {
                defaults("economics.discount_rate", format!("{DEFAULT_DISCOUNT_RATE}"));
                DEFAULT_DISCOUNT_RATE
            }
            Some(r) if (0.0..=0.5).contains(&r) => r,
            Some(r) => bail!("key `economics.discount_rate`: expected a yearly rate from 0 to 0.5 (0.03 for 3 %), got {r}"),
        };
        let maintenance = match raw.maintenance_per_lane_per_year {
            None => {
                defaults("economics.maintenance_per_lane_per_year", "0".into());
                0.0
            }
            v => price("maintenance_per_lane_per_year", v, 1e9, "")?,
        };
        let currency = raw.currency.clone().unwrap_or_else(|| {
            defaults("economics.currency", "\"\"".into());
            String::new()
        });
        if currency.chars().count() > 16 || currency.chars().any(char::is_control) {
            bail!("key `economics.currency`: expected a short label such as \"EUR\"");
        }
        Ok(Self {
            currency,
            electricity_price_per_kwh: price(
                "electricity_price_per_kwh",
                raw.electricity_price_per_kwh,
                1e3,
                "the value of a kWh to the load",
            )?,
            fuel_price_per_l: for_traffic("fuel_price_per_l", raw.fuel_price_per_l, 1e3)?,
            value_of_time_per_vehicle_hour: for_traffic(
                "value_of_time_per_vehicle_hour",
                raw.value_of_time_per_vehicle_hour,
                1e5,
            )?,
            capital_cost_per_lane: price(
                "capital_cost_per_lane",
                raw.capital_cost_per_lane,
                1e9,
                "a harvester bought and laid in one lane",
            )?,
            maintenance_per_lane_per_year: maintenance,
            lifetime_years,
            discount_rate,
        })
    }

    /// What a yearly amount over the lifetime is worth today: Σ 1/(1+r)^t, t = 1..lifetime
    /// (a part year at the end counts in proportion).
    pub fn present_value_factor(&self) -> f64 {
        let r = self.discount_rate;
        let whole = self.lifetime_years.floor() as u32;
        let mut factor: f64 = (1..=whole).map(|t| (1.0 + r).powi(-(t as i32))).sum();
        let part = self.lifetime_years - f64::from(whole);
        factor += part * (1.0 + r).powf(-self.lifetime_years);
        factor
    }
}
