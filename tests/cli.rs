//! The `bumpyield` binary end to end: outputs, determinism, and every error path (snapshots).

use std::path::Path;

mod common;

use common::{bumpyield, here};

#[test]
fn crossing_json_has_every_field_and_a_closed_balance() {
    let run = bumpyield(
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
    assert_eq!(run.code, 0, "{}", run.stderr);
    let json: serde_json::Value = serde_json::from_str(&run.stdout).expect("one JSON object");
    for key in [
        "energy_gen_j",
        "energy_load_j",
        "peak_power_gen_w",
        "peak_power_load_w",
        "max_stroke_m",
        "bottomed_out",
        "impact_loss_j",
        "tyre_work_j",
        "peak_body_accel_g",
        "peak_tyre_force_n",
        "liftoff",
        "duration_s",
        "balance_residual_j",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    // ISO 2631-1 at the driver's seat: finite and, over a bump, above 0.
    for key in ["wk_peak_ms2", "mtvv_ms2", "vdv_ms175"] {
        let x = json[key].as_f64().unwrap_or(f64::NAN);
        assert!(x.is_finite() && x > 0.0, "{key}: {x}");
    }
    assert_eq!(json["peak_tyre_force_n"].as_array().map(Vec::len), Some(2));
    let residual = json["balance_residual_j"].as_f64().unwrap_or(f64::NAN);
    let work = json["tyre_work_j"].as_f64().unwrap_or(f64::NAN);
    assert!(residual.abs() < 1e-6 * work, "{residual} vs {work}");
    // docs/model.md §8, class-d at 5 mph with the disc tyre: 588.21 J to the load.
    let energy = json["energy_load_j"].as_f64().unwrap_or(f64::NAN);
    assert!((energy - 588.21).abs() < 0.6, "{energy}");
}

#[test]
fn crossing_table_reads_at_a_glance() {
    let run = bumpyield(
        here(),
        &[
            "crossing",
            "--vehicle",
            "thesis-quarter",
            "--speed",
            "2mph",
            "--tyre",
            "point",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let table: Vec<&str> = run
        .stdout
        .lines()
        .filter(|l| !l.contains("residual"))
        .collect();
    insta::assert_snapshot!(table.join("\n"));
}

#[test]
fn series_file_holds_the_time_history() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = bumpyield(
        dir.path(),
        &[
            "crossing",
            "--vehicle",
            "class-d",
            "--speed",
            "8kmh",
            "--series",
            "s.csv",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let mut reader = csv::Reader::from_path(dir.path().join("s.csv")).expect("series written");
    let header: Vec<String> = reader
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    assert_eq!(
        header.join(","),
        "t_s,front_axle_x_m,stroke_m,cover_speed_mps,generator_speed_mps,mode,power_gen_w,power_load_w,cover_force_n,body_accel_g"
    );
    let times: Vec<f64> = reader
        .records()
        .map(|r| r.expect("row")[0].parse().expect("time"))
        .collect();
    assert!(times.len() > 100 && times.windows(2).all(|w| w[1] > w[0]));
}

#[test]
fn sweep_is_identical_for_any_thread_count() {
    let args = |threads: &'static str| {
        vec![
            "sweep",
            "--vehicle",
            "class-a,class-d,bus",
            "--speeds",
            "2..12mph:2",
            "--param",
            "r_o=20,100",
            "--threads",
            threads,
        ]
    };
    let one = bumpyield(here(), &args("1"));
    let two = bumpyield(here(), &args("2"));
    assert_eq!(one.code, 0, "{}", one.stderr);
    assert_eq!(one.stdout, two.stdout);
    assert_eq!(one.stdout.lines().count(), 1 + 3 * 2 * 6);
}

fn sweep_column(csv_text: &str, column: &str) -> Vec<f64> {
    let mut reader = csv::Reader::from_reader(csv_text.as_bytes());
    let index = reader
        .headers()
        .expect("header")
        .iter()
        .position(|h| h == column)
        .expect("column");
    reader
        .records()
        .map(|r| r.expect("row")[index].parse().expect("number"))
        .collect()
}

#[test]
fn sweep_over_the_external_load_has_a_best_load() {
    // Thesis §6.4: energy to the load peaks at an intermediate R_o (too small: the internal
    // resistance takes it; too large: little damping). Generated energy falls monotonically.
    let run = bumpyield(
        here(),
        &[
            "sweep",
            "--vehicle",
            "class-d",
            "--speeds",
            "5mph",
            "--param",
            "r_o=5..500:log8",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let load = sweep_column(&run.stdout, "energy_load_j");
    let best = load
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)
        .unwrap_or(0);
    assert!(best > 0 && best < load.len() - 1, "{load:?}");
    let generated = sweep_column(&run.stdout, "energy_gen_j");
    assert!(generated.windows(2).all(|w| w[1] < w[0]), "{generated:?}");
}

#[test]
fn heavier_vehicles_give_more_peak_power() {
    // Thesis Fig. 6-12, at 7 mph.
    let run = bumpyield(
        here(),
        &[
            "sweep",
            "--vehicle",
            "class-a,class-d,pickup,bus,class-f",
            "--speeds",
            "7mph",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let peaks = sweep_column(&run.stdout, "peak_power_gen_w");
    assert!(peaks.windows(2).all(|w| w[1] > w[0]), "{peaks:?}");
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).expect("write input");
}

#[test]
fn bad_input_is_refused_with_a_clear_message() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "unknown.toml", "[design]\nbase = \"thesis\"\nr_oo = 5\n");
    write(d, "broken.toml", "[design]\nm_b = \n");
    write(d, "negative.toml", "[design]\nm_b = -3\n");
    write(d, "stroke.toml", "[design]\ns_max = 0\n");
    write(d, "l2.toml", "[design.profile]\nl2 = -0.01\n");
    write(
        d,
        "kind.toml",
        "[design.profile]\nkind = \"triangle\"\nh = 0.1\n",
    );
    write(d, "extra.toml", "[design]\n[extra]\n");
    write(d, "type.toml", "[design]\nmmr = 3\n");
    write(
        d,
        "axle.toml",
        "[vehicle]\nbase = \"class-d\"\n[[vehicle.axles]]\nk_ss = 3\n",
    );
    write(d, "partial.toml", "[vehicle]\nname = \"x\"\nm_s = 100\n");
    write(
        d,
        "order.toml",
        "[vehicle]\nbase = \"class-d\"\n[[vehicle.axles]]\na = -2.0\n",
    );
    let cases: &[(&str, &[&str])] = &[
        (
            "unknown vehicle",
            &["crossing", "--vehicle", "class-z", "--speed", "5mph"],
        ),
        (
            "unknown design",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "fancy",
            ],
        ),
        (
            "unknown unit",
            &["crossing", "--vehicle", "class-d", "--speed", "5furlong"],
        ),
        (
            "negative speed",
            &["crossing", "--vehicle", "class-d", "--speed", "-2"],
        ),
        (
            "unknown key",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "unknown.toml",
            ],
        ),
        (
            "invalid toml",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "broken.toml",
            ],
        ),
        (
            "negative mass",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "negative.toml",
            ],
        ),
        (
            "zero stroke",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "stroke.toml",
            ],
        ),
        (
            "negative l2",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "l2.toml",
            ],
        ),
        (
            "unknown profile",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "kind.toml",
            ],
        ),
        (
            "extra table",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "extra.toml",
            ],
        ),
        (
            "wrong type",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "type.toml",
            ],
        ),
        (
            "missing file",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--design",
                "missing.toml",
            ],
        ),
        (
            "unknown axle key",
            &["crossing", "--vehicle", "axle.toml", "--speed", "5mph"],
        ),
        (
            "incomplete vehicle",
            &["crossing", "--vehicle", "partial.toml", "--speed", "5mph"],
        ),
        (
            "axle order",
            &["crossing", "--vehicle", "order.toml", "--speed", "5mph"],
        ),
        (
            "bad tolerance",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--rtol",
                "0",
            ],
        ),
        (
            "tolerance past what the solver can hold",
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--rtol",
                "1e-300",
            ],
        ),
        ("missing speed", &["crossing", "--vehicle", "class-d"]),
        (
            "range without spacing",
            &["sweep", "--vehicle", "class-d", "--speeds", "1..5"],
        ),
        (
            "reversed range",
            &["sweep", "--vehicle", "class-d", "--speeds", "5..1:1"],
        ),
        (
            "unknown param",
            &[
                "sweep",
                "--vehicle",
                "class-d",
                "--speeds",
                "2",
                "--param",
                "r_x=1,2",
            ],
        ),
        (
            "invalid param value",
            &[
                "sweep",
                "--vehicle",
                "class-d",
                "--speeds",
                "2",
                "--param",
                "r_o=-1,2",
            ],
        ),
        (
            "param without values",
            &[
                "sweep",
                "--vehicle",
                "class-d",
                "--speeds",
                "2",
                "--param",
                "r_o",
            ],
        ),
    ];
    let mut report = String::new();
    for (name, args) in cases {
        let run = bumpyield(d, args);
        let first_line = run.stderr.lines().next().unwrap_or("").to_string();
        let shown = if run.stderr.contains("parse error") {
            run.stderr.trim_end().to_string()
        } else {
            first_line
        };
        report.push_str(&format!("## {name} (exit {})\n{shown}\n", run.code));
        assert_eq!(run.code, 2, "{name}: {}", run.stderr);
        assert!(run.stdout.is_empty(), "{name}: nothing on stdout");
    }
    insta::assert_snapshot!(report);
}

#[test]
fn failed_balance_check_exits_1_and_still_prints_the_result() {
    let run = bumpyield(
        here(),
        &[
            "crossing",
            "--vehicle",
            "class-d",
            "--speed",
            "5mph",
            "--json",
            "--balance-tol",
            "1e-20",
        ],
    );
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("energy balance residual above 1e-20"),
        "{}",
        run.stderr
    );
    assert!(serde_json::from_str::<serde_json::Value>(&run.stdout).is_ok());
}

#[test]
fn sweep_writes_its_csv_atomically() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = bumpyield(
        dir.path(),
        &[
            "sweep",
            "--vehicle",
            "class-d",
            "--speeds",
            "2,4",
            "--out",
            "grid.csv",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        vec!["grid.csv".to_string()],
        "no temporary file left behind"
    );
    // An output folder that does not exist: an error naming the file, nothing written.
    let run = bumpyield(
        dir.path(),
        &[
            "sweep",
            "--vehicle",
            "class-d",
            "--speeds",
            "2",
            "--out",
            "nowhere/grid.csv",
        ],
    );
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains("--out nowhere/grid.csv"),
        "{}",
        run.stderr
    );
}
