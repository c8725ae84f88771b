//! The lanes of a SUMO network (`.net.xml`), to place harvester sites on.

use crate::error::{BridgeError, Result};
use crate::xml::{for_each_element, open, xml_error};
use std::collections::BTreeMap;
use std::path::Path;

/// One lane of the network.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneInfo {
    /// SUMO's lane id (`<edge>_<index>`).
    pub id: String,
    /// The id of the edge it belongs to.
    pub edge: String,
    /// Lane length along its centre line (m), as SUMO measures positions on it.
    pub length_m: f64,
    /// The lane's speed limit (m/s; 13.89, SUMO's default, where the file gives none).
    pub speed_mps: f64,
    /// The lane's centre line in network coordinates (m).
    pub shape: Vec<(f64, f64)>,
    /// Whether passenger cars may drive it (its `allow` / `disallow`).
    pub passenger: bool,
    /// The lane's `allow` (space-separated vClasses), as written.
    pub allow: Option<String>,
    /// The lane's `disallow` (space-separated vClasses), as written.
    pub disallow: Option<String>,
    /// Its edge's `type` (an OSM import's `highway.residential`, say), if it has one.
    pub edge_type: Option<String>,
}

impl LaneInfo {
    /// Whether vehicles of `vclass` may drive the lane (SUMO's `allow` / `disallow` rule).
    pub fn allows(&self, vclass: &str) -> bool {
        allows(self.allow.as_deref(), self.disallow.as_deref(), vclass)
    }

    /// The point `pos_m` along the lane (its length scaled to the drawn shape), in network
    /// coordinates; None for a lane without a shape.
    pub fn point_at(&self, pos_m: f64) -> Option<(f64, f64)> {
        let drawn: f64 = self
            .shape
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum();
        let mut left = if self.length_m > 0.0 {
            pos_m * drawn / self.length_m
        } else {
            0.0
        };
        for w in self.shape.windows(2) {
            let len = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
            if left <= len && len > 0.0 {
                let t = left / len;
                return Some((
                    w[0].0 + t * (w[1].0 - w[0].0),
                    w[0].1 + t * (w[1].1 - w[0].1),
                ));
            }
            left -= len;
        }
        self.shape.last().copied()
    }
}

/// The network's `<location>`: network coordinates are the projection's plus `net_offset`.
#[derive(Debug, Clone, PartialEq)]
pub struct Location {
    /// `netOffset`: added to projected coordinates to give network coordinates (x, y in m).
    pub net_offset: (f64, f64),
    /// A PROJ string (`+proj=utm +zone=32 ...`), or `!` for none.
    pub proj: String,
}

/// The network's normal (non-internal) lanes by id, and each edge's lanes in index order.
#[derive(Debug, Clone, Default)]
pub struct Network {
    /// Every normal lane, by lane id.
    pub lanes: BTreeMap<String, LaneInfo>,
    /// Every normal edge's lane ids, by edge id, in file order (SUMO writes
    /// them by lane index, 0 first).
    pub edges: BTreeMap<String, Vec<String>>,
    /// The network's `<location>`, if it has one.
    pub location: Option<Location>,
}

/// A point projected onto a polyline: (distance along it, distance from it, its drawn length).
fn project(shape: &[(f64, f64)], p: (f64, f64)) -> (f64, f64, f64) {
    let (mut best_along, mut best_dist, mut walked) = (0.0, f64::INFINITY, 0.0);
    for w in shape.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len = dx.hypot(dy);
        let t = if len > 0.0 {
            (((p.0 - x0) * dx + (p.1 - y0) * dy) / (len * len)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (x0 + t * dx - p.0).hypot(y0 + t * dy - p.1);
        if d < best_dist {
            (best_dist, best_along) = (d, walked + t * len);
        }
        walked += len;
    }
    (best_along, best_dist, walked)
}

/// "x1,y1 x2,y2 ..." as points.
fn points(text: &str) -> Option<Vec<(f64, f64)>> {
    text.split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',')?;
            Some((x.parse().ok()?, y.parse().ok()?))
        })
        .collect()
}

