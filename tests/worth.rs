//! Is a bump worth it: `run --with-baseline` pairs SUMO's runs with and without the bumps and
//! reports the cost to traffic, the net energy and the money (worth.csv, summary.json). The
//! tests that run SUMO are ignored under plain `cargo test`; `cargo xtask test` runs them.

mod common;

use common::{bumpyield, here, records};
use std::path::{Path, PathBuf};

fn need_sumo() {
    let found =
        std::env::var_os("SUMO_HOME").is_some_and(|h| Path::new(&h).join("bin/sumo").is_file());
    assert!(found, "this test needs SUMO: run `cargo xtask test`");
}

/// A copy of the shipped street grid with `extra` in its `[sumo]` table.
fn grid_copy(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let shipped = here().join("scenarios/street-grid");
    let folder = dir.join(name);
    std::fs::create_dir_all(&folder).expect("folder");
    for f in std::fs::read_dir(&shipped).expect("list") {
        let f = f.expect("entry").path();
        if f.is_file() {
            std::fs::copy(&f, folder.join(f.file_name().expect("name"))).expect("copy");
        }
    }
    let text = std::fs::read_to_string(shipped.join("scenario.toml")).expect("scenario");
    let text = text.replace("[sumo]\n", &format!("[sumo]\n{extra}\n"));
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    folder
}

