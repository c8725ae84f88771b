//! The lanes of a SUMO network (`.net.xml`), to place harvester sites on.

use crate::error::{BridgeError, Result};
use crate::xml::{for_each_element, open, xml_error};
use std::collections::BTreeMap;
use std::path::Path;

/// One lane of the network.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneInfo {
    pub id: String,
    pub edge: String,
    pub length_m: f64,
    pub speed_mps: f64,
}

/// The network's normal (non-internal) lanes by id, and each edge's lanes in index order.
#[derive(Debug, Clone, Default)]
pub struct Network {
    pub lanes: BTreeMap<String, LaneInfo>,
    pub edges: BTreeMap<String, Vec<String>>,
}

/// Reads the lanes of `path`.
pub fn read_network(path: &Path) -> Result<Network> {
    let mut net = Network::default();
    let mut edge: Option<(String, bool)> = None;
    for_each_element(open(path)?, path, &["edge", "lane"], &mut |e| {
        if e.name == "edge" {
            let internal = e.get("function") == Some("internal");
            edge = Some((e.require("id", path)?.to_string(), internal));
            return Ok(());
        }
        let Some((edge_id, internal)) = &edge else {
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

/// Where a site's harvesters are: a position on some lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct SitePlacement {
    pub site: String,
    pub lanes: Vec<String>,
    pub pos_m: f64,
}

impl Network {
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
