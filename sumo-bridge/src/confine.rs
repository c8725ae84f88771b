//! Keeping SUMO inside the run's folder: what a scenario's files and names may not do.
//!
//! Measured on SUMO 1.28.0:
//! - A route file can switch on a vehicle device and name its output, per vType or per vehicle
//!   (`<param key="has.ssm.device" value="true"/><param key="device.ssm.file" value="/any/path"/>`,
//!   likewise `device.toc.file`): SUMO writes that file wherever it says, relative paths
//!   against the route file's folder. `--device.ssm.probability 0` does not stop it (an explicit
//!   `has.ssm.device` wins), and `<include href>` and external XML entities bring in more such
//!   files.
//! - `--output-prefix P` is put before the last component of every output path:
//!   `dir/name` becomes `dir/Pname`. With P the run's folder as an absolute path, an output
//!   named without a folder lands in the run's folder, and one with a folder becomes
//!   `dir//run/folder/name`, which does not exist: SUMO refuses to start ("Could not build output
//!   file"). So SUMO runs in the run's folder with `--output-prefix <run folder>/`, and the
//!   bridge's own outputs are named without folders.
//! - An output named `host:port` is a TCP connection, and the prefix does not apply to it: a
//!   route file's `device.ssm.file="10.0.0.1:9999"` streams to any host. The route files are
//!   therefore read before SUMO starts, and any `device.*` parameter naming a file or an
//!   output, any entity declaration, is refused ([`check_route_file`]).
//! - SUMO splits list options (`-r`, `-a`) at commas: a file name with a comma would be read as
//!   several files, so such paths are refused ([`check_path`]).

use crate::error::{BridgeError, Result};
use crate::xml::{for_each_element_and_doctype, open, Element};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// How deep `<include href>` may nest in a route file.
const MAX_INCLUDE_DEPTH: usize = 8;

/// Refuses a path that SUMO would read as something else: one with a comma.
pub fn check_path(path: &Path) -> Result<()> {
    if path.to_string_lossy().contains(',') {
        return Err(BridgeError::UnsafePath {
            path: path.to_path_buf(),
            reason: "contains a comma, and SUMO splits file lists at commas",
        });
    }
    Ok(())
}

/// Refuses a run folder that cannot be SUMO's `--output-prefix`: besides a comma, `TIME`,
/// which SUMO replaces by the time of day there.
pub fn check_run_folder(path: &Path) -> Result<()> {
    check_path(path)?;
    if path.to_string_lossy().contains("TIME") {
        return Err(BridgeError::UnsafePath {
            path: path.to_path_buf(),
            reason: "contains `TIME`, which SUMO's --output-prefix replaces by the time of day",
        });
    }
    Ok(())
}

/// Whether a vehicle or vType parameter makes a SUMO device write (or read) a file, or stream
/// to a socket: `device.<name>.file`, `….files`, `….output`, `….input-file`.
fn names_a_device_file(key: &str) -> bool {
    key.starts_with("device.")
        && (key.ends_with("file") || key.ends_with("files") || key.ends_with("output"))
}

/// Refuses a route file (and the files it includes) that would make SUMO write files or open
/// connections: `device.*.file`/`.output` parameters, and entity declarations (SUMO expands
/// external entities, bringing in files this check cannot see).
pub fn check_route_file(path: &Path) -> Result<()> {
    let mut seen = BTreeSet::new();
    check_file(path, 0, &mut seen, None)
}

/// The attributes that name an element's output in an additional file: detectors' and
/// meandata's `file`, calibrators' `output`, timed events' `dest`.
const OUTPUT_ATTRIBUTES: &[&str] = &["file", "output", "dest"];

/// Checks an additional file as [`check_route_file`] does, and adds to `outputs` the names
/// (without folders) of the files its elements and the files it includes write.
pub fn additional_outputs(path: &Path, outputs: &mut BTreeSet<String>) -> Result<()> {
    let mut seen = BTreeSet::new();
    check_file(path, 0, &mut seen, Some(outputs))
}

/// A path's last component as SUMO splits it (at `/` and `\`).
pub fn last_component(path: &str) -> &str {
    path.rsplit(['/', '\\']).next().unwrap_or(path)
}

/// An additional file's output as SUMO 1.28.0 takes it: `host:port` (a colon past the second
/// character) is a TCP connection, refused; a file goes into the folder it names, relative to
/// the additional file, which must exist (SUMO creates none).
fn check_output(path: &Path, e: &Element, key: &str, file: &str) -> Result<()> {
    if file.find(':').is_some_and(|colon| colon > 1) {
        return Err(BridgeError::ScenarioOutput {
            file: path.to_path_buf(),
            line: e.line,
            what: format!(
                "<{} {key}=\"{file}\"> names a TCP connection (host:port)",
                e.name
            ),
        });
    }
    let folder = file.len() - last_component(file).len();
    let folder = path.parent().unwrap_or(Path::new("")).join(&file[..folder]);
    if !folder.is_dir() {
        return Err(crate::xml::xml_error(
            path,
            e.line,
            format!(
                "<{} {key}=\"{file}\">: there is no folder {} to write it in (SUMO creates none)",
                e.name,
                folder.display()
            ),
        ));
    }
    Ok(())
}

