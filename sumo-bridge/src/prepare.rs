//! Speed bumps slow traffic: writes each site's bump into the network by splitting its edge
//! around the site into a short edge with a low speed limit (netconvert, docs/sumo-notes.md), so that
//! SUMO's vehicles brake for it and cross at realistic speeds.

use crate::confine::check_path;
use crate::error::{BridgeError, Result};
use crate::net::{read_network, SitePlacement};
use crate::sumo::write;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The bump as SUMO sees it: a short edge with a speed limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bump {
    /// Length of the bump edge along the road (m), centred on the site.
    pub length_m: f64,
    /// Its speed limit (m/s): what SUMO's vehicles slow to over the bump.
    pub speed_mps: f64,
}

/// The id netconvert gives the bump edge of `edge` that starts at `start_m`.
fn bump_edge_id(edge: &str, start_m: f64) -> String {
    format!("{edge}.bump@{start_m}")
}

/// `$SUMO_HOME/bin/netconvert`.
fn netconvert() -> Result<PathBuf> {
    let bin = crate::sumo::sumo_binary()?.with_file_name("netconvert");
    if bin.is_file() {
        Ok(bin)
    } else {
        Err(BridgeError::SumoMissing {
            looked: format!("no {}", bin.display()),
        })
    }
}

/// Writes `out`: `net` with a bump edge around every site, and returns the sites placed on the
/// bump edges (their middle). Sites must name whole edges' lanes.
pub fn prepare_network(
    net: &Path,
    sites: &[SitePlacement],
    bump: Bump,
    out: &Path,
) -> Result<Vec<SitePlacement>> {
    let original = read_network(net)?;
    let mut splits: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for site in sites {
        let fail = |message: String| BridgeError::Site {
            site: site.site.clone(),
            message,
        };
        let edges: Vec<&str> = site
            .lanes
            .iter()
            .filter_map(|l| original.lanes.get(l))
            .map(|l| l.edge.as_str())
            .collect();
        for edge in edges {
            let length = original.lanes[&original.edges[edge][0]].length_m;
            let (a, b) = (
                site.pos_m - bump.length_m / 2.0,
                site.pos_m + bump.length_m / 2.0,
            );
            if a <= 0.0 || b >= length {
                return Err(fail(format!(
                    "a {} m bump at {} m does not fit edge `{edge}` ({length} m)",
                    bump.length_m, site.pos_m
                )));
            }
            let list = splits.entry(edge.to_string()).or_default();
            if !list.contains(&a) {
                list.push(a);
            }
        }
    }
    let mut patch = String::from("<edges>\n");
    for (edge, starts) in &splits {
        patch.push_str(&format!(
            "    <edge id=\"{}\">\n",
            quick_xml::escape::escape(edge)
        ));
        let mut starts = starts.clone();
        starts.sort_by(f64::total_cmp);
        for a in starts {
            // Named, so that the bump edge is found by its id whatever its position
            // (netconvert's own names truncate the position to whole metres).
            // (`idAfter`/`idBefore` name the edge between the two splits.)
            let bump_id = quick_xml::escape::escape(bump_edge_id(edge, a)).into_owned();
            patch.push_str(&format!(
                "        <split pos=\"{a}\" idAfter=\"{bump_id}\" speed=\"{}\"/>\n        <split pos=\"{}\" idBefore=\"{bump_id}\"/>\n",
                bump.speed_mps,
                a + bump.length_m,
            ));
        }
        patch.push_str("    </edge>\n");
    }
    patch.push_str("</edges>\n");
    let patch_file = out.with_extension("bumps.edg.xml");
    for path in [net, &patch_file, out] {
        check_path(path)?; // netconvert splits its list options at commas too
    }
    write(&patch_file, &patch)?;
    let netconvert = netconvert()?;
    let status = Command::new(&netconvert)
        .arg("-s")
        .arg(net)
        .arg("-e")
        .arg(&patch_file)
        .arg("-o")
        .arg(out)
        .arg("--no-warnings")
        .output()
        .map_err(|source| BridgeError::Spawn {
            program: netconvert.clone(),
            source,
        })?;
    if !status.status.success() {
        let text = String::from_utf8_lossy(&status.stderr);
        return Err(BridgeError::Exited {
            program: "netconvert".into(),
            status: status.status.to_string(),
            stderr_tail: text.trim().to_string(),
        });
    }
    let prepared = read_network(out)?;
    sites
        .iter()
        .map(|site| {
            let mut lanes = Vec::new();
            for lane in &site.lanes {
                let edge = &original.lanes[lane].edge;
                let start = site.pos_m - bump.length_m / 2.0;
                let bump_edge = prepared
                    .edges
                    .get_key_value(&bump_edge_id(edge, start))
                    .map(|(id, _)| id)
                    .ok_or_else(|| BridgeError::Site {
                        site: site.site.clone(),
                        message: format!("netconvert made no bump edge on `{edge}`"),
                    })?;
                let index = original.edges[edge]
                    .iter()
                    .position(|l| l == lane)
                    .unwrap_or(0);
                lanes.push(prepared.edges[bump_edge][index].clone());
            }
            Ok(SitePlacement {
                site: site.site.clone(),
                lanes,
                pos_m: bump.length_m / 2.0,
            })
        })
        .collect()
}
