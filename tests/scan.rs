//! `bumpyield scan`: every lane of a SUMO network a candidate site, all on the same SUMO runs.
//! The tests that run SUMO are ignored under plain `cargo test`; `cargo xtask test` installs
//! SUMO and runs them, and they fail where SUMO is missing.

mod common;

use common::{bumpyield, here, pasubio_copy, records};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Fails the test unless SUMO_HOME has a SUMO.
fn need_sumo() -> PathBuf {
    let home = std::env::var_os("SUMO_HOME").map(PathBuf::from);
    let sumo = home.map(|h| h.join("bin/sumo"));
    assert!(
        sumo.as_ref().is_some_and(|s| s.is_file()),
        "this test needs SUMO: run `cargo xtask test` (it installs SUMO), or pip install \
         eclipse-sumo==1.28.0 and set SUMO_HOME"
    );
    sumo.unwrap_or_default()
}

/// The columns of scan.csv, as the issue lists them.
const COLUMNS: &str = "rank,edge,lane,pos_m,x,y,lon,lat,vehicles_per_year,kwh_per_year,kwh_p50,kwh_p90,kwh_per_1000_vehicles,share_over_comfort,mean_speed_mps";

/// A copy of the shipped street-grid in `dir/name`, its scenario.toml edited by `edit`.
fn grid_copy(dir: &Path, name: &str, edit: &dyn Fn(String) -> String) -> PathBuf {
    let shipped = here().join("scenarios/street-grid");
    let folder = dir.join(name);
    std::fs::create_dir_all(&folder).expect("folder");
    for f in ["grid.net.xml", "weekday.rou.xml", "weekend.rou.xml"] {
        std::fs::copy(shipped.join(f), folder.join(f)).expect("copy");
    }
    let text = std::fs::read_to_string(shipped.join("scenario.toml")).expect("scenario");
    std::fs::write(folder.join("scenario.toml"), edit(text)).expect("write");
    folder
}

/// The shipped scenario without its bumps (a scan writes none in).
fn without_bumps(text: String) -> String {
    let bumps = "bumps = { length_m = 4.0, speed = \"8mph\" }\n";
    assert!(text.contains(bumps), "the shipped street-grid has bumps");
    text.replace(bumps, "")
}

/// The lanes of a SUMO network passenger cars may drive, junction-internal ones left out,
/// read line by line (independently of bumpyield's reader).
fn passenger_lanes(net: &Path) -> BTreeSet<String> {
    let text = std::fs::read_to_string(net).expect("network");
    let attr = |line: &str, name: &str| {
        let start = line.find(&format!(" {name}=\""))? + name.len() + 3;
        line[start..].split('"').next().map(str::to_string)
    };
    let mut internal = false;
    let mut lanes = BTreeSet::new();
    for line in text.lines().map(str::trim_start) {
        if line.starts_with("<edge ") {
            internal = attr(line, "function").is_some_and(|f| f == "internal");
        } else if line.starts_with("<lane ") && !internal {
            let has = |list: String| list.split(' ').any(|c| c == "passenger" || c == "all");
            let allowed = match (attr(line, "allow"), attr(line, "disallow")) {
                (Some(a), _) => has(a),
                (None, Some(d)) => !has(d),
                (None, None) => true,
            };
            if allowed {
                lanes.insert(attr(line, "id").expect("lane id"));
            }
        }
    }
    lanes
}

fn scan(folder: &Path, out: &str, extra: &[&str]) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut args = vec!["scan", ".", "--out", out, "--quiet"];
    args.extend_from_slice(extra);
    let r = bumpyield(folder, &args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let text = std::fs::read_to_string(folder.join(out).join("scan.csv")).expect("scan.csv");
    assert_eq!(text.lines().next(), Some(COLUMNS));
    records(&text)
        .into_iter()
        .map(|row| (row["lane"].clone(), row))
        .collect()
}