fn check_file(
    path: &Path,
    depth: usize,
    seen: &mut BTreeSet<PathBuf>,
    mut outputs: Option<&mut BTreeSet<String>>,
) -> Result<()> {
    check_path(path)?;
    if !seen.insert(path.to_path_buf()) {
        return Ok(());
    }
    let mut includes: Vec<(PathBuf, usize)> = Vec::new();
    // Every element when outputs are wanted (any may write one), else the two that matter.
    let elements: &[&str] = match outputs {
        Some(_) => &[],
        None => &["param", "include"],
    };
    for_each_element_and_doctype(
        open(path)?,
        path,
        elements,
        &mut |e| {
            if let Some(outputs) = outputs.as_deref_mut() {
                for key in OUTPUT_ATTRIBUTES {
                    if let Some(file) = e.get(key) {
                        check_output(path, e, key, file)?;
                        outputs.insert(last_component(file).to_string());
                    }
                }
            }
            if e.name == "include" {
                let href = e.require("href", path)?;
                let folder = path.parent().unwrap_or(Path::new(""));
                includes.push((folder.join(href), e.line));
                return Ok(());
            }
            let key = e.get("key").unwrap_or_default();
            if e.name == "param" && names_a_device_file(key) {
                return Err(BridgeError::ScenarioOutput {
                    file: path.to_path_buf(),
                    line: e.line,
                    what: format!(
                        "<param key=\"{key}\"> names a device's file or output (`{}`)",
                        e.get("value").unwrap_or_default()
                    ),
                });
            }
            Ok(())
        },
        &mut |doctype, line| {
            if doctype.contains("ENTITY") {
                return Err(BridgeError::ScenarioOutput {
                    file: path.to_path_buf(),
                    line,
                    what: "an <!ENTITY> declaration (SUMO would read files through it that \
                           cannot be checked)"
                        .into(),
                });
            }
            Ok(())
        },
    )?;
    for (include, line) in includes {
        if depth >= MAX_INCLUDE_DEPTH {
            return Err(crate::xml::xml_error(
                path,
                line,
                format!("<include> nested more than {MAX_INCLUDE_DEPTH} deep"),
            ));
        }
        check_file(&include, depth + 1, seen, outputs.as_deref_mut())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn route_file(dir: &Path, name: &str, text: &str) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("write");
        path
    }

    #[test]
    fn commas_and_time_are_refused() {
        assert!(check_path(Path::new("/runs/day.rou.xml")).is_ok());
        let err = check_path(Path::new("/runs/a,b.rou.xml")).expect_err("comma");
        assert!(err.to_string().contains("comma"), "{err}");
        assert!(check_run_folder(Path::new("/runs/x")).is_ok());
        let err = check_run_folder(Path::new("/runs/TIME")).expect_err("TIME");
        assert!(err.to_string().contains("--output-prefix"), "{err}");
    }

    #[test]
    fn device_outputs_in_route_files_are_refused() {
        let dir = tempfile::tempdir().expect("dir");
        let clean = route_file(
            dir.path(),
            "clean.rou.xml",
            r#"<routes>
    <vType id="car"><param key="has.ssm.device" value="false"/></vType>
    <vehicle id="a" type="car" depart="0"><param key="color" value="red"/></vehicle>
</routes>"#,
        );
        check_route_file(&clean).expect("a clean route file");
        for (key, value) in [
            ("device.ssm.file", "/tmp/ssm.xml"),
            ("device.toc.file", "../toc.xml"),
            ("device.ssm.file", "10.0.0.1:9999"),
            ("device.rerouting.output", "weights.xml"),
            ("device.fcd-replay.files", "in.xml"),
        ] {
            let text = format!(
                "<routes>\n    <vType id=\"spy\">\n        <param key=\"{key}\" value=\"{value}\"/>\n    </vType>\n</routes>"
            );
            let bad = route_file(dir.path(), "bad.rou.xml", &text);
            let err = check_route_file(&bad).expect_err(key).to_string();
            assert!(
                err.contains("bad.rou.xml, line 3") && err.contains(key) && err.contains(value),
                "{err}"
            );
        }
    }

    #[test]
    fn includes_are_followed_and_entities_refused() {
        let dir = tempfile::tempdir().expect("dir");
        std::fs::create_dir(dir.path().join("more")).expect("dir");
        route_file(
            &dir.path().join("more"),
            "inner.xml",
            r#"<routes><vehicle id="a" depart="0"><param key="device.ssm.file" value="x.xml"/></vehicle></routes>"#,
        );
        let outer = route_file(
            dir.path(),
            "outer.rou.xml",
            r#"<routes><include href="more/inner.xml"/></routes>"#,
        );
        let err = check_route_file(&outer)
            .expect_err("included output")
            .to_string();
        assert!(err.contains("inner.xml, line 1"), "{err}");

        let looping = route_file(
            dir.path(),
            "self.rou.xml",
            r#"<routes><include href="self.rou.xml"/></routes>"#,
        );
        check_route_file(&looping).expect("a file that includes itself is read once");

        let entity = route_file(
            dir.path(),
            "entity.rou.xml",
            "<?xml version=\"1.0\"?>\n<!DOCTYPE routes [\n<!ENTITY other SYSTEM \"more/inner.xml\">\n]>\n<routes>&other;</routes>",
        );
        let err = check_route_file(&entity).expect_err("entity").to_string();
        assert!(
            err.contains("entity.rou.xml, line 2") && err.contains("ENTITY"),
            "{err}"
        );
    }
}
