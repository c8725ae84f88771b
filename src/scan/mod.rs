//! `bumpyield scan`: every lane of a SUMO network that passes the `[scan]` filters is a
//! candidate harvester site (one loop per lane), all served by the same SUMO runs, ranked by
//! yearly energy.
//!
//! The candidates become the sites of a scenario of their own ([`scan_scenario`]), so the
//! traffic, batch and year stages serve them as they serve a run's sites; [`SpeedTally`] adds
//! what the year does not keep (the mean crossing speed), a few sums per candidate, and
//! [`rank`] turns the year into scan.csv's and scan.geojson's rows.

use crate::batch::{CrossingRow, Unit};
use crate::scenario::calendar::DayTypeWeight;
use crate::scenario::scan::ScanSettings;
use crate::scenario::{Direction, Lane, Scenario, Site};
use crate::year::Year;
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use sumo_bridge::net::{read_network, Network, SitePlacement};

/// Half of SUMO's last written digit of a lane speed (m/s, two decimals): a limit of
/// "50kmh" (13.889 m/s) takes the lanes SUMO writes as 13.89.
const SPEED_LIMIT_SLACK_MPS: f64 = 0.005;

/// A candidate site: a lane and the loop's position on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The SUMO lane id (EDGE_INDEX): the candidate's site id.
    pub lane: String,
    pub edge: String,
    pub pos_m: f64,
    /// The loop's point in network coordinates (m).
    pub x: f64,
    pub y: f64,
    /// The loop's point in WGS84 degrees, when the network has a projection.
    pub lonlat: Option<(f64, f64)>,
    /// The lane's centre line: WGS84 (lon, lat) when the network has a projection, else
    /// network coordinates.
    pub shape: Vec<(f64, f64)>,
}

/// The network a scan runs on.
pub struct ScanNetwork {
    pub net: Network,
    /// Whether candidates' coordinates are WGS84 (the network has a projection).
    pub projected: bool,
}

impl ScanNetwork {
    /// The network of the scenario's `[sumo]` table (a scan needs one).
    pub fn of(scenario: &Scenario) -> Result<Self> {
        let setup = scenario.sumo.as_ref().ok_or_else(|| {
            anyhow!(
                "{}: key `sumo`: `bumpyield scan` ranks the lanes of a SUMO network: the scenario has no [sumo] table",
                scenario.file.display()
            )
        })?;
        let net = read_network(&setup.demand.net).context("the network")?;
        let projected = net.projection()?.is_some();
        Ok(Self { net, projected })
    }

    /// Every lane that passes the filters of `settings`, by lane id; an edge of `edges` the
    /// network does not have, or no lane left, is an error naming the filters.
    pub fn candidates(&self, settings: &ScanSettings, file: &str) -> Result<Vec<Candidate>> {
        if let Some(missing) = settings
            .edges
            .iter()
            .find(|e| !self.net.edges.contains_key(*e))
        {
            bail!("{file}: key `scan.edges`: no edge `{missing}` in the network (junction-internal edges are never candidates)");
        }
        let projection = self.net.projection()?;
        let mut out = Vec::new();
        for lane in self.net.lanes.values() {
            let Some(pos_m) = settings.position.on_lane(lane.length_m) else {
                continue;
            };
            if !passes(lane, settings) || lane.shape.len() < 2 {
                continue;
            }
            let (x, y) = lane.point_at(pos_m).unwrap_or(lane.shape[0]);
            // To the millimetre, as SUMO writes shapes to the centimetre: no float noise.
            let (x, y) = (to_mm(x), to_mm(y));
            let (lonlat, shape) = match &projection {
                Some(p) => (
                    Some(p.to_lonlat(x, y)?),
                    lane.shape
                        .iter()
                        .map(|&(x, y)| p.to_lonlat(x, y))
                        .collect::<sumo_bridge::Result<Vec<_>>>()?,
                ),
                None => (None, lane.shape.clone()),
            };
            out.push(Candidate {
                lane: lane.id.clone(),
                edge: lane.edge.clone(),
                pos_m,
                x,
                y,
                lonlat,
                shape,
            });
        }
        if out.is_empty() {
            bail!(
                "{file}: key `scan`: no lane of the network passes the filters ({})",
                settings.filters()
            );
        }
        Ok(out)
    }
}

