//! Runs the `bumpyield` binary for the integration tests.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

pub struct Run {
    pub code: i32,
    #[allow(dead_code)] // not every test crate reads it
    pub stdout: String,
    pub stderr: String,
}

pub fn bumpyield(dir: &Path, args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("bumpyield runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

pub fn here() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The rows of a CSV text as column → value maps.
#[allow(dead_code)] // not every test crate reads CSV
pub fn records(text: &str) -> Vec<BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    reader
        .records()
        .map(|r| {
            header
                .iter()
                .cloned()
                .zip(r.expect("row").iter().map(String::from))
                .collect()
        })
        .collect()
}

/// The shipped bologna-pasubio scenario (its SUMO files as published) copied into
/// `dir/bologna-pasubio`.
#[allow(dead_code)] // not every test crate runs it
pub fn pasubio_copy(dir: &Path) -> std::path::PathBuf {
    let shipped = here().join("scenarios/bologna-pasubio");
    let folder = dir.join("bologna-pasubio");
    std::fs::create_dir_all(folder.join("sumo")).expect("folder");
    std::fs::copy(shipped.join("scenario.toml"), folder.join("scenario.toml")).expect("copy");
    for entry in std::fs::read_dir(shipped.join("sumo")).expect("sumo files") {
        let path = entry.expect("entry").path();
        std::fs::copy(
            &path,
            folder.join("sumo").join(path.file_name().expect("name")),
        )
        .expect("copy");
    }
    folder
}

/// Fails the test unless SUMO_HOME has a SUMO.
#[allow(dead_code)] // not every test crate runs SUMO
pub fn need_sumo() {
    let found =
        std::env::var_os("SUMO_HOME").is_some_and(|h| Path::new(&h).join("bin/sumo").is_file());
    assert!(
        found,
        "this test needs SUMO: run `cargo xtask test` (it installs SUMO), or pip install \
         eclipse-sumo==1.28.0 and set SUMO_HOME"
    );
}
