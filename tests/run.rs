//! `bumpyield run` and `compare` on the shipped scenario and on broken ones.

mod common;

use common::{bumpyield, here, records};
use std::collections::BTreeMap;
use std::path::Path;

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn f(row: &BTreeMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?}", row[key]))
}

fn without_timing(summary: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(summary).expect("summary.json");
    v.as_object_mut().expect("object").remove("timing");
    v
}

#[test]
fn campus_lot_year_is_identical_for_any_thread_count_and_adds_up() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let scenario = here().join("scenarios/campus-lot");
    let scenario = scenario.to_string_lossy();
    for (out, threads) in [(&a, "1"), (&b, "2")] {
        let run = bumpyield(
            here(),
            &[
                "run",
                &scenario,
                "--out",
                &out.to_string_lossy(),
                "--threads",
                threads,
            ],
        );
        assert_eq!(run.code, 0, "{}", run.stderr);
        assert!(run.stdout.contains("kWh/year"), "{}", run.stdout);
    }
    for name in ["crossings.csv", "site_days.csv", "sites_yearly.csv"] {
        assert!(
            read(&a, name) == read(&b, name),
            "{name} differs between 1 and 2 threads"
        );
    }
    assert_eq!(
        without_timing(&read(&a, "summary.json")),
        without_timing(&read(&b, "summary.json"))
    );

    let crossings = records(&read(&a, "crossings.csv"));
    assert!(crossings.len() > 3_000, "{}", crossings.len());
    for c in &crossings {
        let (energy, work) = (f(c, "energy_load_j"), f(c, "tyre_work_j"));
        assert!(energy >= -1e-6 && energy <= work + 1e-6, "{c:?}");
        assert!(
            f(c, "speed_mps") >= 4.5 * 0.44704 - 1e-9 && f(c, "speed_mps") <= 11.0 * 0.44704 + 1e-9
        );
        assert!(f(c, "max_stroke_m") <= 0.0508 + 1e-12);
        // ISO 2631-1 at the driver's seat: every crossing over the bump shakes it.
        for key in ["wk_peak_ms2", "mtvv_ms2", "vdv_ms175"] {
            let x = f(c, key);
            assert!(x.is_finite() && (x > 0.0 || work == 0.0), "{key}: {c:?}");
        }
    }

    // The year is the sum of its days: Σ over day types of weighted days × mean daily energy.
    let summary: serde_json::Value =
        serde_json::from_str(&read(&a, "summary.json")).expect("summary");
    let days = records(&read(&a, "site_days.csv"));
    let yearly = records(&read(&a, "sites_yearly.csv"));
    for site in &yearly {
        let mut total = 0.0;
        for (day_type, w) in summary["day_types"].as_object().expect("day types") {
            let daily: Vec<f64> = days
                .iter()
                .filter(|d| {
                    d["site"] == site["site"] && &d["day_type"] == day_type && d["vehicle"] == "all"
                })
                .map(|d| f(d, "energy_load_kwh"))
                .collect();
            assert_eq!(daily.len(), 5, "one row per replication");
            total += w["weighted_days"].as_f64().expect("weight") * daily.iter().sum::<f64>() / 5.0;
        }
        let mean = f(site, "yearly_kwh_mean");
        assert!((total - mean).abs() < 1e-9 * mean, "{total} vs {mean}");
        // P90 (exceeded in 90 % of replications) ≤ P50; both near the mean.
        let (p50, p90) = (f(site, "yearly_kwh_p50"), f(site, "yearly_kwh_p90"));
        assert!(p90 <= p50 && (p50 - mean).abs() < 0.1 * mean);
        // The thesis' site at 5-10 mph: about 0.17 kWh per 1000 vehicles (≈ 600 J each).
        let per_1000 = f(site, "kwh_per_1000_vehicles");
        assert!((0.1..0.3).contains(&per_1000), "{per_1000}");
    }
    let names: Vec<String> = std::fs::read_dir(&a)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

