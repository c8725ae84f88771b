//! The `[scan]` table of a scenario, checked at load: which lanes of the SUMO network
//! `bumpyield scan` makes candidate sites of, and where on each lane. The lanes themselves are
//! picked from the network when the scan runs (`crate::scan`).

use crate::units::speed_value;
use anyhow::{bail, Result};
use serde::Deserialize;

/// Candidates the scan lists in its report and on standard output, unless `top` (or `--top`)
/// says otherwise.
pub const DEFAULT_TOP: usize = 20;
/// SUMO's vehicle classes (SUMO 1.28, "Vehicle Type Parameter Defaults"): what `allow` may name.
const SUMO_VCLASSES: &[&str] = &[
    "private",
    "emergency",
    "authority",
    "army",
    "vip",
    "pedestrian",
    "passenger",
    "hov",
    "taxi",
    "bus",
    "coach",
    "delivery",
    "truck",
    "trailer",
    "motorcycle",
    "moped",
    "bicycle",
    "evehicle",
    "tram",
    "rail_urban",
    "rail",
    "rail_electric",
    "rail_fast",
    "ship",
    "container",
    "cable_car",
    "subway",
    "aircraft",
    "wheelchair",
    "scooter",
    "drone",
    "custom1",
    "custom2",
];

/// The vClass a candidate lane must allow, unless `allow` says otherwise.
const DEFAULT_ALLOW: &str = "passenger";
/// Most candidates the report lists.
pub const MAX_TOP: usize = 10_000;

/// `[scan]`, as written.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawScan {
    allow: Option<String>,
    speed_limit: Option<RawSpeedLimit>,
    edge_types: Option<Vec<String>>,
    min_length_m: Option<f64>,
    edges: Option<Vec<String>>,
    pos_m: Option<f64>,
    pos_frac: Option<f64>,
    top: Option<usize>,
}

/// `[scan] speed_limit = { min = "30kmh", max = "50kmh" }`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct RawSpeedLimit {
    min: Option<toml::Value>,
    max: Option<toml::Value>,
}

/// Where on a candidate lane its loop is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScanPosition {
    /// Halfway along the lane.
    Middle,
    /// This far from the lane's start (m); lanes shorter than that are no candidates.
    Metres(f64),
    /// This share of the lane's length from its start.
    Fraction(f64),
}

impl ScanPosition {
    /// The loop's position on a lane `length_m` long, or None where it does not fit.
    pub fn on_lane(self, length_m: f64) -> Option<f64> {
        match self {
            ScanPosition::Middle => Some(length_m / 2.0),
            ScanPosition::Metres(m) => (m <= length_m).then_some(m),
            ScanPosition::Fraction(f) => Some(f * length_m),
        }
    }
}

/// `[scan]`, checked, every default applied.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanSettings {
    /// The SUMO vClass a candidate lane must allow.
    pub allow: String,
    /// The lane's speed limit (m/s) must lie within these, when given.
    pub speed_min_mps: Option<f64>,
    pub speed_max_mps: Option<f64>,
    /// The edge's SUMO `type` must be one of these (any type when empty).
    pub edge_types: Vec<String>,
    pub min_length_m: Option<f64>,
    /// Only the lanes of these edges (every edge when empty).
    pub edges: Vec<String>,
    pub position: ScanPosition,
    /// Candidates labelled on the map and listed on standard output, as given (`--top`
    /// overrides it; the default, [`DEFAULT_TOP`], is applied where it is used).
    pub top: Option<usize>,
    /// Every default that was applied, as `key = value` (for the scan's summary.json).
    pub defaults: Vec<String>,
}

impl ScanSettings {
    /// The filters in words, for an error that no lane passes them.
    pub fn filters(&self) -> String {
        let mut said = vec![format!("allow = \"{}\"", self.allow)];
        if self.speed_min_mps.is_some() || self.speed_max_mps.is_some() {
            let limit = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.2} m/s"));
            said.push(format!(
                "speed_limit = {{ min {}, max {} }}",
                limit(self.speed_min_mps),
                limit(self.speed_max_mps)
            ));
        }
        if !self.edge_types.is_empty() {
            said.push(format!("edge_types = {:?}", self.edge_types));
        }
        if let Some(m) = self.min_length_m {
            said.push(format!("min_length_m = {m}"));
        }
        if !self.edges.is_empty() {
            said.push(format!("edges = {:?}", self.edges));
        }
        if let ScanPosition::Metres(m) = self.position {
            said.push(format!("pos_m = {m} (lanes at least that long)"));
        }
        said.join(", ")
    }
}