/// A length in metres rounded to the millimetre.
fn to_mm(m: f64) -> f64 {
    (m * 1000.0).round() / 1000.0
}

/// Whether a lane passes the filters (the position is checked by the caller).
fn passes(lane: &sumo_bridge::net::LaneInfo, s: &ScanSettings) -> bool {
    let speed_ok = s
        .speed_min_mps
        .is_none_or(|min| lane.speed_mps >= min - SPEED_LIMIT_SLACK_MPS)
        && s.speed_max_mps
            .is_none_or(|max| lane.speed_mps <= max + SPEED_LIMIT_SLACK_MPS);
    let type_ok = s.edge_types.is_empty()
        || lane
            .edge_type
            .as_ref()
            .is_some_and(|t| s.edge_types.contains(t));
    lane.allows(&s.allow)
        && speed_ok
        && type_ok
        && s.min_length_m.is_none_or(|m| lane.length_m >= m)
        && (s.edges.is_empty() || s.edges.contains(&lane.edge))
}

/// The scenario with the candidates as its sites (one lane each, id = the lane id), on the
/// design and tyre every site of the scenario shares, on the network as given: no bumps are
/// written in for a scan, and the scenario's own sites are not used.
pub fn scan_scenario(scenario: &Scenario, candidates: &[Candidate]) -> Result<Scenario> {
    // Without a [[site]], the library's thesis design on disc tyres.
    let thesis = Site {
        id: String::new(),
        name: String::new(),
        design: "thesis".into(),
        tyre: bumpyield_core::Tyre::Disc,
        lanes: Vec::new(),
    };
    let first = scenario.sites.first().unwrap_or(&thesis);
    if let Some(other) = scenario
        .sites
        .iter()
        .find(|s| s.design != first.design || s.tyre != first.tyre)
    {
        bail!(
            "{}: a scan simulates every candidate with the scenario's one design and tyre, but site `{}` has design `{}` with the {} tyre and site `{}` design `{}` with the {} tyre",
            scenario.file.display(),
            first.id,
            first.design,
            first.tyre.name(),
            other.id,
            other.design,
            other.tyre.name()
        );
    }
    let mut scanned = scenario.clone();
    if !scanned.designs.contains_key(&first.design) {
        let design = bumpyield_core::HarvesterDesign::named(&first.design)?;
        scanned.designs.insert(first.design.clone(), design);
    }
    scanned.sites = candidates
        .iter()
        .map(|c| Site {
            id: c.lane.clone(),
            name: c.lane.clone(),
            design: first.design.clone(),
            tyre: first.tyre,
            // No sources: a candidate lane without vehicles is a result, not a warning.
            lanes: vec![Lane {
                id: c.lane.clone(),
                direction: Direction::Forward,
                traffic: BTreeMap::new(),
                sources: BTreeMap::new(),
            }],
        })
        .collect();
    let setup = scanned
        .sumo
        .as_mut()
        .ok_or_else(|| anyhow!("a scan needs a [sumo] table"))?;
    setup.bump = None;
    // Nothing to compare with: the scan writes no bumps in.
    setup.baseline = None;
    setup.placements = candidates
        .iter()
        .map(|c| SitePlacement {
            site: c.lane.clone(),
            lanes: vec![c.lane.clone()],
            pos_m: c.pos_m,
        })
        .collect();
    Ok(scanned)
}

