//! The detectors a run needs: one `instantInductionLoop` per lane at each site.

use crate::confine::check_path;
use crate::error::Result;
use crate::net::SitePlacement;
use std::path::Path;

/// One detector: its id and where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Detector {
    pub id: String,
    pub site: String,
    pub lane: String,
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
    let mut xml = String::from("<additional>\n");
    for d in detectors {
        xml.push_str(&format!(
            "    <inductionLoop id=\"{}\" lane=\"{}\" pos=\"{}\" period=\"86400\" file=\"NUL\"/>\n",
            escape(&d.id),
            escape(&d.lane),
            d.pos_m
        ));
    }
    xml.push_str("</additional>\n");
    xml
}

fn escape(s: &str) -> String {
    quick_xml::escape::escape(s).into_owned()
}
