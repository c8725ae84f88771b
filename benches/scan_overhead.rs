//! `bumpyield scan` against SUMO alone on the same inputs, street-grid and Bologna's Pasubio
//! peak hour side by side in one run (the issue's goal: scan ≤ 1.2 × SUMO alone). Pin to one
//! core, as docs/sumo-notes.md says, so SUMO and the batch share it as they would a busy machine:
//!
//!     SUMO_HOME=... taskset -c 0 cargo bench --bench scan_overhead
//!
//! "sumo alone" is SUMO on the scenario's network and demand with the scan's seed and options,
//! once per SUMO run the scan makes (street-grid: its four day types; pasubio: `sumo -c
//! run.sumocfg`, its own detectors and outputs written), without loops of ours; "scan" is the
//! `bumpyield scan` binary end to end (every passenger lane a candidate, its loops in SUMO,
//! every crossing simulated, scan.csv, scan.geojson and summary.json written). Each is timed
//! `BENCH_RUNS` times (default 3); the median is printed.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// A copy of the shipped scenario `name` in `dir` (its SUMO files as they are).
fn copy(dir: &Path, name: &str) -> PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let folder = dir.join(name);
    copy_folder(&shipped, &folder);
    folder
}

fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("folder");
    for entry in std::fs::read_dir(from).expect("files") {
        let path = entry.expect("entry").path();
        let target = to.join(path.file_name().expect("name"));
        if path.is_dir() {
            copy_folder(&path, &target);
        } else {
            std::fs::copy(&path, &target).expect("copy");
        }
    }
}

/// Runs `command` to success, quietly.
fn run(command: &mut Command) {
    let status = command
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("starts");
    assert!(status.success(), "{command:?}");
}

/// The median of `runs` timings of `work` (s).
fn median_s(runs: usize, work: &mut dyn FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let started = Instant::now();
            work();
            started.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// The SUMO runs of a scan of `folder`, as its summary.json records them: (working folder,
/// arguments), with the network and routes resolved in the scenario's folder.
fn sumo_runs_of(folder: &Path, summary: &Path) -> Vec<Vec<String>> {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(summary).expect("summary")).expect("json");
    let list = |v: &serde_json::Value| -> Vec<String> {
        v.as_array()
            .expect("list")
            .iter()
            .map(|s| folder.join(s.as_str().expect("text")).display().to_string())
            .collect()
    };
    summary["sumo_runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| {
            let mut args = vec![
                "-n".to_string(),
                list(&serde_json::json!([r["net"]]))[0].clone(),
            ];
            args.extend(["-r".to_string(), list(&r["routes"]).join(",")]);
            let additional = list(&r["additional"]);
            if !additional.is_empty() {
                args.extend(["-a".to_string(), additional.join(",")]);
            }
            for o in r["options"].as_array().expect("options") {
                args.push(o.as_str().expect("option").to_string());
            }
            args.extend(["--no-step-log".into(), "--no-warnings".into()]);
            args
        })
        .collect()
}

fn main() {
    let Ok(sumo) = sumo_bridge::sumo::sumo_binary() else {
        eprintln!("!!! scan_overhead needs SUMO: set SUMO_HOME (cargo xtask sumo-home)");
        return;
    };
    let runs: usize = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(3)
        .max(1);
    let dir = tempfile::tempdir().expect("temp dir");
    println!(
        "{:<18}{:>12}{:>14}{:>10}{:>12}",
        "scenario", "candidates", "sumo alone s", "scan s", "scan/sumo"
    );
    for name in ["street-grid", "bologna-pasubio"] {
        let folder = copy(dir.path(), name);
        let out = folder.join("scan-out");
        let mut scan = || {
            run(Command::new(env!("CARGO_BIN_EXE_bumpyield"))
                .args(["scan", ".", "--quiet", "--out"])
                .arg(&out)
                .current_dir(&folder));
        };
        let scan_s = median_s(runs, &mut scan);
        let candidates = std::fs::read_to_string(out.join("scan.csv"))
            .expect("scan.csv")
            .lines()
            .count()
            - 1;
        let alone_s = if name == "bologna-pasubio" {
            let sumo_dir = folder.join("sumo");
            median_s(runs, &mut || {
                run(Command::new(&sumo)
                    .args(["-c", "run.sumocfg", "--no-warnings", "--no-step-log"])
                    .current_dir(&sumo_dir));
            })
        } else {
            let jobs = sumo_runs_of(&folder, &out.join("summary.json"));
            let work = folder.join("alone");
            std::fs::create_dir_all(&work).expect("folder");
            median_s(runs, &mut || {
                for args in &jobs {
                    run(Command::new(&sumo).args(args).current_dir(&work));
                }
            })
        };
        println!(
            "{name:<18}{candidates:>12}{alone_s:>14.2}{scan_s:>10.2}{:>12.2}",
            scan_s / alone_s
        );
    }
}