/// Per candidate, the year's weighted crossings and the weighted sum of their speeds (each
/// crossing of day type d weighs weighted_days(d) / replications, as in the year).
pub struct SpeedTally {
    weights: BTreeMap<String, DayTypeWeight>,
    replications: f64,
    sums: Vec<(f64, f64)>,
}

impl SpeedTally {
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            weights: scenario.calendar.weights(),
            replications: f64::from(scenario.replications),
            sums: vec![(0.0, 0.0); scenario.sites.len()],
        }
    }

    /// Adds one unit's crossings.
    pub fn add_unit(&mut self, unit: &Unit, rows: &[CrossingRow]) {
        let w = self
            .weights
            .get(&unit.day_type)
            .map_or(0.0, |w| w.weighted_days)
            / self.replications;
        let sum = &mut self.sums[unit.site];
        for r in rows {
            sum.0 += w;
            sum.1 += w * r.speed_mps;
        }
    }

    /// The mean crossing speed of candidate `site` over the year (m/s), None without vehicles.
    fn mean_speed_mps(&self, site: usize) -> Option<f64> {
        let (n, speed) = self.sums[site];
        (n > 0.0).then(|| speed / n)
    }
}

/// One candidate's row of scan.csv (and properties of its scan.geojson feature).
#[derive(Debug, Clone, Serialize)]
pub struct ScanRow {
    pub rank: usize,
    pub edge: String,
    pub lane: String,
    pub pos_m: f64,
    pub x: f64,
    pub y: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lon: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat: Option<f64>,
    pub vehicles_per_year: f64,
    pub kwh_per_year: f64,
    /// Over the replications, with more than one (else left out, as in summary.json).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kwh_p50: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kwh_p90: Option<f64>,
    pub kwh_per_1000_vehicles: f64,
    pub share_over_comfort: f64,
    /// None for a lane without vehicles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_speed_mps: Option<f64>,
}

/// The candidates' rows, best first (ties by lane id); `year` is the scan scenario's, its
/// sites the candidates in order.
pub fn rank(candidates: &[Candidate], year: &Year, speeds: &SpeedTally) -> Vec<ScanRow> {
    let mut rows: Vec<ScanRow> = candidates
        .iter()
        .zip(&year.site_years)
        .enumerate()
        .map(|(i, (c, y))| ScanRow {
            rank: 0,
            edge: c.edge.clone(),
            lane: c.lane.clone(),
            pos_m: c.pos_m,
            x: c.x,
            y: c.y,
            lon: c.lonlat.map(|p| p.0),
            lat: c.lonlat.map(|p| p.1),
            vehicles_per_year: y.vehicles_per_year,
            kwh_per_year: y.yearly_kwh_mean,
            kwh_p50: y.yearly_kwh_p50,
            kwh_p90: y.yearly_kwh_p90,
            kwh_per_1000_vehicles: y.kwh_per_1000_vehicles,
            share_over_comfort: y.share_over_comfort,
            mean_speed_mps: speeds.mean_speed_mps(i),
        })
        .collect();
    rows.sort_by(|a, b| {
        b.kwh_per_year
            .total_cmp(&a.kwh_per_year)
            .then_with(|| a.lane.cmp(&b.lane))
    });
    for (i, row) in rows.iter_mut().enumerate() {
        row.rank = i + 1;
    }
    rows
}

/// scan.csv's columns, in order.
pub const CSV_COLUMNS: [&str; 15] = [
    "rank",
    "edge",
    "lane",
    "pos_m",
    "x",
    "y",
    "lon",
    "lat",
    "vehicles_per_year",
    "kwh_per_year",
    "kwh_p50",
    "kwh_p90",
    "kwh_per_1000_vehicles",
    "share_over_comfort",
    "mean_speed_mps",
];