/// Whether `allow` / `disallow` (space-separated vClasses) let `vclass` on.
fn allows(allow: Option<&str>, disallow: Option<&str>, vclass: &str) -> bool {
    let has = |list: &str| list.split_whitespace().any(|c| c == vclass || c == "all");
    match (allow, disallow) {
        (Some(a), _) => has(a),
        (None, Some(d)) => !has(d),
        (None, None) => true,
    }
}

/// Reads the lanes of `path`.
pub fn read_network(path: &Path) -> Result<Network> {
    let mut net = Network::default();
    // The current edge: its id, whether it is junction-internal, its type.
    let mut edge: Option<(String, bool, Option<String>)> = None;
    for_each_element(open(path)?, path, &["location", "edge", "lane"], &mut |e| {
        if e.name == "location" {
            let offset = e
                .get("netOffset")
                .and_then(points)
                .and_then(|p| p.first().copied())
                .unwrap_or((0.0, 0.0));
            net.location = Some(Location {
                net_offset: offset,
                proj: e.get("projParameter").unwrap_or("!").to_string(),
            });
            return Ok(());
        }
        if e.name == "edge" {
            let internal = e.get("function") == Some("internal");
            let edge_type = e.get("type").map(str::to_string);
            edge = Some((e.require("id", path)?.to_string(), internal, edge_type));
            return Ok(());
        }
        let Some((edge_id, internal, edge_type)) = &edge else {
            return Err(xml_error(path, e.line, "<lane> outside an <edge>"));
        };
        if *internal {
            return Ok(());
        }
        let id = e.require("id", path)?.to_string();
        let length_m = e
            .number("length", path)?
            .ok_or_else(|| xml_error(path, e.line, format!("lane `{id}` without a length")))?;
        let speed_mps = e.number("speed", path)?.unwrap_or(13.89);
        let shape = e.get("shape").and_then(points).unwrap_or_default();
        let (allow, disallow) = (e.get("allow"), e.get("disallow"));
        let passenger = allows(allow, disallow, "passenger");
        net.edges
            .entry(edge_id.clone())
            .or_default()
            .push(id.clone());
        net.lanes.insert(
            id.clone(),
            LaneInfo {
                id,
                edge: edge_id.clone(),
                length_m,
                speed_mps,
                shape,
                passenger,
                allow: allow.map(str::to_string),
                disallow: disallow.map(str::to_string),
                edge_type: edge_type.clone(),
            },
        );
        Ok(())
    })?;
    if net.lanes.is_empty() {
        return Err(xml_error(
            path,
            1,
            "no lanes: expected a SUMO network (.net.xml)",
        ));
    }
    Ok(net)
}

/// WGS84 longitude and latitude, as proj4rs reads them.
const WGS84: &str = "+proj=longlat +ellps=WGS84 +datum=WGS84 +no_defs";

/// A network's `<location>` as a projection: network coordinates to WGS84 degrees.
pub struct Projection {
    wgs84: proj4rs::Proj,
    net: proj4rs::Proj,
    location: Location,
}

impl Projection {
    /// The WGS84 longitude and latitude (degrees) of a point in network coordinates: the
    /// `netOffset` taken off, then the `projParameter` inverted.
    pub fn to_lonlat(&self, x: f64, y: f64) -> Result<(f64, f64)> {
        let (dx, dy) = self.location.net_offset;
        let mut point = (x - dx, y - dy, 0.0);
        proj4rs::transform::transform(&self.net, &self.wgs84, &mut point).map_err(|e| {
            BridgeError::Projection {
                message: format!("`{}`: {e}", self.location.proj),
            }
        })?;
        Ok((point.0.to_degrees(), point.1.to_degrees()))
    }
}

/// Where a site's harvesters are: a position on some lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct SitePlacement {
    /// The site's name in the scenario.
    pub site: String,
    /// The SUMO lane ids with a harvester (one unit per lane, docs/model.md §2).
    pub lanes: Vec<String>,
    /// Position along each of those lanes (m from the lane's start).
    pub pos_m: f64,
}