fn f(row: &BTreeMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key}: {}", row[key]))
}

/// An additional file with SUMO's own instant loop at every candidate's lane and position,
/// writing to instant.xml.
fn loops_at(rows: &BTreeMap<String, BTreeMap<String, String>>) -> String {
    let mut loops = String::from("<additional>\n");
    for (lane, row) in rows {
        loops.push_str(&format!(
            "<instantInductionLoop id=\"{lane}\" lane=\"{lane}\" pos=\"{}\" file=\"instant.xml\"/>\n",
            row["pos_m"]
        ));
    }
    loops.push_str("</additional>\n");
    loops
}

/// The vehicles entering each loop of SUMO's instant-loop output `file`, by loop id (every
/// candidate's, zero included).
fn enters(file: &Path, rows: &BTreeMap<String, BTreeMap<String, String>>) -> BTreeMap<String, f64> {
    let instant = std::fs::read_to_string(file).expect("instant output");
    let mut counts: BTreeMap<String, f64> = rows.keys().map(|l| (l.clone(), 0.0)).collect();
    for line in instant.lines().filter(|l| l.contains("state=\"enter\"")) {
        let start = line.find(" id=\"").expect("id") + 5;
        let id = line[start..].split('"').next().expect("id");
        *counts.get_mut(id).expect("a candidate's loop") += 1.0;
    }
    counts
}