fn num(row: &std::collections::BTreeMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = `{}` is not a number", row[key]))
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn the_street_grid_with_a_baseline_says_what_its_bumps_cost_and_are_worth() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = here().join("scenarios/street-grid");
    let r = bumpyield(
        dir.path(),
        &[
            "run",
            &scenario.to_string_lossy(),
            "--with-baseline",
            "--report",
            "--out",
            "out",
            "--quiet",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let out = dir.path().join("out");
    // The report says it too: per placement the cost to traffic, the money and the sentence.
    let page = std::fs::read_to_string(out.join("report.html")).expect("report.html");
    for text in [
        "Is it worth it",
        "vehicle-hours lost/yr",
        "extra CO2 kg/yr",
        "NPV",
        "more fuel",
        "baseline (no bumps)",
    ] {
        assert!(page.contains(text), "report.html lacks `{text}`");
    }
    let rows = records(&std::fs::read_to_string(out.join("worth.csv")).expect("worth.csv"));
    assert_eq!(rows.len(), 5, "four placements and the network: {rows:?}");
    assert_eq!(rows[4]["site"], "network");
    for row in &rows[..4] {
        // Slowing to 8 mph and back costs every crossing seconds and millilitres.
        let delay = num(row, "delay_s_per_crossing");
        let fuel = num(row, "extra_fuel_ml_per_crossing");
        assert!((0.5..30.0).contains(&delay), "{row:?}");
        assert!((0.5..100.0).contains(&fuel), "{row:?}");
        // SUMO's CO2 is about 3.1 times its fuel by mass (petrol), fuel at 0.745 kg/l.
        let ratio = num(row, "extra_co2_g_per_crossing") / (fuel * 0.745);
        assert!((2.9..3.3).contains(&ratio), "CO2/fuel {ratio}: {row:?}");
        // The cover takes more from the vehicles than reaches the load.
        assert!(num(row, "energy_from_vehicles_kwh_per_year") > num(row, "kwh_per_year"));
        let npv = num(row, "npv");
        assert!(npv.is_finite(), "{row:?}");
        // Money: the energy's value at the scenario's price.
        let value = num(row, "kwh_per_year") * 0.19;
        assert!((num(row, "energy_value_per_year") - value).abs() < 1e-9 * value.max(1.0));
        if row["payback_years"].is_empty() {
            assert!(
                num(row, "energy_value_per_year")
                    <= num(row, "traffic_cost_per_year") + num(row, "maintenance_per_year"),
                "never pays back only when the yearly net is not positive: {row:?}"
            );
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("json");
    let site = &summary["sites"][0];
    for key in [
        "delay_vehicle_hours_per_year",
        "extra_fuel_l_per_year",
        "extra_co2_kg_per_year",
        "energy_from_vehicles_kwh_per_year",
        "npv",
    ] {
        assert!(
            site[key].as_f64().is_some_and(f64::is_finite),
            "{key}: {site}"
        );
    }
    assert!(
        site.get("payback_years").is_some(),
        "payback_years, null for never: {site}"
    );
    assert_eq!(summary["worth"]["baseline"]["street"], "no bumps");
    assert!(
        r.stdout.contains("more fuel"),
        "the net energy sentence: {}",
        r.stdout
    );
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_baseline_at_the_bumps_own_speed_costs_nothing() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    // The bump edge held at 8 mph either way: the same network, the same traffic, to the byte.
    let folder = grid_copy(dir.path(), "gate", "baseline = { speed = \"8mph\" }");
    let r = bumpyield(
        dir.path(),
        &["run", &folder.to_string_lossy(), "--out", "out", "--quiet"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let rows =
        records(&std::fs::read_to_string(dir.path().join("out/worth.csv")).expect("worth.csv"));
    for row in &rows {
        for key in [
            "delay_vehicle_hours_per_year",
            "extra_fuel_l_per_year",
            "extra_co2_kg_per_year",
        ] {
            assert_eq!(num(row, key), 0.0, "{key}: {row:?}");
        }
    }
    assert!(num(&rows[0], "vehicles_per_year") > 1000.0, "{rows:?}");
}

#[test]
fn a_baseline_needs_bumps_and_prices_are_never_guessed() {
    let dir = tempfile::tempdir().expect("temp dir");
    let r = bumpyield(
        dir.path(),
        &[
            "run",
            &here().join("scenarios/campus-lot").to_string_lossy(),
            "--with-baseline",
            "--out",
            "o",
        ],
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("--with-baseline: needs a [sumo] scenario"),
        "{}",
        r.stderr
    );
    let shipped = here().join("scenarios/campus-lot");
    let folder = dir.path().join("lot");
    std::fs::create_dir(&folder).expect("folder");
    for f in std::fs::read_dir(&shipped).expect("list") {
        let f = f.expect("entry").path();
        if f.is_file() {
            std::fs::copy(&f, folder.join(f.file_name().expect("name"))).expect("copy");
        }
    }
    let text = std::fs::read_to_string(shipped.join("scenario.toml")).expect("scenario");
    let with = |economics: &str| {
        std::fs::write(
            folder.join("scenario.toml"),
            format!("{text}\n[economics]\n{economics}\n"),
        )
        .expect("write");
        bumpyield(
            dir.path(),
            &["run", &folder.to_string_lossy(), "--out", "o", "--quiet"],
        )
    };
    let r = with("capital_cost_per_lane = 2000\nlifetime_years = 10");
    assert_eq!(r.code, 2);
    assert!(
        r.stderr
            .contains("key `economics.electricity_price_per_kwh`: missing"),
        "{}",
        r.stderr
    );
    let r = with("electricity_price_per_kwh = 0.2\ncapital_cost_per_lane = 2000\nlifetime_years = 10\ndiscount_rate = 3");
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("key `economics.discount_rate`"),
        "{}",
        r.stderr
    );
    // Without a baseline: the money of the energy alone, the cost to traffic left empty.
    let r =
        with("electricity_price_per_kwh = 0.2\ncapital_cost_per_lane = 20\nlifetime_years = 10");
    assert_eq!(r.code, 0, "{}", r.stderr);
    let rows =
        records(&std::fs::read_to_string(dir.path().join("o/worth.csv")).expect("worth.csv"));
    assert!(
        rows[0]["delay_vehicle_hours_per_year"].is_empty(),
        "{rows:?}"
    );
    assert!(rows[0]["traffic_cost_per_year"].is_empty(), "{rows:?}");
    let summary = std::fs::read_to_string(dir.path().join("o/summary.json")).expect("summary");
    assert!(
        summary.contains("economics.discount_rate = 0.03"),
        "the default is recorded"
    );
    let kwh = num(&rows[0], "kwh_per_year");
    let net = 0.2 * kwh - num(&rows[0], "maintenance_per_year");
    let lanes = num(&rows[0], "lanes");
    assert!(
        (num(&rows[0], "payback_years") - 20.0 * lanes / net).abs() < 1e-9 * 20.0 * lanes / net
    );
}