impl Network {
    /// The lane passenger cars may drive nearest to a point (network coordinates): its id, the
    /// position along it (m, scaled to the lane's length) and the distance to it (m).
    pub fn nearest_passenger_lane(&self, x: f64, y: f64) -> Option<(String, f64, f64)> {
        let mut best: Option<(String, f64, f64)> = None;
        for lane in self
            .lanes
            .values()
            .filter(|l| l.passenger && l.shape.len() >= 2)
        {
            let (along, distance, drawn) = project(&lane.shape, (x, y));
            if best.as_ref().is_none_or(|b| distance < b.2) {
                let pos = if drawn > 0.0 {
                    along * lane.length_m / drawn
                } else {
                    0.0
                };
                best = Some((lane.id.clone(), pos.clamp(0.0, lane.length_m), distance));
            }
        }
        best
    }

    /// Network coordinates of a WGS84 longitude and latitude (degrees), through the network's
    /// `<location projParameter>` and `netOffset`.
    pub fn lonlat_to_xy(&self, lon: f64, lat: f64) -> Result<(f64, f64)> {
        let location = self
            .location
            .as_ref()
            .filter(|l| l.proj != "!")
            .ok_or_else(|| BridgeError::Projection {
                message: "the network has no <location projParameter>: give x and y".into(),
            })?;
        let fail = |e: proj4rs::errors::Error| BridgeError::Projection {
            message: format!("`{}`: {e}", location.proj),
        };
        let wgs84 = proj4rs::Proj::from_proj_string(WGS84).map_err(fail)?;
        let net = proj4rs::Proj::from_proj_string(&location.proj).map_err(fail)?;
        let mut point = (lon.to_radians(), lat.to_radians(), 0.0);
        proj4rs::transform::transform(&wgs84, &net, &mut point).map_err(fail)?;
        Ok((
            point.0 + location.net_offset.0,
            point.1 + location.net_offset.1,
        ))
    }

    /// The network's projection to WGS84, or None when it has none (`projParameter="!"`, or
    /// no `<location>`).
    pub fn projection(&self) -> Result<Option<Projection>> {
        let Some(location) = self.location.as_ref().filter(|l| l.proj != "!") else {
            return Ok(None);
        };
        let fail = |e: proj4rs::errors::Error| BridgeError::Projection {
            message: format!("`{}`: {e}", location.proj),
        };
        Ok(Some(Projection {
            wgs84: proj4rs::Proj::from_proj_string(WGS84).map_err(fail)?,
            net: proj4rs::Proj::from_proj_string(&location.proj).map_err(fail)?,
            location: location.clone(),
        }))
    }