/// Each candidate's vehicles per weekday, from its vehicles per year and the scan's weekdays
/// (the only day type with SUMO traffic).
fn per_weekday(
    folder: &Path,
    out: &str,
    rows: &BTreeMap<String, BTreeMap<String, String>>,
) -> BTreeMap<String, f64> {
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(folder.join(out).join("summary.json")).expect("summary"),
    )
    .expect("json");
    let runs = summary["sumo_runs"].as_array().expect("runs");
    assert!(runs.iter().all(|r| r["day_type"] == "weekday"), "{runs:?}");
    let weekdays = summary["day_types"]["weekday"]["weighted_days"]
        .as_f64()
        .expect("weighted days");
    rows.iter()
        .map(|(lane, row)| (lane.clone(), f(row, "vehicles_per_year") / weekdays))
        .collect()
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn street_grid_scan_ranks_every_passenger_lane_the_same_for_any_thread_count() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let grid = here().join("scenarios/street-grid");
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("t{threads}"));
        let r = bumpyield(
            dir.path(),
            &[
                "scan",
                &grid.to_string_lossy(),
                "--out",
                &out.to_string_lossy(),
                "--threads",
                threads,
                "--report",
                "--quiet",
            ],
        );
        assert_eq!(r.code, 0, "{}", r.stderr);
        assert!(r.stdout.contains("48 candidate lanes"), "{}", r.stdout);
        outs.push(out);
    }
    let text = std::fs::read_to_string(outs[0].join("scan.csv")).expect("scan.csv");
    assert_eq!(text.lines().next(), Some(COLUMNS));
    let rows = records(&text);
    let lanes: BTreeSet<String> = rows.iter().map(|r| r["lane"].clone()).collect();
    let expected = passenger_lanes(&grid.join("grid.net.xml"));
    assert_eq!(expected.len(), 48, "4 x 4 junctions, 24 two-way streets");
    assert_eq!(lanes, expected, "every passenger lane, once");
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(f(row, "rank"), (i + 1) as f64);
        assert!(
            row["lon"].is_empty() && row["lat"].is_empty(),
            "no projection"
        );
        assert!(row["kwh_p50"].is_empty(), "one replication: no P50");
        assert!(f(row, "kwh_per_year") > 0.0, "{row:?}");
    }
    assert!(
        rows.windows(2)
            .all(|w| f(&w[0], "kwh_per_year") >= f(&w[1], "kwh_per_year")),
        "best first"
    );
    let geojson: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(outs[0].join("scan.geojson")).expect("scan.geojson"),
    )
    .expect("GeoJSON parses");
    assert_eq!(geojson["type"], "FeatureCollection");
    let features = geojson["features"].as_array().expect("features");
    assert_eq!(features.len(), rows.len());
    for (feature, row) in features.iter().zip(&rows) {
        assert_eq!(feature["geometry"]["type"], "LineString");
        assert!(
            feature["geometry"]["coordinates"]
                .as_array()
                .expect("points")
                .len()
                >= 2
        );
        assert_eq!(feature["properties"]["lane"], row["lane"].as_str());
    }
    assert!(
        geojson["properties"]["coordinates"]
            .as_str()
            .is_some_and(|c| c.contains("network coordinates")),
        "{}",
        geojson["properties"]
    );
    let report = std::fs::read_to_string(outs[0].join("report.html")).expect("report.html");
    assert!(report.contains("<svg id=\"map\""));
    assert!(report.contains("<svg id=\"site-ranking\""));
    assert!(!report.contains("NaN"));
    // The map: well-formed SVG, every lane drawn grey and again in colour as a candidate, the
    // best 20 (the default `top`) marked and labelled by rank.
    let start = report.find("<svg id=\"map\"").expect("map");
    let map = &report[start..start + report[start..].find("</svg>").expect("end") + 6];
    let mut reader = quick_xml::Reader::from_str(map);
    loop {
        match reader.read_event().expect("well-formed SVG") {
            quick_xml::events::Event::Eof => break,
            _ => continue,
        }
    }
    assert_eq!(map.matches("<polyline").count(), 2 * 48);
    assert_eq!(map.matches("<circle").count(), 20);
    assert!(
        map.contains(&format!(">1. {}<", rows[0]["lane"])),
        "the best is labelled"
    );
    for name in ["scan.csv", "scan.geojson", "report.html"] {
        let read = |out: &PathBuf| std::fs::read(out.join(name)).expect(name);
        assert!(
            read(&outs[0]) == read(&outs[1]),
            "{name} differs by thread count"
        );
    }
    let summary = |out: &PathBuf| {
        let mut s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
        )
        .expect("json");
        s.as_object_mut().expect("object").remove("timing");
        s
    };
    assert_eq!(summary(&outs[0]), summary(&outs[1]), "all but `timing`");
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn per_candidate_vehicle_counts_are_sumos_own_instant_loop_counts() {
    let sumo = need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    // One day type (weekday) keeps the count per day readable from vehicles_per_year.
    let folder = grid_copy(dir.path(), "grid", &|text| {
        without_bumps(text).replace(
            "saturday = \"weekend.rou.xml\"\nsunday = \"weekend.rou.xml\"\nholiday = \"weekend.rou.xml\"\n",
            "",
        )
    });
    let rows = scan(&folder, "out", &[]);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(folder.join("out/summary.json")).expect("summary"),
    )
    .expect("json");
    let runs = summary["sumo_runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["bumps"], false, "no bumps written in for a scan");

    // A plain SUMO run with the scan's network, routes, seed and options, and SUMO's own
    // instant loops at the candidates' lanes and positions.
    std::fs::write(folder.join("loops.add.xml"), loops_at(&rows)).expect("write");
    let options: Vec<String> = runs[0]["options"]
        .as_array()
        .expect("options")
        .iter()
        .map(|o| o.as_str().expect("option").to_string())
        .collect();
    let status = std::process::Command::new(&sumo)
        .args([
            "-n",
            "grid.net.xml",
            "-r",
            "weekday.rou.xml",
            "-a",
            "loops.add.xml",
        ])
        .args(&options)
        .args(["--no-step-log", "--no-warnings"])
        .current_dir(&folder)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .expect("sumo runs");
    assert!(status.success());
    let theirs = enters(&folder.join("instant.xml"), &rows);
    let mine = per_weekday(&folder, "out", &rows);
    assert!(theirs.values().sum::<f64>() > 5000.0, "{theirs:?}");
    assert_eq!(mine, theirs, "vehicles per weekday, lane by lane");
}