/// Checks `[scan]` (None: no table, every default); `has_sumo` says whether the scenario has
/// the `[sumo]` table a scan needs.
pub fn check_scan(raw: Option<&RawScan>, has_sumo: bool) -> Result<ScanSettings> {
    if raw.is_some() && !has_sumo {
        bail!("key `scan`: a scan ranks the lanes of a SUMO network: it needs a [sumo] table");
    }
    let empty = RawScan {
        allow: None,
        speed_limit: None,
        edge_types: None,
        min_length_m: None,
        edges: None,
        pos_m: None,
        pos_frac: None,
        top: None,
    };
    let raw = raw.unwrap_or(&empty);
    let mut defaults = Vec::new();
    let allow = raw.allow.clone().unwrap_or_else(|| {
        defaults.push(format!("scan.allow = \"{DEFAULT_ALLOW}\""));
        DEFAULT_ALLOW.to_string()
    });
    if !SUMO_VCLASSES.contains(&allow.as_str()) {
        bail!(
            "key `scan.allow`: expected one of SUMO's vClasses ({}), got `{allow}`",
            SUMO_VCLASSES.join(", ")
        );
    }
    let (speed_min_mps, speed_max_mps) = match &raw.speed_limit {
        None => (None, None),
        Some(limit) => {
            let speed = |key: &str, v: &Option<toml::Value>| {
                v.as_ref()
                    .map(|v| speed_value(&format!("scan.speed_limit.{key}"), v))
                    .transpose()
            };
            (speed("min", &limit.min)?, speed("max", &limit.max)?)
        }
    };
    if let (Some(min), Some(max)) = (speed_min_mps, speed_max_mps) {
        if min > max {
            bail!("key `scan.speed_limit`: expected min ≤ max, got min {min:.3} m/s above max {max:.3} m/s");
        }
    }
    if let Some(m) = raw.min_length_m {
        if !(m.is_finite() && m >= 0.0) {
            bail!("key `scan.min_length_m`: expected a length of at least 0 m, got {m}");
        }
    }
    for (key, list) in [("edge_types", &raw.edge_types), ("edges", &raw.edges)] {
        if list.as_ref().is_some_and(Vec::is_empty) {
            bail!("key `scan.{key}`: expected at least one name (leave the key out for all)");
        }
    }
    let position = match (raw.pos_m, raw.pos_frac) {
        (Some(_), Some(_)) => bail!("key `scan.pos_m`: give `pos_m` or `pos_frac`, not both"),
        (Some(m), None) if !(m.is_finite() && m >= 0.0) => {
            bail!("key `scan.pos_m`: expected metres from the lane's start, at least 0, got {m}")
        }
        (None, Some(f)) if !(0.0..=1.0).contains(&f) => {
            bail!("key `scan.pos_frac`: expected a share of the lane's length from 0 to 1, got {f}")
        }
        (Some(m), None) => ScanPosition::Metres(m),
        (None, Some(f)) => ScanPosition::Fraction(f),
        (None, None) => {
            defaults.push("scan.pos_frac = 0.5 (the middle of each lane)".into());
            ScanPosition::Middle
        }
    };
    if let Some(top) = raw.top.filter(|t| !(1..=MAX_TOP).contains(t)) {
        bail!("key `scan.top`: expected 1 to {MAX_TOP} candidates, got {top}");
    }
    Ok(ScanSettings {
        allow,
        speed_min_mps,
        speed_max_mps,
        edge_types: raw.edge_types.clone().unwrap_or_default(),
        min_length_m: raw.min_length_m,
        edges: raw.edges.clone().unwrap_or_default(),
        position,
        top: raw.top,
        defaults,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(text: &str) -> RawScan {
        toml::from_str(text).expect("a [scan] table")
    }

    #[test]
    fn every_default_is_applied_and_said() {
        let s = check_scan(None, true).expect("defaults");
        assert_eq!(s.allow, "passenger");
        assert_eq!((s.position, s.top), (ScanPosition::Middle, None));
        assert_eq!(s.defaults.len(), 2, "{:?}", s.defaults);
        assert_eq!(ScanPosition::Middle.on_lane(150.0), Some(75.0));
        assert_eq!(ScanPosition::Metres(75.0).on_lane(70.0), None);
        assert_eq!(ScanPosition::Fraction(0.25).on_lane(100.0), Some(25.0));
    }

    #[test]
    fn speeds_take_units_and_bad_keys_are_named() {
        let s = check_scan(
            Some(&raw("speed_limit = { min = \"30kmh\", max = \"50kmh\" }")),
            true,
        )
        .expect("speeds");
        assert!((s.speed_min_mps.expect("min") - 30.0 / 3.6).abs() < 1e-12);
        let err = |text: &str| {
            check_scan(Some(&raw(text)), true)
                .expect_err("refused")
                .to_string()
        };
        assert!(
            err("speed_limit = { min = \"30 knots\" }").contains("key `scan.speed_limit.min`"),
            "{}",
            err("speed_limit = { min = \"30 knots\" }")
        );
        assert!(err("pos_m = 10\npos_frac = 0.5").contains("not both"));
        assert!(err("pos_frac = 1.5").contains("key `scan.pos_frac`"));
        assert!(err("edges = []").contains("key `scan.edges`"));
        assert!(err("top = 0").contains("key `scan.top`"));
        let no_sumo = check_scan(Some(&raw("top = 5")), false).expect_err("refused");
        assert!(no_sumo.to_string().contains("[sumo]"), "{no_sumo}");
    }
}
