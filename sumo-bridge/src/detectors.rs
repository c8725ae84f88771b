//! The detectors a run needs (one `instantInductionLoop` per lane at each site), and the
//! induction loops of a user's additional files (sites can be placed at them).

use crate::confine::check_path;
use crate::error::Result;
use crate::net::SitePlacement;
use crate::xml::{for_each_element, open, xml_error};
use quick_xml::events::Event;
use std::path::{Path, PathBuf};

/// One detector: its id and where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Detector {
    /// The loop's SUMO id, `bump_<site>_<lane>`.
    pub id: String,
    /// The harvester site it watches.
    pub site: String,
    /// The SUMO lane id it is on (one harvester unit per lane, docs/model.md §2).
    pub lane: String,
    /// The site's position along the lane (m from the lane's start): a vehicle is counted when
    /// its front passes it.
    pub pos_m: f64,
}

/// The detectors of the sites, named `bump_<site>_<lane>`.
pub fn detectors(sites: &[SitePlacement]) -> Vec<Detector> {
    sites
        .iter()
        .flat_map(|s| {
            s.lanes.iter().map(move |lane| Detector {
                id: format!("bump_{}_{}", s.site, lane),
                site: s.site.clone(),
                lane: lane.clone(),
                pos_m: s.pos_m,
            })
        })
        .collect()
}

/// An additional file with the detectors writing to `output` (a file name, or
/// `127.0.0.1:PORT` to stream to a listener); a name with a comma is refused
/// ([`crate::confine::check_path`]).
pub fn additional_file(detectors: &[Detector], output: &str) -> Result<String> {
    check_path(Path::new(output))?;
    let mut xml = String::from("<additional>\n");
    for d in detectors {
        xml.push_str(&format!(
            "    <instantInductionLoop id=\"{}\" lane=\"{}\" pos=\"{}\" file=\"{}\"/>\n",
            escape(&d.id),
            escape(&d.lane),
            d.pos_m,
            escape(output)
        ));
    }
    xml.push_str("</additional>\n");
    Ok(xml)
}

/// An additional file with an E1 induction loop per detector, for stepped clients (TraCI,
/// libsumo); their results go nowhere, the client reads them each step.
pub fn e1_file(detectors: &[Detector]) -> String {
    e1_loops(detectors, "NUL")
}

/// The same loops writing their (daily) results to `output`, for a SUMO run by hand; a name
/// with a comma is refused.
pub fn e1_file_writing(detectors: &[Detector], output: &str) -> Result<String> {
    check_path(Path::new(output))?;
    Ok(e1_loops(detectors, output))
}

fn e1_loops(detectors: &[Detector], output: &str) -> String {
    let mut xml = String::from("<additional>\n");
    for d in detectors {
        xml.push_str(&format!(
            "    <inductionLoop id=\"{}\" lane=\"{}\" pos=\"{}\" period=\"86400\" file=\"{}\"/>\n",
            escape(&d.id),
            escape(&d.lane),
            d.pos_m,
            escape(output)
        ));
    }
    xml.push_str("</additional>\n");
    xml
}

fn escape(s: &str) -> String {
    quick_xml::escape::escape(s).into_owned()
}

/// The elements of an induction loop in a user's additional file.
pub const LOOP_ELEMENTS: &[&str] = &["e1Detector", "inductionLoop", "instantInductionLoop"];

/// Detectors: they measure and write outputs, and never change the traffic.
const DETECTOR_ELEMENTS: &[&str] = &[
    "e1Detector",
    "inductionLoop",
    "instantInductionLoop",
    "e2Detector",
    "laneAreaDetector",
    "e3Detector",
    "entryExitDetector",
    "routeProbe",
];

/// An induction loop of a user's additional file: where it is, and where it is written.
#[derive(Debug, Clone, PartialEq)]
pub struct UserLoop {
    /// The loop's id in the user's file.
    pub id: String,
    /// The SUMO lane id it is on.
    pub lane: String,
    /// Position along the lane (m), as written: negative counts back from the lane's end
    /// (SUMO's rule).
    pub pos_m: f64,
    /// The additional file that declares it.
    pub file: PathBuf,
    /// Its line in that file (1-based).
    pub line: usize,
}

/// The induction loops of the given additional files, in file order.
pub fn read_loops(files: &[PathBuf]) -> Result<Vec<UserLoop>> {
    let mut out = Vec::new();
    for path in files {
        for_each_element(open(path)?, path, LOOP_ELEMENTS, &mut |e| {
            out.push(UserLoop {
                id: e.require("id", path)?.to_string(),
                lane: e.require("lane", path)?.to_string(),
                pos_m: e.number("pos", path)?.unwrap_or(0.0),
                file: path.clone(),
                line: e.line,
            });
            Ok(())
        })?;
    }
    Ok(out)
}

/// Whether an additional file holds detectors only (its outputs are then all it adds to a run).
pub fn holds_only_detectors(path: &Path) -> Result<bool> {
    let mut reader = quick_xml::Reader::from_reader(open(path)?);
    let mut buf = Vec::new();
    let mut depth = 0usize;
    let mut only = true;
    loop {
        let event = reader
            .read_event_into(&mut buf)
            .map_err(|e| xml_error(path, 0, e.to_string()))?;
        match &event {
            Event::Eof => return Ok(only),
            Event::Start(e) | Event::Empty(e) => {
                if depth == 1
                    && !DETECTOR_ELEMENTS
                        .iter()
                        .any(|d| d.as_bytes() == e.name().as_ref())
                {
                    only = false;
                }
                if matches!(event, Event::Start(_)) {
                    depth += 1;
                }
            }
            Event::End(_) => depth = depth.saturating_sub(1),
            _ => {}
        }
        buf.clear();
    }
}
