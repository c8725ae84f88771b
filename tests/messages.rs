//! What bumpyield says: failures counted as what failed, each cause once, a merge refusal naming
//! the setting that differs, progress that never claims a finish it did not reach, plurals
//! spelled out, and the defaults a SUMO site got. The tests that run SUMO are ignored under
//! plain `cargo test`; `cargo xtask test` runs them.

mod common;

use bumpyield::scenario::Scenario;
use common::{bumpyield, here, need_sumo, Run};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

/// One lane of class-c cars on weekdays, `vehicles` a day, `replications` of each day type.
fn small(vehicles: u32, replications: u32) -> String {
    format!(
        r#"
[scenario]
name = "small"
[calendar]
year = 2027
replications = {replications}
[[site]]
id = "a"
[[traffic]]
site = "a"
day_types = ["weekday"]
vehicles_per_day = {vehicles}
mix = {{ class-c = 1.0 }}
speed = {{ mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }}
"#
    )
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).expect("write");
}

/// The shipped campus-lot-sumo scenario, copied into `dir`, with `edit` applied to each file.
fn campus_lot_sumo(dir: &Path, edit: &dyn Fn(&str, String) -> String) {
    let shipped = here().join("scenarios/campus-lot-sumo");
    for entry in std::fs::read_dir(shipped).expect("scenario folder") {
        let path = entry.expect("entry").path();
        let name = path
            .file_name()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        let text = std::fs::read_to_string(&path).expect("read");
        write(dir, &name, &edit(&name, text));
    }
}

fn refused(run: &Run) -> &str {
    assert_eq!(run.code, 2, "{}", run.stderr);
    &run.stderr
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn failed_sumo_runs_are_counted_as_sumo_runs_and_named() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    // Every weekday run fails (its route crosses an edge the network does not have).
    campus_lot_sumo(d, &|name, text| match name {
        "weekday.rou.xml" => text.replace("entry entry.98 entry.102", "entry nowhere entry.102"),
        _ => text,
    });
    let run = bumpyield(d, &["run", ".", "--out", "out", "--quiet"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr.contains(
            "check failed: 2 of 8 SUMO runs failed, on weekday (replications 0, 1) (first: SUMO on weekday (replication 0"
        ),
        "{}",
        run.stderr
    );
    assert!(run.stderr.contains("'nowhere'"), "{}", run.stderr);
    assert!(!run.stderr.contains("site-days"), "{}", run.stderr);
    let errors = std::fs::read_to_string(d.join("out.partial/errors.txt")).expect("errors.txt");
    assert_eq!(errors.lines().count(), 2, "{errors}");
}

#[test]
fn a_missing_file_is_said_once() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let placed = "[[site]]\nid = \"a\"\nsumo = { edge = \"entry.98\", pos = 2.0 }\n";
    let sumo = |table: &str| {
        format!("[scenario]\nname = \"s\"\n[calendar]\nyear = 2027\n[sumo]\n{table}\n{placed}")
    };
    std::fs::copy(
        here().join("scenarios/campus-lot-sumo/campus.net.xml"),
        d.join("campus.net.xml"),
    )
    .expect("network");
    write(d, "weekday.rou.xml", "<routes/>");
    let cases = [
        sumo("config = \"missing.sumocfg\"\nday_types = [\"weekday\"]"),
        sumo("net = \"campus.net.xml\"\nroutes = { weekday = \"weekday.rou.xml\" }\nsites_from = \"missing.add.xml\""),
        "[scenario]\nname = \"r\"\n[calendar]\nyear = 2027\n[[site]]\nid = \"a\"\n[[recorded]]\nfile = \"missing.csv\"\nday_type = \"weekday\"\n".to_string(),
    ];
    for text in cases {
        write(d, "scenario.toml", &text);
        let run = bumpyield(d, &["run", ".", "--out", "out"]);
        let stderr = refused(&run);
        assert_eq!(
            stderr.matches("No such file or directory").count(),
            1,
            "{stderr}"
        );
    }
    for args in [["run", "missing"], ["merge", "missing"]] {
        let run = bumpyield(d, &args);
        let stderr = refused(&run);
        assert_eq!(
            stderr.matches("No such file or directory").count(),
            1,
            "{stderr}"
        );
    }
}

