//! `bumpyield optimize` end to end: the known best load, determinism for any thread count, the
//! terminal table and the error catalogue (snapshots).

mod common;

use common::{bumpyield, here, records};
use std::path::Path;

/// class-d at 7 mph, arrivals 10 minutes apart, on the thesis design with r_o = 20 Ω.
const KNOWN: &str = "tests/fixtures/known-load";

fn optimize(out: &Path, extra: &[&str]) -> common::Run {
    let out = out.to_string_lossy().into_owned();
    let mut args = vec![
        "optimize", KNOWN, "--site", "gate", "--quiet", "--out", &out,
    ];
    args.extend_from_slice(extra);
    bumpyield(here(), &args)
}

fn json(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("optimize.json")).expect("optimize.json");
    serde_json::from_str(&text).expect("JSON")
}

/// The most energy to the load of one class-d crossing at 7 mph over a sweep of the load, and
/// the load that gives it.
fn swept_best_load() -> (f64, f64) {
    let run = bumpyield(
        here(),
        &[
            "sweep",
            "--vehicle",
            "class-d",
            "--speeds",
            "7mph",
            "--param",
            "r_o=100..160:lin61",
            "--rtol",
            "1e-6",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    records(&run.stdout)
        .iter()
        .map(|r| {
            let number = |k: &str| r[k].parse::<f64>().expect("a number");
            (number("r_o"), number("energy_load_j"))
        })
        .fold((f64::NAN, f64::NEG_INFINITY), |best, (r_o, e)| {
            if e > best.1 {
                (r_o, e)
            } else {
                best
            }
        })
}

#[test]
fn the_best_load_is_found_from_20_ohm() {
    let (best_r_o, best_j) = swept_best_load();
    // The sweep's broad optimum, as issue #11 describes it (about 127 Ω).
    assert!((120.0..=140.0).contains(&best_r_o), "{best_r_o} Ω");
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let run = optimize(&out, &["--vary", "r_o=10..500"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    // The folder is an output set: a second search replaces it whole.
    let again = optimize(&out, &["--vary", "r_o=10..500"]);
    assert_eq!(again.code, 0, "{}", again.stderr);
    let j = json(&out);
    assert_eq!(j["method"], "nelder-mead");
    assert_eq!(j["stopped"], "converged");
    assert_eq!(j["start"]["r_o"], 20.0);
    let r_o = j["optimum"]["r_o"].as_f64().expect("r_o");
    assert!((110.0..=150.0).contains(&r_o), "optimum at {r_o} Ω");
    // Per crossing: the year's energy over the year's crossings.
    let per_crossing = |kwh: &serde_json::Value| {
        kwh.as_f64().expect("kWh") * 3.6e6 / j["vehicles_per_year"].as_f64().expect("vehicles")
    };
    let found = per_crossing(&j["objective_value"]);
    assert!(
        found >= best_j * (1.0 - 1e-4),
        "{found} J at {r_o} Ω vs the sweep's {best_j} J at {best_r_o} Ω"
    );
    let start = per_crossing(&j["start_value"]);
    assert!(start < 0.8 * found, "20 Ω is far from the best: {start} J");
    let evaluations = j["evaluations"].as_u64().expect("evaluations");
    let rows = records(&std::fs::read_to_string(out.join("optimize.csv")).expect("csv"));
    assert_eq!(rows.len() as u64, evaluations + 2, "the search and ±10 %");
    assert!(rows.iter().all(|r| r["feasible"] == "true"));
    let sensitivity = &j["sensitivity"][0];
    assert_eq!(sensitivity["key"], "r_o");
    for side in ["minus_10_percent", "plus_10_percent"] {
        let change = sensitivity[side]["change"].as_f64().expect("change");
        // A broad optimum: 10 % either way loses less than 0.3 %, and does not gain.
        assert!((-3e-3..=1e-5).contains(&change), "{side}: {change}");
    }
}

#[test]
fn the_comfort_limit_holds_at_the_optimum() {
    let dir = tempfile::tempdir().expect("temp dir");
    let search = |out: &Path, extra: &[&str]| {
        let out = out.to_string_lossy().into_owned();
        let mut args = vec![
            "optimize",
            "tests/fixtures/known-load-comfort",
            "--site",
            "gate",
            "--vary",
            "i_g=4e-5..1e-3",
            "--quiet",
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        let run = bumpyield(here(), &args);
        assert_eq!(run.code, 0, "{}", run.stderr);
        json(Path::new(&out))
    };
    // By default no less comfortable than the start design: no crossing over 0.36 g.
    let held = search(&dir.path().join("held"), &[]);
    assert_eq!(held["limits"]["max_comfort_share"], 0.0);
    assert_eq!(held["optimum_figures"]["comfort_share"], 0.0);
    let free = search(&dir.path().join("free"), &["--max-comfort-share", "1"]);
    let energy = |j: &serde_json::Value| j["objective_value"].as_f64().expect("kWh");
    // Without the limit the search finds more energy, every crossing over the threshold.
    assert!(energy(&free) > 1.02 * energy(&held), "{free} vs {held}");
    assert_eq!(free["optimum_figures"]["comfort_share"], 1.0);
    let rows =
        records(&std::fs::read_to_string(dir.path().join("held/optimize.csv")).expect("csv"));
    for row in rows {
        let over = row["comfort_share"].parse::<f64>().expect("share") > 0.0;
        assert_eq!(row["feasible"] == "true", !over, "{row:?}");
    }
}

#[test]
fn the_outputs_are_the_same_for_any_thread_count() {
    let dir = tempfile::tempdir().expect("temp dir");
    // Four keys: the particle swarm, with its seeded stream.
    let vary = [
        "--vary",
        "r_o=10..500",
        "--vary",
        "i_g=4e-5..6.4e-4",
        "--vary",
        "k_e=0.08..0.14",
        "--vary",
        "n=30..70",
        "--max-evaluations",
        "45",
        "--max-comfort-share",
        "1",
        "--max-bottoming-share",
        "1",
    ];
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(threads);
        let mut args = vary.to_vec();
        args.extend(["--threads", threads]);
        let run = optimize(&out, &args);
        assert_eq!(run.code, 0, "{}", run.stderr);
        let read = |f: &str| std::fs::read(out.join(f)).expect("output");
        outputs.push((read("optimize.csv"), read("optimize.json")));
    }
    assert_eq!(outputs[0], outputs[1]);
    let j = json(&dir.path().join("1"));
    assert_eq!(j["method"], "particle-swarm");
    assert_eq!(j["stopped"], "max-evaluations");
    assert!(j["evaluations"].as_u64().expect("evaluations") <= 45);
    assert!(j["objective_value"].as_f64() >= j["start_value"].as_f64());
}

#[test]
fn the_terminal_shows_the_optimum_against_the_start_and_the_sensitivity() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let run = optimize(&out, &["--vary", "r_o=10..500", "--vary", "k_e=0.08..0.14"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let shown: Vec<&str> = run
        .stdout
        .lines()
        .filter(|l| !l.starts_with("outputs in "))
        .collect();
    insta::assert_snapshot!(shown.join("\n"));
}

#[test]
fn bad_optimize_input_is_refused_naming_what_was_expected() {
    let cases: &[&[&str]] = &[
        &["--site", "nowhere", "--vary", "r_o=10..500"],
        &["--site", "gate", "--vary", "r_o"],
        &["--site", "gate", "--vary", "r_o=ten..500"],
        &["--site", "gate", "--vary", "r_o=500..10"],
        &["--site", "gate", "--vary", "r_o=-5..500"],
        &["--site", "gate", "--vary", "e=0..2"],
        &["--site", "gate", "--vary", "x_o=1..10"],
        &["--site", "gate", "--vary", "mmr=0..1"],
        &["--site", "gate", "--vary", "s_max=0.01..0.2"],
        &[
            "--site",
            "gate",
            "--vary",
            "r_o=10..500",
            "--vary",
            "r_o=20..30",
        ],
        &[
            "--site",
            "gate",
            "--vary",
            "r_o=10..500",
            "--objective",
            "npv",
        ],
        &[
            "--site",
            "gate",
            "--vary",
            "r_o=10..500",
            "--max-comfort-share",
            "1.5",
        ],
        &[
            "--site",
            "gate",
            "--vary",
            "r_o=10..500",
            "--max-bottoming-share",
            "-0.1",
        ],
        &[
            "--site",
            "gate",
            "--vary",
            "r_o=10..500",
            "--max-evaluations",
            "2",
        ],
        &["--site", "gate"],
    ];
    let mut report = String::new();
    for args in cases {
        let mut all = vec!["optimize", KNOWN, "--out", "/nonexistent/never-written"];
        all.extend_from_slice(args);
        let run = bumpyield(here(), &all);
        assert_eq!(run.code, 2, "{args:?}: {}", run.stderr);
        let first = run.stderr.lines().next().unwrap_or("");
        report.push_str(&format!("{}\n  {first}\n", args.join(" ")));
    }
    insta::assert_snapshot!(report);
}

#[test]
fn the_npv_objective_prices_the_same_best_load() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = dir.path().join("priced");
    std::fs::create_dir(&folder).expect("folder");
    for name in ["crossings.csv", "scenario.toml"] {
        std::fs::copy(here().join(KNOWN).join(name), folder.join(name)).expect("copy");
    }
    let text = std::fs::read_to_string(folder.join("scenario.toml")).expect("scenario");
    let economics = "\n[economics]\nelectricity_price_per_kwh = 0.2\ncapital_cost_per_lane = 10\nmaintenance_per_lane_per_year = 0.5\nlifetime_years = 10\ndiscount_rate = 0.05\n";
    std::fs::write(folder.join("scenario.toml"), format!("{text}{economics}")).expect("write");
    let out = dir.path().join("out");
    let run = bumpyield(
        here(),
        &[
            "optimize",
            &folder.to_string_lossy(),
            "--site",
            "gate",
            "--quiet",
            "--out",
            &out.to_string_lossy(),
            "--vary",
            "r_o=10..500",
            "--objective",
            "npv",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let j = json(&out);
    assert_eq!(j["objective"], "npv");
    // NPV grows with the energy: the same best load as for kWh.
    let r_o = j["optimum"]["r_o"].as_f64().expect("r_o");
    assert!((110.0..=150.0).contains(&r_o), "optimum at {r_o} Ω");
    // And it is the energy priced: kWh × 0.2 × Σ 1.05^-t − (10 + 0.5 × Σ 1.05^-t), one lane.
    let pv: f64 = (1..=10).map(|t| 1.05f64.powi(-t)).sum();
    let kwh = j["optimum_figures"]["yearly_kwh"].as_f64().expect("kWh");
    let npv = j["objective_value"].as_f64().expect("NPV");
    let expected = kwh * 0.2 * pv - (10.0 + 0.5 * pv);
    assert!(
        (npv - expected).abs() < 1e-9 * expected.abs().max(1.0),
        "{npv} vs {expected}"
    );
}

/// Ctrl-C in the middle of a search: exit 130, the previous set as it was, and what was
/// evaluated in DIR.partial, the best so far its optimum.
#[test]
fn an_interrupted_search_keeps_what_it_evaluated_in_dir_partial() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let first = optimize(&out, &["--vary", "r_o=10..500"]);
    assert_eq!(first.code, 0, "{}", first.stderr);
    let before = std::fs::read(out.join("optimize.json")).expect("optimize.json");
    // Four keys: the particle swarm uses every evaluation it is given, far more than are made
    // before the interrupt.
    let mut child = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["optimize", KNOWN, "--site", "gate", "--out"])
        .arg(&out)
        .args(["--vary", "r_o=10..500", "--vary", "i_g=4e-5..6.4e-4"])
        .args(["--vary", "k_e=0.08..0.14", "--vary", "n=30..70"])
        .args(["--max-evaluations", "10000", "--threads", "2"])
        .current_dir(here())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let mut stderr = BufReader::new(child.stderr.take().expect("stderr"));
    let mut said = String::new();
    while !said.contains("evaluation 3:") {
        let mut line = String::new();
        let read = stderr.read_line(&mut line).expect("reads stderr");
        assert!(
            read > 0,
            "optimize ended before its third evaluation: {said}"
        );
        said.push_str(&line);
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).expect("reads stderr");
    let status = child.wait().expect("waits");
    assert_eq!(status.code(), Some(130), "{said}{rest}");
    assert!(rest.contains("what was evaluated is in"), "{rest}");
    assert_eq!(
        std::fs::read(out.join("optimize.json")).expect("optimize.json"),
        before,
        "the previous set is untouched"
    );
    let partial = dir.path().join("out.partial");
    let j = json(&partial);
    assert_eq!(j["stopped"], "interrupted");
    let evaluated = j["evaluations"].as_u64().expect("evaluations");
    assert!((3..10_000).contains(&evaluated), "{j}");
    let csv = std::fs::read_to_string(partial.join("optimize.csv")).expect("optimize.csv");
    assert_eq!(
        records(&csv).len() as u64,
        evaluated,
        "one row per evaluation"
    );
    assert!(
        j["objective_value"].as_f64() >= j["start_value"].as_f64(),
        "{j}"
    );
}

/// A start design outside `--vary`'s range (20 Ω against 10..15 Ω, better than anything in
/// it): the optimum is the best design inside the range, the start reported beside it, and
/// the sensitivity stays inside the range too (one-sided at its end).
#[test]
fn the_optimum_and_the_sensitivity_stay_inside_the_range() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let limits = ["--max-comfort-share", "1", "--max-bottoming-share", "1"];
    let mut args = vec!["--vary", "r_o=10..15"];
    args.extend(limits);
    let run = optimize(&out, &args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let j = json(&out);
    assert_eq!(j["start"]["r_o"], 20.0);
    assert_eq!(j["start_in_range"], false);
    // The energy grows with the load up to about 130 Ω: the best in range is its end.
    assert_eq!(j["optimum"]["r_o"], 15.0, "{j}");
    assert!(j["objective_value"].as_f64() < j["start_value"].as_f64());
    let sensitivity = &j["sensitivity"][0];
    assert_eq!(sensitivity["minus_10_percent"]["value"], 13.5);
    assert_eq!(sensitivity["plus_10_percent"], serde_json::Value::Null);
    assert_eq!(j["sensitivity_evaluations"], 1);
    let rows = records(&std::fs::read_to_string(out.join("optimize.csv")).expect("csv"));
    for row in rows.iter().filter(|r| r["stage"] != "start") {
        let r_o = row["r_o"].parse::<f64>().expect("r_o");
        assert!((10.0..=15.0).contains(&r_o), "{row:?}");
    }
    assert!(
        run.stdout
            .contains("the start design is outside the ranges searched"),
        "{}",
        run.stdout
    );
}
