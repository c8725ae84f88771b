//! A SUMO configuration file (`.sumocfg`) as SUMO reads it: every option of its sections
//! (`<input>`, `<output>`, `<time>`, `<processing>`, `<report>`, ...) as `<name value="..."/>`,
//! in file order, the file-valued ones resolved relative to the configuration's folder as SUMO
//! resolves them.

use crate::error::{BridgeError, Result};
use crate::xml::{open, xml_error};
use quick_xml::events::Event;
use std::path::{Path, PathBuf};

/// Options that name input files (a comma-separated list for the `-files` ones).
pub const INPUT_FILE_OPTIONS: &[&str] = &[
    "net-file",
    "route-files",
    "additional-files",
    "weight-files",
    "load-state",
    "junction-taz",
];

/// Whether an option names a file SUMO writes: every `*-output` and `*.output` option (the
/// devices'), the logs, the network and state dumps.
pub fn is_output_option(name: &str) -> bool {
    name.ends_with("-output")
        || name.ends_with(".output")
        || matches!(
            name,
            "log"
                | "message-log"
                | "error-log"
                | "netstate-dump"
                | "save-state.files"
                | "save-state.prefix"
                | "pedestrian.jupedsim.wkt"
                | "pedestrian.jupedsim.py"
        )
}

/// Options that make SUMO write a file or print and exit without simulating.
pub const EXIT_OPTIONS: &[&str] = &[
    "save-configuration",
    "save-template",
    "save-schema",
    "help",
    "version",
];

/// One option as the configuration gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigOption {
    /// SUMO's option name, without dashes (`route-files`, `begin`, `step-length`).
    pub name: String,
    /// The `value` attribute as written (file lists not yet split or resolved).
    pub value: String,
    /// The line of the configuration file it is on (1-based), for error messages.
    pub line: usize,
}

/// A configuration file's options.
#[derive(Debug, Clone)]
pub struct SumoConfig {
    /// The `.sumocfg` read; its folder is the base of relative file names.
    pub file: PathBuf,
    /// Every option of every section, in file order.
    pub options: Vec<ConfigOption>,
}

impl SumoConfig {
    /// The value of an option, if the configuration sets it.
    pub fn value(&self, name: &str) -> Option<&str> {
        self.options
            .iter()
            .find(|o| o.name == name)
            .map(|o| o.value.as_str())
    }

    /// The files of a file-valued option, relative paths resolved against the configuration's
    /// folder (SUMO's rule), in the configuration's order.
    pub fn files(&self, name: &str) -> Vec<PathBuf> {
        let folder = self.file.parent().unwrap_or(Path::new(""));
        self.value(name)
            .map(|v| {
                v.split(',')
                    .map(str::trim)
                    .filter(|f| !f.is_empty())
                    .map(|f| folder.join(f))
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The options that name neither input files nor outputs, as given.
    pub fn plain_options(&self) -> impl Iterator<Item = &ConfigOption> {
        self.options.iter().filter(|o| {
            !INPUT_FILE_OPTIONS.contains(&o.name.as_str()) && !is_output_option(&o.name)
        })
    }

    /// The output options the configuration sets (they are redirected into the run's folder).
    pub fn output_options(&self) -> impl Iterator<Item = &ConfigOption> {
        self.options.iter().filter(|o| is_output_option(&o.name))
    }
}

/// Reads a `.sumocfg` (root `<configuration>` or `<sumoConfiguration>`).
pub fn read_config(path: &Path) -> Result<SumoConfig> {
    let mut reader = quick_xml::Reader::from_reader(open(path)?);
    reader.config_mut().check_end_names = true;
    let mut buf = Vec::new();
    let mut depth = 0usize;
    let mut line = 1usize;
    let mut options = Vec::new();
    let mut root_seen = false;
    loop {
        let event = reader
            .read_event_into(&mut buf)
            .map_err(|e| xml_error(path, line, e.to_string()))?;
        let newlines = match &event {
            Event::Start(e) | Event::Empty(e) => e.as_ref().iter().filter(|b| **b == b'\n').count(),
            Event::Text(t) => t.as_ref().iter().filter(|b| **b == b'\n').count(),
            Event::Comment(t) => t.as_ref().iter().filter(|b| **b == b'\n').count(),
            _ => 0,
        };
        match &event {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                if depth == 0 {
                    if name != "configuration" && name != "sumoConfiguration" {
                        return Err(xml_error(
                            path,
                            line,
                            format!("<{name}>: expected a SUMO configuration (<configuration> or <sumoConfiguration>)"),
                        ));
                    }
                    root_seen = true;
                } else if depth == 2 {
                    let value = e
                        .attributes()
                        .flatten()
                        .find(|a| a.key.as_ref() == b"value")
                        .map(|a| String::from_utf8_lossy(&a.value).into_owned())
                        .ok_or_else(|| {
                            xml_error(
                                path,
                                line,
                                format!("<{name}> without the `value` attribute"),
                            )
                        })?;
                    options.push(ConfigOption { name, value, line });
                }
                if matches!(event, Event::Start(_)) {
                    depth += 1;
                }
            }
            Event::End(_) => depth = depth.saturating_sub(1),
            _ => {}
        }
        line += newlines;
        buf.clear();
    }
    if !root_seen {
        return Err(BridgeError::Xml {
            file: path.to_path_buf(),
            line,
            message: "not a SUMO configuration (no <configuration> element)".into(),
        });
    }
    Ok(SumoConfig {
        file: path.to_path_buf(),
        options,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_configuration_gives_its_options_and_its_files_relative_to_itself() {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("run.sumocfg");
        std::fs::write(
            &file,
            "<?xml version=\"1.0\"?>\n<sumoConfiguration>\n  <input>\n    <net-file value=\"a.net.xml\"/>\n\
             <route-files value=\"r1.rou.xml, r2.rou.xml\"/>\n  </input>\n  <output>\n\
             <tripinfo-output value=\"trips.xml\"/>\n  </output>\n  <time><step-length value=\"0.25\"/></time>\n\
             <report><log value=\"log.txt\"/><no-step-log value=\"true\"/></report>\n</sumoConfiguration>\n",
        )
        .expect("write");
        let config = read_config(&file).expect("reads");
        assert_eq!(config.files("net-file"), [dir.path().join("a.net.xml")]);
        assert_eq!(
            config.files("route-files"),
            [dir.path().join("r1.rou.xml"), dir.path().join("r2.rou.xml")]
        );
        assert_eq!(config.value("step-length"), Some("0.25"));
        let plain: Vec<&str> = config.plain_options().map(|o| o.name.as_str()).collect();
        assert_eq!(plain, ["step-length", "no-step-log"]);
        let outputs: Vec<&str> = config.output_options().map(|o| o.name.as_str()).collect();
        assert_eq!(outputs, ["tripinfo-output", "log"]);
        assert_eq!(config.options[0].line, 4);
    }

    #[test]
    fn a_file_that_is_not_a_configuration_is_refused() {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("routes.xml");
        std::fs::write(&file, "<routes/>\n").expect("write");
        let err = read_config(&file).expect_err("refused");
        assert!(
            err.to_string().contains("expected a SUMO configuration"),
            "{err}"
        );
    }
}