#[test]
fn a_merge_refusal_names_the_setting_that_differs_and_both_values() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", &small(20, 1));
    let shard = |k: &str, extra: &[&str]| {
        let mut args = vec!["run", ".", "--out", "out", "--quiet", "--shard", k];
        args.extend(extra);
        let run = bumpyield(d, &args);
        assert_eq!(run.code, 0, "{}", run.stderr);
    };
    shard("0/2", &["--seed", "1"]);
    shard("1/2", &["--seed", "2", "--crossings", "parquet"]);
    let merge = bumpyield(d, &["merge", "out"]);
    let stderr = refused(&merge);
    assert!(
        stderr.contains(
            "shards/1-of-2 has `seed` = 2 (not 1), `settings.crossings` = \"parquet\" (not \"csv\")"
        ),
        "{stderr}"
    );
    std::fs::remove_dir_all(d.join("out/shards/1-of-2")).expect("remove");
    shard("1/3", &["--seed", "1"]);
    let merge = bumpyield(d, &["merge", "out"]);
    let stderr = refused(&merge);
    assert!(
        stderr.contains("shards/1-of-3 has `shards` = 3 (not 2)"),
        "{stderr}"
    );
}

#[test]
fn progress_never_claims_a_finish_on_interrupt() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    // 40 replications of a busy weekday lane: minutes of work.
    write(d, "scenario.toml", &small(3000, 40));
    let mut child = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out", "--threads", "2"])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    // Interrupted once the batch has said how far it got.
    let mut lines = BufReader::new(child.stderr.take().expect("stderr")).lines();
    let mut stderr = String::new();
    for line in lines.by_ref() {
        let line = line.expect("line");
        stderr.push_str(&line);
        stderr.push('\n');
        if line.starts_with("batch: ") {
            break;
        }
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    for line in lines {
        stderr.push_str(&line.expect("line"));
        stderr.push('\n');
    }
    let code = child.wait().expect("waits").code();
    assert_eq!(code, Some(130), "{stderr}");
    // 40 replications of the year's three day types (no holidays).
    assert!(!stderr.contains("120/120"), "{stderr}");
    let stopped = stderr
        .lines()
        .find(|l| l.starts_with("batch: stopped at "))
        .unwrap_or_else(|| panic!("where the batch stopped: {stderr}"));
    assert!(stopped.contains("/120 site-days"), "{stopped}");
}

#[test]
fn plurals_are_spelled_out() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", &small(20, 2));
    let run = bumpyield(d, &["run", ".", "--out", "out", "--report", "--quiet"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let page = std::fs::read_to_string(d.join("out/report.html")).expect("report");
    assert!(page.contains("2 replications per day type"), "report.html");
    assert!(!page.contains("(s)"), "report.html");
    // One warning under --strict (traffic for holidays, and the calendar has none).
    let text = small(20, 1).replace("[\"weekday\"]", "[\"weekday\", \"holiday\"]");
    write(d, "scenario.toml", &text);
    let run = bumpyield(d, &["run", ".", "--out", "out", "--strict", "--quiet"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr.contains("--strict: 1 warning, the first"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_sumo_site_lists_its_sumo_lanes_among_the_defaults() {
    let scenario =
        Scenario::load(&here().join("scenarios/campus-lot-sumo"), None).expect("scenario");
    let lanes: Vec<&String> = scenario
        .defaults
        .iter()
        .filter(|d| d.starts_with("site[0].lanes"))
        .collect();
    assert_eq!(
        lanes,
        ["site[0].lanes = SUMO lane \"entry.98_0\", forward (from site[0].sumo)"],
        "{:?}",
        scenario.defaults
    );
}

/// campus-lot-sumo with no [[site]] and a [scan] of the entry road.
fn scan_only(dir: &Path) {
    campus_lot_sumo(dir, &|name, text| match name {
        "scenario.toml" => {
            let sites = text.find("[[site]]").expect("sites");
            format!("{}[scan]\nedges = [\"entry.98\"]\n", &text[..sites])
        }
        _ => text,
    });
}

#[test]
fn only_scan_takes_a_scenario_without_sites() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    scan_only(d);
    for args in [
        vec!["run", "."],
        vec!["compare", "."],
        vec!["optimize", ".", "--site", "a", "--vary", "r_o=10..50"],
        vec!["slurm", ".", "--tasks", "2", "--out", "out"],
    ] {
        let run = bumpyield(d, &args);
        assert!(
            refused(&run).contains(
                "key `site`: expected at least one [[site]] (only `bumpyield scan` takes a scenario without one)"
            ),
            "{args:?}: {}",
            run.stderr
        );
    }
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn scan_does_not_demand_a_site_it_ignores() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    scan_only(d);
    let run = bumpyield(d, &["scan", ".", "--out", "out", "--quiet"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("1 candidate lane"), "{}", run.stdout);
    let summary = std::fs::read_to_string(d.join("out/summary.json")).expect("summary");
    assert!(
        summary.contains("the candidates' design = \\\"thesis\\\", tyre = \\\"disc\\\""),
        "{summary}"
    );
}