    /// Places a site on the lanes of `edge` (all of them) or on the given `lanes`, at `pos_m`
    /// from the lane start; errors name the site and what does not fit.
    pub fn place(
        &self,
        site: &str,
        edge: Option<&str>,
        lanes: &[String],
        pos_m: f64,
    ) -> Result<SitePlacement> {
        let fail = |message: String| BridgeError::Site {
            site: site.to_string(),
            message,
        };
        let lanes: Vec<String> = match (edge, lanes.is_empty()) {
            (Some(e), true) => self
                .edges
                .get(e)
                .cloned()
                .ok_or_else(|| fail(format!("no edge `{e}` in the network")))?,
            (None, false) => lanes.to_vec(),
            (Some(_), false) => return Err(fail("give an edge or lanes, not both".into())),
            (None, true) => return Err(fail("needs an edge or lanes of the network".into())),
        };
        for id in &lanes {
            let lane = self
                .lanes
                .get(id)
                .ok_or_else(|| fail(format!("no lane `{id}` in the network")))?;
            if !(pos_m >= 0.0 && pos_m <= lane.length_m) {
                return Err(fail(format!(
                    "position {pos_m} m is past lane `{id}`, which is {} m long",
                    lane.length_m
                )));
            }
        }
        Ok(SitePlacement {
            site: site.to_string(),
            lanes,
            pos_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NET: &str = r#"<?xml version="1.0"?>
<net version="1.20">
  <edge id=":j_0" function="internal"><lane id=":j_0_0" index="0" speed="5" length="3.2"/></edge>
  <edge id="in" from="a" to="b">
    <lane id="in_0" index="0" speed="8.33" length="120.5"/>
    <lane id="in_1" index="1" speed="8.33" length="120.5"/>
  </edge>
</net>"#;

    fn net() -> Network {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.net.xml");
        std::fs::write(&path, NET).unwrap();
        read_network(&path).unwrap()
    }

    /// Bologna's Pasubio network's location, and three lanes: a bus lane, two car lanes.
    const PLACED: &str = r#"<?xml version="1.0"?>
<net version="1.20">
  <location netOffset="-683200.41,-4929458.50" convBoundary="0.00,0.00,1827.72,1339.53" projParameter="+proj=utm +zone=32 +ellps=WGS84 +datum=WGS84 +units=m +no_defs"/>
  <edge id="bus" from="a" to="b">
    <lane id="bus_0" index="0" allow="bus" speed="13.9" length="100" shape="0,0 100,0"/>
  </edge>
  <edge id="main" from="a" to="b">
    <lane id="main_0" index="0" disallow="pedestrian" speed="13.9" length="200" shape="0,10 100,10 100,110"/>
    <lane id="side_0" index="0" disallow="passenger bus" speed="13.9" length="100" shape="0,5 100,5"/>
  </edge>
</net>"#;

    #[test]
    fn a_point_goes_to_the_nearest_lane_passenger_cars_may_drive() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("placed.net.xml");
        std::fs::write(&path, PLACED).unwrap();
        let net = read_network(&path).unwrap();
        // Nearest to the bus lane and the one closed to cars, but those are not for cars.
        let (lane, pos, distance) = net.nearest_passenger_lane(40.0, 2.0).unwrap();
        assert_eq!(lane, "main_0");
        assert!((pos - 40.0).abs() < 1e-9 && (distance - 8.0).abs() < 1e-9);
        // Along the second segment: 100 m of the first plus 30 m.
        let (_, pos, _) = net.nearest_passenger_lane(103.0, 40.0).unwrap();
        assert!((pos - 130.0).abs() < 1e-9, "{pos}");
        // Via Pasubio, Bologna (44.4975 N, 11.3170 E) is inside the network's boundary.
        let (x, y) = net.lonlat_to_xy(11.3170, 44.4975).unwrap();
        assert!(
            (0.0..=1827.72).contains(&x) && (0.0..=1339.53).contains(&y),
            "{x}, {y}"
        );
        // And back: network coordinates to the same degrees.
        let projection = net.projection().unwrap().expect("a projection");
        let (lon, lat) = projection.to_lonlat(x, y).unwrap();
        assert!(
            (lon - 11.3170).abs() < 1e-9 && (lat - 44.4975).abs() < 1e-9,
            "{lon}, {lat}"
        );
        assert!(super::Network::default().projection().unwrap().is_none());
        // The lane's point 130 m along: 30 m up its second segment.
        assert_eq!(net.lanes["main_0"].point_at(130.0), Some((100.0, 40.0)));
        assert!(
            net.lanes["main_0"].allows("passenger") && !net.lanes["main_0"].allows("pedestrian")
        );
        assert!(net.lanes["bus_0"].allows("bus") && !net.lanes["bus_0"].allows("passenger"));
        let err = super::Network::default()
            .lonlat_to_xy(11.3, 44.5)
            .unwrap_err();
        assert!(err.to_string().contains("give x and y"), "{err}");
    }

    #[test]
    fn reads_normal_lanes_and_places_sites() {
        let net = net();
        assert_eq!(net.lanes.len(), 2);
        assert_eq!(net.edges["in"], vec!["in_0", "in_1"]);
        let p = net.place("gate", Some("in"), &[], 60.0).unwrap();
        assert_eq!(p.lanes.len(), 2);
        let err = net
            .place("gate", Some("in"), &[], 130.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("past lane `in_0`, which is 120.5 m long"),
            "{err}"
        );
        let err = net
            .place("gate", None, &["in_7".into()], 10.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no lane `in_7`"), "{err}");
    }

    #[test]
    fn malformed_network_names_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b.net.xml");
        std::fs::write(
            &path,
            "<net>\n<edge id=\"e\">\n<lane id=\"e_0\" length=\"x\"/>\n</edge></net>",
        )
        .unwrap();
        let err = read_network(&path).unwrap_err().to_string();
        assert!(
            err.contains("line 3") && err.contains("expected a number"),
            "{err}"
        );
        std::fs::write(&path, "<net>\n<edge id=\"e\">\n</lane></net>").unwrap();
        let err = read_network(&path).unwrap_err().to_string();
        assert!(err.contains("line 3"), "{err}");
    }
}