/// The shipped street-grid's four placements (`edge = …, pos = 75.0`: every lane of the edge
/// 75 m from its start; each of these edges has one lane, `EDGE_0`) are candidates of a scan
/// with `pos_m = 75`: every lane of the grid is 135.6 m long, so every lane gets its loop at
/// 75 m, the four sites' lanes among them, at the sites' own positions. With the bumps taken
/// out of a copy of the scenario (a scan writes none in), `run` and `scan` run SUMO on the
/// same network with the same seed; the scan's 44 other loops do not change the traffic, so
/// each site's yearly kWh in `run` is its lane's in the scan: to the last digit with every
/// crossing from the ODE (`--exact`), within 1e-5 with crossing tables (the scan's 48 lanes
/// pay for tables that the run's four do not).
#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn the_shipped_placements_have_the_yearly_kwh_run_gives_them() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = grid_copy(dir.path(), "grid", &|text| {
        without_bumps(text) + "\n[scan]\npos_m = 75.0\n"
    });
    let exact = scan(&folder, "scan-exact", &["--exact"]);
    let tables = scan(&folder, "scan", &[]);
    assert_eq!(exact.len(), 48, "every lane, each at 75 m");
    let yearly_of = |out: &str, extra: &[&str]| {
        let mut args = vec!["run", ".", "--out", out, "--quiet"];
        args.extend_from_slice(extra);
        let r = bumpyield(&folder, &args);
        assert_eq!(r.code, 0, "{}", r.stderr);
        records(&std::fs::read_to_string(folder.join(out).join("sites_yearly.csv")).expect("sites"))
    };
    let run_exact = yearly_of("run-exact", &["--exact"]);
    let run_tables = yearly_of("run", &[]);
    let sites = [
        ("inner-east", "B1C1_0"),
        ("inner-west", "C2B2_0"),
        ("border-west", "A1A2_0"),
        ("border-south", "B0C0_0"),
    ];
    for (site, lane) in sites {
        let run = run_exact.iter().find(|y| y["site"] == site).expect(site);
        assert_eq!(run["lanes"], "1", "{site}");
        let candidate = &exact[lane];
        assert_eq!(f(candidate, "pos_m"), 75.0);
        assert_eq!(run["yearly_kwh_mean"], candidate["kwh_per_year"], "{site}");
        assert_eq!(
            run["vehicles_per_year"], candidate["vehicles_per_year"],
            "{site}"
        );
        let run = run_tables.iter().find(|y| y["site"] == site).expect(site);
        let (a, b) = (f(run, "yearly_kwh_mean"), f(&tables[lane], "kwh_per_year"));
        assert!(
            (a - b).abs() <= 1e-5 * b,
            "{site}: {a} vs {b} kWh with tables"
        );
        assert!(f(candidate, "kwh_per_year") > 1.0, "{candidate:?}");
    }
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn pasubio_scanned_in_wgs84_with_sumos_own_counts() {
    let sumo = need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    let started = std::time::Instant::now();
    let rows = scan(&folder, "out", &["--report"]);
    let took = started.elapsed().as_secs_f64();
    let expected = passenger_lanes(&folder.join("sumo/pasubio_buslanes.net.xml"));
    let lanes: BTreeSet<String> = rows.keys().cloned().collect();
    assert_eq!(lanes, expected, "every passenger lane ({took:.0} s)");
    // The published demand is a morning hour: many lanes see vehicles, some none.
    let busy = rows
        .values()
        .filter(|r| f(r, "vehicles_per_year") > 0.0)
        .count();
    assert!(busy > rows.len() / 2, "{busy} of {}", rows.len());
    for row in rows.values() {
        // Via Pasubio, Bologna: about 11.3 E, 44.5 N.
        let (lon, lat) = (f(row, "lon"), f(row, "lat"));
        assert!(
            (11.2..11.4).contains(&lon) && (44.4..44.6).contains(&lat),
            "{row:?}"
        );
    }
    let geojson: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(folder.join("out/scan.geojson")).expect("scan.geojson"),
    )
    .expect("GeoJSON parses");
    assert_eq!(
        geojson["features"].as_array().expect("features").len(),
        rows.len()
    );
    let first = &geojson["features"][0]["geometry"]["coordinates"][0];
    assert!(
        (11.2..11.4).contains(&first[0].as_f64().expect("lon")),
        "{first}"
    );
    let report = std::fs::read_to_string(folder.join("out/report.html")).expect("report");
    assert!(report.contains("<svg id=\"map\"") && !report.contains("NaN"));

    // SUMO's own instant loops at every candidate, on the configuration as published with
    // the scenario's seed: the same vehicles per lane, lane changes on the loops included.
    let sumo_dir = folder.join("sumo");
    std::fs::write(sumo_dir.join("loops.add.xml"), loops_at(&rows)).expect("write");
    let config = std::fs::read_to_string(sumo_dir.join("run.sumocfg")).expect("config");
    let additional = config
        .split("additional-files value=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .expect("the config's additional files")
        .to_string();
    let status = std::process::Command::new(&sumo)
        .args(["-c", "run.sumocfg", "--seed", "42", "--no-warnings"])
        .args(["-a", &format!("{additional},loops.add.xml")])
        .current_dir(&sumo_dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .expect("sumo runs");
    assert!(status.success());
    let theirs = enters(&sumo_dir.join("instant.xml"), &rows);
    assert!(theirs.values().sum::<f64>() > 10_000.0, "{theirs:?}");
    assert_eq!(
        per_weekday(&folder, "out", &rows),
        theirs,
        "vehicles per lane"
    );
}

/// Bad `[scan]` input is refused before SUMO runs (exit 2), naming the key.
#[test]
fn bad_scan_input_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cases: &[(&str, &str)] = &[
        ("unknown key", "[scan]\nallowed = \"bus\"\n"),
        (
            "bad speed unit",
            "[scan]\nspeed_limit = { min = \"30 knots\" }\n",
        ),
        (
            "no lane left",
            "[scan]\nspeed_limit = { min = \"90kmh\" }\nmin_length_m = 100\n",
        ),
        ("unknown edge", "[scan]\nedges = [\"Z9Z8\"]\n"),
        ("unknown vclass", "[scan]\nallow = \"pasenger\"\n"),
    ];
    let mut report = String::new();
    for (name, table) in cases {
        let folder = grid_copy(dir.path(), &name.replace(' ', "-"), &|text| {
            text + "\n" + table
        });
        let r = bumpyield(&folder, &["scan", ".", "--out", "out"]);
        assert_eq!(r.code, 2, "{name}: {}", r.stderr);
        assert!(!folder.join("out").exists(), "{name}: no output set");
        report.push_str(&format!("## {name}\n{}", r.stderr));
    }
    // Without [sumo]: the synthetic campus lot, with and without a [scan] table.
    let lot = dir.path().join("lot");
    std::fs::create_dir_all(&lot).expect("folder");
    let text = std::fs::read_to_string(here().join("scenarios/campus-lot/scenario.toml"))
        .expect("campus-lot");
    std::fs::write(lot.join("scenario.toml"), &text).expect("write");
    for (name, file) in [
        ("no sumo", "scenario.toml"),
        ("scan without sumo", "scan.toml"),
    ] {
        if file == "scan.toml" {
            std::fs::write(lot.join(file), format!("{text}\n[scan]\ntop = 5\n")).expect("write");
        }
        let r = bumpyield(&lot, &["scan", file, "--out", "out"]);
        assert_eq!(r.code, 2, "{name}: {}", r.stderr);
        report.push_str(&format!("## {name}\n{}", r.stderr));
    }
    insta::assert_snapshot!(report);
}