#[test]
fn compare_ranks_the_mmr_above_direct_drive_on_the_same_traffic() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = here().join("scenarios/campus-lot");
    let run = bumpyield(
        dir.path(),
        &[
            "compare",
            &scenario.to_string_lossy(),
            "--by",
            "design",
            "--out",
            "o",
            "--threads",
            "2",
            "--report",
            "--json",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let ranking = records(&read(&dir.path().join("o"), "compare-designs.csv"));
    // --json: the same ranking on standard output, with P50 and P90; --report: its page.
    let json: serde_json::Value = serde_json::from_str(&run.stdout).expect("one JSON object");
    assert_eq!(json["schema_version"], 1);
    assert_eq!(json["by"], "design");
    let listed = json["ranking"].as_array().expect("ranking");
    assert_eq!(listed.len(), ranking.len());
    for (row, csv_row) in listed.iter().zip(&ranking) {
        assert_eq!(row["design"].as_str(), Some(csv_row["design"].as_str()));
        assert_eq!(
            row["yearly_kwh_mean"].as_f64(),
            Some(f(csv_row, "yearly_kwh_mean"))
        );
        assert!(row["yearly_kwh_p90"].as_f64() <= row["yearly_kwh_p50"].as_f64());
    }
    let page = read(&dir.path().join("o"), "compare-designs.html");
    assert!(
        page.contains("<svg id=\"design-ranking\""),
        "the ranking's chart"
    );
    assert_eq!(
        page.matches("<title>P90").count(),
        3,
        "a whisker per design"
    );
    assert!(!dir.path().join("o/compare-sites.csv").exists());
    let rank = |name: &str| {
        ranking
            .iter()
            .position(|r| r["design"] == name)
            .expect("ranked")
    };
    assert!(rank("thesis") < rank("direct-drive"));
    // The same traffic for every candidate.
    let vehicles: Vec<f64> = ranking.iter().map(|r| f(r, "vehicles_per_year")).collect();
    assert!(vehicles.windows(2).all(|w| w[0] == w[1]), "{vehicles:?}");
}

#[test]
fn crossings_beyond_the_validated_speeds_get_one_warning_with_their_count() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let fast = GOOD.replace(
        r#"speed = { mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }"#,
        r#"speed = { mean = "24mph", sd = "1mph", min = "22mph", max = "26mph" }"#,
    );
    std::fs::write(d.join("scenario.toml"), fast).expect("write");
    let run = bumpyield(d, &["run", ".", "--out", "out", "--quiet"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let summary: serde_json::Value =
        serde_json::from_str(&read(&d.join("out"), "summary.json")).expect("json");
    assert_eq!(summary["schema_version"], 1);
    let warnings: Vec<&str> = summary["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.contains("validated"))
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    // Every crossing is from 22 to 26 mph: all of them are counted.
    let every = summary["totals"]["crossings_simulated"]
        .as_u64()
        .expect("count");
    assert!(every > 1);
    assert!(
        warnings[0].starts_with(&format!(
            "{every} simulated crossings faster than 20 mph (the fastest 2"
        )),
        "{}",
        warnings[0]
    );
    assert_eq!(run.stderr.matches("validated").count(), 1, "{}", run.stderr);
    // Within the thesis' range: no such warning.
    std::fs::write(d.join("scenario.toml"), GOOD).expect("write");
    let run = bumpyield(d, &["run", ".", "--out", "out", "--quiet"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(!run.stderr.contains("validated"), "{}", run.stderr);
}

const GOOD: &str = r#"
[scenario]
name = "t"
[calendar]
year = 2027
[[site]]
id = "a"
[[traffic]]
site = "a"
day_types = ["weekday"]
vehicles_per_day = 10
mix = { class-c = 1.0 }
speed = { mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }
"#;

#[test]
fn the_comfort_share_counts_crossings_over_the_chosen_metric() {
    let dir = tempfile::tempdir().expect("temp dir");
    let vdv = GOOD.replacen(
        "name = \"t\"",
        "name = \"t\"\ncomfort = { metric = \"vdv\", threshold = 1.7 }",
        1,
    );
    for (folder, text) in [("vdv", vdv.as_str()), ("default", GOOD)] {
        std::fs::create_dir_all(dir.path().join(folder)).expect("folder");
        std::fs::write(dir.path().join(folder).join("scenario.toml"), text).expect("write");
        let out = format!("{folder}-out");
        let run = bumpyield(dir.path(), &["run", folder, "--out", &out]);
        assert_eq!(run.code, 0, "{}", run.stderr);
    }
    // Only weekdays have traffic: the site's share is the share of its crossings.
    let out = dir.path().join("vdv-out");
    let crossings = records(&read(&out, "crossings.csv"));
    let over = crossings.iter().filter(|c| f(c, "vdv_ms175") > 1.7).count();
    assert!(
        over > 0 && over < crossings.len(),
        "{over} of {}",
        crossings.len()
    );
    let share = f(
        &records(&read(&out, "sites_yearly.csv"))[0],
        "share_over_comfort",
    );
    let expected = over as f64 / crossings.len() as f64;
    assert!((share - expected).abs() < 1e-12, "{share} vs {expected}");
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out, "summary.json")).expect("summary");
    assert_eq!(summary["comfort"]["metric"], "vdv");
    // Without the key: the peak body acceleration over 0.5 g, recorded as a default.
    let default_out = dir.path().join("default-out");
    let by_peak = crossings
        .iter()
        .filter(|c| f(c, "peak_body_accel_g") > 0.5)
        .count();
    assert_ne!(
        by_peak, over,
        "the two metrics should judge these crossings apart"
    );
    let share = f(
        &records(&read(&default_out, "sites_yearly.csv"))[0],
        "share_over_comfort",
    );
    assert!((share - by_peak as f64 / crossings.len() as f64).abs() < 1e-12);
    let summary: serde_json::Value =
        serde_json::from_str(&read(&default_out, "summary.json")).expect("summary");
    let defaults = summary["defaults_applied"].to_string();
    assert!(
        defaults.contains(r#"scenario.comfort = { metric = \"peak_g\", threshold = 0.5 }"#),
        "{defaults}"
    );
}

#[test]
fn bad_scenarios_are_refused_naming_the_file_and_key() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cases: &[(&str, &str, &str)] = &[
        (
            "unknown top-level key",
            "[scenario]",
            "[colour]\nx = 1\n[scenario]",
        ),
        (
            "unknown site key",
            "id = \"a\"",
            "id = \"a\"\nlanes_count = 2",
        ),
        (
            "shares not summing to 1",
            "class-c = 1.0",
            "class-c = 0.6, pickup = 0.3",
        ),
        ("unknown vehicle", "class-c = 1.0", "class-q = 1.0"),
        ("bad speed unit", "\"7mph\"", "\"7 knots\""),
        ("min above mean", "min = \"5mph\"", "min = \"8mph\""),
        ("unknown day type", "[\"weekday\"]", "[\"wekday\"]"),
        ("unknown site", "site = \"a\"", "site = \"b\""),
        (
            "unknown profile",
            "vehicles_per_day = 10",
            "vehicles_per_day = 10\nprofile = \"rush\"",
        ),
        (
            "hourly of wrong length",
            "vehicles_per_day = 10",
            "hourly = [1, 2, 3]",
        ),
        (
            "bad holiday",
            "year = 2027",
            "year = 2027\nholidays = [\"2027-13-01\"]",
        ),
        (
            "monthly factors count",
            "year = 2027",
            "year = 2027\nmonthly_factors = [1, 1]",
        ),
        (
            "unknown design",
            "id = \"a\"",
            "id = \"a\"\ndesign = \"golden\"",
        ),
        (
            "missing design file",
            "[[site]]",
            "[designs.x]\nfile = \"nope.toml\"\n[[site]]",
        ),
        ("invalid toml", "year = 2027", "year = = 2027"),
        (
            "unknown comfort metric",
            "name = \"t\"",
            "name = \"t\"\ncomfort = { metric = \"rms\", threshold = 1 }",
        ),
        (
            "comfort without threshold",
            "name = \"t\"",
            "name = \"t\"\ncomfort = { metric = \"vdv\" }",
        ),
        (
            "comfort threshold out of range",
            "name = \"t\"",
            "name = \"t\"\ncomfort = { metric = \"mtvv\", threshold = -0.8 }",
        ),
        (
            "comfort given twice",
            "name = \"t\"",
            "name = \"t\"\ncomfort = { metric = \"peak_g\", threshold = 0.4 }\ncomfort_threshold_g = 0.4",
        ),
        (
            "comfort threshold g out of range",
            "name = \"t\"",
            "name = \"t\"\ncomfort_threshold_g = 0",
        ),
        (
            "driver far from the vehicle",
            "[[site]]",
            "[vehicles.van]\nbase = \"class-c\"\ndriver_x = 45.0\n[[site]]",
        ),
        (
            "driver of a quarter car",
            "[[site]]",
            "[vehicles.q]\nbase = \"thesis-quarter\"\ndriver_x = 0.5\n[[site]]",
        ),
        ("no day types", "[\"weekday\"]", "[]"),
        (
            "a date of no day type",
            "year = 2027",
            "year = 2027\ndates = { \"2027-05-21\" = \" \" }",
        ),
        (
            "a year without traffic",
            "year = 2027",
            "year = 2027\nmonthly_factors = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]",
        ),
        (
            "a library vehicle replaced",
            "[[site]]",
            "[vehicles.class-c]\nbase = \"class-c\"\nm_s = 1400.0\n[[site]]",
        ),
        (
            "a library design replaced",
            "[[site]]",
            "[designs.thesis]\nbase = \"thesis\"\nr_o = 60.0\n[[site]]",
        ),
    ];
    let mut report = String::new();
    for (name, from, to) in cases {
        assert!(GOOD.contains(from), "{name}");
        let rel = name.replace(' ', "-");
        let folder = dir.path().join(&rel);
        std::fs::create_dir_all(&folder).expect("folder");
        std::fs::write(folder.join("scenario.toml"), GOOD.replacen(from, to, 1)).expect("write");
        let run = bumpyield(dir.path(), &["run", &rel, "--out", "out"]);
        assert_eq!(run.code, 2, "{name}: {}", run.stderr);
        report.push_str(&format!("## {name}\n{}\n", run.stderr.trim_end()));
    }
    let good = dir.path().join("good");
    std::fs::create_dir_all(&good).expect("folder");
    std::fs::write(good.join("scenario.toml"), GOOD).expect("write");
    let run = bumpyield(dir.path(), &["run", "good", "--out", "out"]);
    assert_eq!(run.code, 0, "the unbroken scenario runs: {}", run.stderr);
    assert!(!dir.path().join("out").join("crossings.csv.tmp").exists());
    insta::assert_snapshot!(report);
}

const RECORDED: &str = r#"
[scenario]
name = "recorded"
rtol = 1e-9
[calendar]
year = 2027
[[site]]
id = "gate"
lanes = [{ id = "in" }, { id = "out", direction = "reverse" }]
[[recorded]]
file = "counts.csv"
day_type = "weekday"
"#;

#[test]
fn recorded_crossings_drive_the_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    std::fs::write(d.join("scenario.toml"), RECORDED).expect("write");
    std::fs::write(
        d.join("counts.csv"),
        "time_s,site,lane,vehicle_id,vehicle,vclass,speed_mps,mass_kg\n\
         28800,gate,in,car1,class-d,,2.2352,\n\
         28900,gate,in,bike1,,bicycle,4.0,\n\
         29000,gate,in,car2,,passenger,2.5,1800\n\
         29000,gate,out,car3,,passenger,2.5,\n",
    )
    .expect("write");
    let run = bumpyield(d, &["run", ".", "--out", "out"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let rows = records(&read(&d.join("out"), "crossings.csv"));
    let weekday: Vec<&BTreeMap<String, String>> =
        rows.iter().filter(|r| r["day_type"] == "weekday").collect();
    assert_eq!(weekday.len(), 4);
    // The first car meets a harvester at rest: exactly a single crossing (docs/model.md §8: 588.21 J).
    let single = bumpyield(
        here(),
        &[
            "crossing",
            "--vehicle",
            "class-d",
            "--speed",
            "5mph",
            "--json",
        ],
    );
    let json: serde_json::Value = serde_json::from_str(&single.stdout).expect("json");
    let expected = json["energy_load_j"].as_f64().expect("energy");
    assert!((f(weekday[0], "energy_load_j") - expected).abs() < 1e-6 * expected);
    // The bicycle is counted, not simulated.
    assert_eq!(weekday[1]["vehicle"], "bicycle");
    assert_eq!(f(weekday[1], "energy_load_j"), 0.0);
    // A heavier passenger car on the lane in, the plain one on the lane out.
    assert!(f(weekday[2], "tyre_work_j") > f(weekday[3], "tyre_work_j"));
    // Every day type without a recording has no traffic.
    assert!(rows.iter().all(|r| r["day_type"] == "weekday"));
}

#[test]
fn bad_recorded_crossings_name_the_file_and_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    std::fs::write(d.join("scenario.toml"), RECORDED).expect("write");
    let header = "time_s,site,lane,vehicle_id,vehicle,vclass,speed_mps\n";
    let cases = [
        ("unknown lane", "10,gate,side,a,class-d,,2.0\n"),
        ("unknown vclass", "10,gate,in,a,,custom1,2.0\n"),
        (
            "speed beyond the model's range",
            "10,gate,in,a,class-d,,50\n",
        ),
        ("negative speed", "10,gate,in,a,class-d,,-1\n"),
        ("time past the day", "86400,gate,in,a,class-d,,2.0\n"),
        ("not a number", "10,gate,in,a,class-d,,fast\n"),
        ("neither vehicle nor vclass", "10,gate,in,a,,,2.0\n"),
        (
            "both vehicle and vclass",
            "10,gate,in,a,class-d,passenger,2.0\n",
        ),
    ];
    let mut report = String::new();
    for (name, row) in cases {
        std::fs::write(
            d.join("counts.csv"),
            format!("{header}10,gate,in,ok,class-c,,2.0\n{row}"),
        )
        .expect("write");
        let run = bumpyield(d, &["run", ".", "--out", "out"]);
        assert_eq!(run.code, 2, "{name}: {}", run.stderr);
        report.push_str(&format!("## {name}\n{}\n", run.stderr.trim_end()));
    }
    insta::assert_snapshot!(report);
}

#[test]
fn a_failing_site_keeps_the_crossings_of_the_others() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    // The second site's harvester has no damping at all: its cover never settles.
    let scenario = GOOD.to_string()
        + r#"
[designs.undamped]
base = "thesis"
f_p = 0.0
k_e = 0.0
k_t = 0.0
mmr = false
[[site]]
id = "b"
design = "undamped"
[[traffic]]
site = "b"
day_types = ["weekday"]
vehicles_per_day = 3
mix = { class-c = 1.0 }
speed = { mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }
"#;
    std::fs::write(d.join("scenario.toml"), scenario).expect("write");
    let run = bumpyield(d, &["run", ".", "--out", "out"]);
    assert_eq!(
        run.code, 1,
        "a site-day failed while others ran: {}",
        run.stderr
    );
    assert!(run.stderr.contains("did not settle"), "{}", run.stderr);
    let partial = d.join("out.partial");
    let crossings = records(&read(&partial, "crossings.csv"));
    assert!(!crossings.is_empty() && crossings.iter().all(|c| c["site"] == "a"));
    assert!(read(&partial, "errors.txt").contains("site `b`"));
    assert!(
        !partial.join("sites_yearly.csv").exists() && !d.join("out").exists(),
        "no yearly figures from a partial year, and nothing in the output folder"
    );
}

/// The default `--balance-tol` follows the scenario's `rtol` over the whole range the key
/// accepts: campus-lot (one replication) at rtol 1e-3 and 1e-4, a small site at 1e-12; a
/// tolerance out of the range is refused naming the key and the range, and a balance that
/// fails names `--balance-tol` and the tolerance used.
#[test]
fn every_rtol_the_key_accepts_runs_with_the_default_balance_tolerance() {
    let dir = tempfile::tempdir().expect("temp dir");
    let campus = std::fs::read_to_string(here().join("scenarios/campus-lot/scenario.toml"))
        .expect("campus-lot")
        .replacen("replications = 5", "replications = 1", 1);
    let with_rtol = |text: &str, from: &str, rtol: &str| {
        assert!(text.contains(from));
        let folder = dir.path().join(format!("rtol-{rtol}"));
        std::fs::create_dir_all(&folder).expect("folder");
        let text = text.replacen(from, &format!("{from}\nrtol = {rtol}"), 1);
        std::fs::write(folder.join("scenario.toml"), text).expect("write");
        folder.to_string_lossy().into_owned()
    };
    let run = |folder: &str, extra: &[&str]| {
        let out = format!("{folder}-out");
        let mut args = vec!["run", folder, "--out", &out, "--quiet"];
        args.extend_from_slice(extra);
        bumpyield(dir.path(), &args)
    };
    for rtol in ["1e-3", "1e-4"] {
        let done = run(&with_rtol(&campus, "seed = 2027", rtol), &[]);
        assert_eq!(done.code, 0, "rtol {rtol}: {}", done.stderr);
    }
    let done = run(&with_rtol(GOOD, "name = \"t\"", "1e-12"), &[]);
    assert_eq!(done.code, 0, "rtol 1e-12: {}", done.stderr);
    for rtol in ["1e-2", "1e-13"] {
        let refused = run(&with_rtol(GOOD, "name = \"t\"", rtol), &[]);
        assert_eq!(refused.code, 2, "rtol {rtol}: {}", refused.stderr);
        assert!(
            refused.stderr.contains("`scenario.rtol`")
                && refused.stderr.contains("from 1e-12 to 1e-3"),
            "{}",
            refused.stderr
        );
    }
    let tight = ["--balance-tol", "1e-12"];
    let failed = run(&with_rtol(GOOD, "name = \"t\"", "1e-6"), &tight);
    assert_eq!(failed.code, 1, "{}", failed.stderr);
    assert!(
        failed.stderr.contains("(--balance-tol 1e-12)"),
        "{}",
        failed.stderr
    );
}

/// GOOD with every crossing faster than the speeds the model is validated for: a warning.
fn too_fast() -> String {
    GOOD.replace(
        r#"speed = { mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }"#,
        r#"speed = { mean = "24mph", sd = "1mph", min = "22mph", max = "26mph" }"#,
    )
}

/// The warnings of a JSON object (summary.json's, compare --json's) that mention `word`.
fn warnings_with(json: &serde_json::Value, word: &str) -> Vec<String> {
    json["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.contains(word))
        .map(String::from)
        .collect()
}

/// `compare` says the warnings `run` says, on standard error, in `--json` and in its report,
/// and fails under `--strict` writing nothing; by design, a warning every design's year has is
/// said once, as `run` says it.
#[test]
fn compare_says_the_warnings_run_says_and_honours_strict() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    std::fs::write(d.join("scenario.toml"), too_fast()).expect("write");
    let run = bumpyield(d, &["run", ".", "--out", "run", "--quiet"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let summary: serde_json::Value =
        serde_json::from_str(&read(&d.join("run"), "summary.json")).expect("json");
    let said = warnings_with(&summary, "validated");
    assert_eq!(said.len(), 1, "{said:?}");
    for by in ["site", "design"] {
        let out = format!("compare-{by}");
        let args = ["compare", ".", "--by", by, "--out", &out, "--quiet"];
        let r = bumpyield(d, &[&args[..], &["--json", "--report"]].concat());
        assert_eq!(r.code, 0, "{by}: {}", r.stderr);
        assert!(
            r.stderr
                .contains(&format!("bumpyield: warning: {}", said[0])),
            "{by}: {}",
            r.stderr
        );
        let json: serde_json::Value = serde_json::from_str(&r.stdout).expect("one JSON object");
        assert_eq!(warnings_with(&json, "validated"), said, "{by}");
        let page = read(&d.join(&out), &format!("compare-{by}s.html"));
        assert!(page.contains("<h2>Warnings</h2>"), "{by}");
        assert!(
            page.contains("beyond the speeds the model is validated for"),
            "{by}"
        );
        let strict = format!("strict-{by}");
        let args = [
            "compare", ".", "--by", by, "--out", &strict, "--quiet", "--strict",
        ];
        let r = bumpyield(d, &args);
        assert_eq!(r.code, 1, "{by}: {}", r.stderr);
        assert!(
            r.stderr.contains("--strict: 1 warning"),
            "{by}: {}",
            r.stderr
        );
        assert!(!d.join(&strict).join(format!("compare-{by}s.csv")).exists());
    }
}

/// `merge` says the warnings `run` says and, with `--strict`, fails as `run --strict` does: the
/// merged set in DIR.partial with the warnings in errors.txt.
#[test]
fn merge_says_the_warnings_run_says_and_honours_strict() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    std::fs::write(d.join("scenario.toml"), too_fast()).expect("write");
    for shard in ["0/2", "1/2"] {
        let r = bumpyield(
            d,
            &["run", ".", "--shard", shard, "--out", "out", "--quiet"],
        );
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    let r = bumpyield(d, &["merge", "out", "--strict"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("--strict: 1 warning"), "{}", r.stderr);
    assert!(read(&d.join("out.partial"), "errors.txt").contains("validated"));
    assert!(!d.join("out/summary.json").exists());
    let r = bumpyield(d, &["merge", "out"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("bumpyield: warning: "), "{}", r.stderr);
    assert!(
        !d.join("out.partial").exists(),
        "a merge that finished removes it"
    );
}