/// scan.csv: a row per candidate, best first; an empty cell where a figure does not exist
/// (lon/lat without a projection, P50/P90 with one replication, a speed without vehicles).
pub fn csv(rows: &[ScanRow]) -> Result<Vec<u8>> {
    let num = |x: f64| crate::output::num(x);
    let opt = |x: Option<f64>| x.map(crate::output::num).unwrap_or_default();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_COLUMNS)?;
    for r in rows {
        w.write_record([
            r.rank.to_string(),
            r.edge.clone(),
            r.lane.clone(),
            num(r.pos_m),
            num(r.x),
            num(r.y),
            opt(r.lon),
            opt(r.lat),
            num(r.vehicles_per_year),
            num(r.kwh_per_year),
            opt(r.kwh_p50),
            opt(r.kwh_p90),
            num(r.kwh_per_1000_vehicles),
            num(r.share_over_comfort),
            opt(r.mean_speed_mps),
        ])?;
    }
    w.into_inner().context("cannot finish scan.csv")
}

/// scan.geojson of scenario `scenario` (its name) into `out`: a FeatureCollection with each candidate lane's shape as a
/// LineString, its row as the properties; the collection's own properties say which
/// coordinates these are. Written a feature at a time, so that a scan of every lane of a city
/// never holds the whole collection (as JSON values or as text) in memory.
pub fn geojson(
    scenario: &str,
    candidates: &[Candidate],
    rows: &[ScanRow],
    projected: bool,
    out: &mut dyn std::io::Write,
) -> Result<()> {
    let shapes: BTreeMap<&str, &Candidate> =
        candidates.iter().map(|c| (c.lane.as_str(), c)).collect();
    let coordinates = if projected {
        "WGS84 longitude, latitude (degrees), through the network's <location projParameter>"
    } else {
        "network coordinates x, y (m): the network has no projection (projParameter \"!\")"
    };
    let collection = serde_json::json!({
        "type": "FeatureCollection",
        "properties": {
            "scenario": scenario,
            "coordinates": coordinates,
            "candidates": rows.len(),
        },
        "features": [],
    });
    let text = crate::output::json_text(&collection)?;
    // The features go in place of the empty list, as the pretty printer would nest them.
    let head = text
        .strip_suffix("[]\n}")
        .ok_or_else(|| anyhow!("scan.geojson: the collection does not end with its features"))?;
    let mut write = |text: &str| {
        out.write_all(text.as_bytes())
            .context("cannot write scan.geojson")
    };
    write(head)?;
    write(if rows.is_empty() { "[]" } else { "[\n    " })?;
    for (i, r) in rows.iter().enumerate() {
        let shape: Vec<[f64; 2]> = shapes
            .get(r.lane.as_str())
            .map(|c| c.shape.iter().map(|&(a, b)| [a, b]).collect())
            .unwrap_or_default();
        let feature = serde_json::json!({
            "type": "Feature",
            "geometry": { "type": "LineString", "coordinates": shape },
            "properties": serde_json::to_value(r)?,
        });
        if i > 0 {
            write(",\n    ")?;
        }
        write(&crate::output::json_text(&feature)?.replace('\n', "\n    "))?;
    }
    write(if rows.is_empty() {
        "\n}\n"
    } else {
        "\n  ]\n}\n"
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::scan::{ScanPosition, ScanSettings};
    use sumo_bridge::net::LaneInfo;

    fn lane(id: &str, allow: Option<&str>, speed: f64, edge_type: Option<&str>) -> LaneInfo {
        LaneInfo {
            id: id.into(),
            edge: id.trim_end_matches("_0").into(),
            length_m: 100.0,
            speed_mps: speed,
            shape: vec![(0.0, 0.0), (100.0, 0.0)],
            passenger: allow.is_none_or(|a| a.contains("passenger")),
            allow: allow.map(str::to_string),
            disallow: None,
            edge_type: edge_type.map(str::to_string),
        }
    }

    fn settings() -> ScanSettings {
        ScanSettings {
            allow: "passenger".into(),
            speed_min_mps: None,
            speed_max_mps: None,
            edge_types: vec![],
            min_length_m: None,
            edges: vec![],
            position: ScanPosition::Middle,
            top: None,
            defaults: vec![],
        }
    }

    /// scan.geojson as one JSON value, written at once: what the streamed file must equal.
    fn whole_collection(candidates: &[Candidate], rows: &[ScanRow]) -> String {
        let features: Vec<serde_json::Value> = rows
            .iter()
            .map(|r| {
                let c = candidates.iter().find(|c| c.lane == r.lane).expect("lane");
                let shape: Vec<[f64; 2]> = c.shape.iter().map(|&(a, b)| [a, b]).collect();
                serde_json::json!({
                    "type": "Feature",
                    "geometry": { "type": "LineString", "coordinates": shape },
                    "properties": serde_json::to_value(r).expect("row"),
                })
            })
            .collect();
        let collection = serde_json::json!({
            "type": "FeatureCollection",
            "properties": {
                "scenario": "grid",
                "coordinates": "network coordinates x, y (m): the network has no projection (projParameter \"!\")",
                "candidates": rows.len(),
            },
            "features": features,
        });
        crate::output::json_text(&collection).expect("text") + "\n"
    }

    #[test]
    fn geojson_written_a_feature_at_a_time_is_the_whole_collection_byte_for_byte() {
        let candidate = |lane: &str, y: f64| Candidate {
            lane: lane.into(),
            edge: lane.trim_end_matches("_0").into(),
            pos_m: 50.0,
            x: 50.0,
            y,
            lonlat: None,
            shape: vec![(0.0, y), (100.0, y + 0.1)],
        };
        let candidates = [candidate("A0B0_0", 0.0), candidate("B0A0_0", 3.2)];
        let row = |rank: usize, c: &Candidate, kwh: f64| ScanRow {
            rank,
            edge: c.edge.clone(),
            lane: c.lane.clone(),
            pos_m: c.pos_m,
            x: c.x,
            y: c.y,
            lon: None,
            lat: None,
            vehicles_per_year: 1825.0,
            kwh_per_year: kwh,
            kwh_p50: None,
            kwh_p90: None,
            kwh_per_1000_vehicles: kwh / 1.825,
            share_over_comfort: 0.1,
            mean_speed_mps: (kwh > 0.0).then_some(7.123_456_789_012_345),
        };
        for rows in [
            vec![row(1, &candidates[1], 2.5), row(2, &candidates[0], 0.0)],
            vec![],
        ] {
            let mut out = Vec::new();
            geojson("grid", &candidates, &rows, false, &mut out).expect("written");
            assert_eq!(
                String::from_utf8(out).expect("text"),
                whole_collection(&candidates, &rows)
            );
        }
    }

    #[test]
    fn filters_take_the_lanes_a_traffic_engineer_asked_for() {
        let street = lane("street_0", None, 13.89, Some("highway.residential"));
        let bus = lane("bus_0", Some("bus"), 13.89, None);
        let fast = lane("ring_0", None, 22.22, Some("highway.primary"));
        let s = settings();
        assert!(passes(&street, &s) && !passes(&bus, &s) && passes(&fast, &s));
        // 50 km/h is 13.889 m/s; SUMO writes 13.89.
        let limited = ScanSettings {
            speed_max_mps: Some(50.0 / 3.6),
            ..settings()
        };
        assert!(passes(&street, &limited) && !passes(&fast, &limited));
        let typed = ScanSettings {
            edge_types: vec!["highway.primary".into()],
            ..settings()
        };
        assert!(!passes(&street, &typed) && passes(&fast, &typed));
        let long = ScanSettings {
            min_length_m: Some(120.0),
            ..settings()
        };
        assert!(!passes(&street, &long));
        let buses = ScanSettings {
            allow: "bus".into(),
            ..settings()
        };
        assert!(passes(&bus, &buses) && passes(&street, &buses));
    }
}
