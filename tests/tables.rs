//! Crossing tables in runs (issue #14): the yearly energy with tables against `--exact`, the
//! tables' tally in summary.json, `--table-cache`, and byte-identical outputs across threads.

mod common;

use common::{bumpyield, here, records};
use serde_json::Value;
use std::path::Path;

fn summary(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json parses")
}

fn yearly_kwh(out: &Path) -> f64 {
    summary(out)["totals"]["yearly_kwh_mean"]
        .as_f64()
        .expect("yearly kWh")
}

/// A street lane of class-d cars at 5 mph, 20 000 a day on weekdays, 3 replications: most
/// arrive while the generator still spins from the one before (over the 40 000 crossings of a
/// panel from which rows over the spin pay off), so the run builds them.
fn dense_street(dir: &Path) -> std::path::PathBuf {
    let folder = dir.join("dense");
    std::fs::create_dir_all(&folder).expect("folder");
    std::fs::write(
        folder.join("scenario.toml"),
        "[scenario]\nname = \"dense\"\nseed = 7\n[calendar]\nyear = 2027\nreplications = 3\n\
         [[site]]\nid = \"street\"\n[[traffic]]\nsite = \"street\"\nday_types = [\"weekday\"]\n\
         vehicles_per_day = 20000\nprofile = \"urban-street\"\nmix = { class-d = 1.0 }\n\
         speed = { mean = \"5mph\", sd = \"0.05mph\", min = \"4.9mph\", max = \"5.1mph\" }\n",
    )
    .expect("scenario");
    folder
}

fn run(dir: &Path, scenario: &Path, out: &str, extra: &[&str]) -> std::path::PathBuf {
    let scenario = scenario.to_str().expect("utf-8 path");
    let mut args = vec!["run", scenario, "--out", out, "--quiet"];
    args.extend_from_slice(extra);
    let r = bumpyield(dir, &args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    dir.join(out)
}

fn assert_within(table: f64, exact: f64, tol: f64, what: &str) {
    let rel = (table - exact).abs() / exact.abs();
    assert!(rel <= tol, "{what}: {table} vs {exact} kWh ({rel:.2e})");
}

/// campus-lot's 4 098 crossings a year pay for no table (none of its vehicle × speed panels has
/// the 500 crossings a row from rest needs): the default model must then be the ODE's.
#[test]
fn shipped_campus_lot_with_tables_is_within_1e_5_of_exact() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = here().join("scenarios/campus-lot");
    let table = run(dir.path(), &scenario, "table", &[]);
    let exact = run(dir.path(), &scenario, "exact", &["--exact"]);
    assert_within(yearly_kwh(&table), yearly_kwh(&exact), 1e-5, "campus-lot");
    let tables = &summary(&table)["crossing_tables"];
    assert_eq!(tables["crossing_model"], "table");
    let exact_tally = &summary(&exact)["crossing_tables"];
    assert_eq!(exact_tally["crossing_model"], "exact");
    assert_eq!(exact_tally["crossings_from_table"], 0);
    assert_eq!(exact_tally["panels"], 0);
    // --exact builds no table: every crossing runs the ODE for that reason.
    let by_reason = &exact_tally["crossings_from_ode_by_reason"];
    assert_eq!(by_reason["no_table"], exact_tally["crossings_from_ode"]);
    assert_eq!(
        ode_by_reason(exact_tally),
        exact_tally["crossings_from_ode"]
    );
}

/// The ODE's crossings summed over the reasons summary.json names, each of them present.
fn ode_by_reason(tables: &Value) -> u64 {
    let reasons = [
        "no_table",
        "no_spin_rows",
        "spin_above_table",
        "row_not_validated",
        "events_differ",
        "check_failed",
        "out_of_budget",
    ];
    let by_reason = tables["crossings_from_ode_by_reason"]
        .as_object()
        .expect("crossings_from_ode_by_reason");
    assert_eq!(by_reason.len(), reasons.len(), "{tables}");
    reasons
        .iter()
        .map(|r| by_reason[*r].as_u64().expect("a count per reason"))
        .sum()
}

#[test]
fn dense_traffic_is_served_by_rows_over_the_spin_within_1e_5_of_exact() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = dense_street(dir.path());
    let table = run(dir.path(), &scenario, "table", &[]);
    let exact = run(dir.path(), &scenario, "exact", &["--exact"]);
    assert_within(yearly_kwh(&table), yearly_kwh(&exact), 1e-5, "dense street");
    let tables = &summary(&table)["crossing_tables"];
    assert!(tables["panels_with_spin"].as_u64() >= Some(1), "{tables}");
    let served = tables["crossings_from_table"].as_f64().expect("count");
    let ode = tables["crossings_from_ode"].as_f64().expect("count");
    // Measured 86 % (51 649 of 60 086) on the 16 000 exact crossings its rows over the spin
    // get (77 % on the 8 000 they got while budgets were a tenth of the spinning crossings).
    assert!(served / (served + ode) >= 0.7, "{tables}");
    assert_eq!(ode_by_reason(tables) as f64, ode, "{tables}");
    let energy_error = tables["worst_check_error_energy"].as_f64().expect("error");
    assert!(energy_error > 0.0 && energy_error <= 1e-4, "{tables}");
    // The ISO 2631-1 figures are tabulated as peaks: within 10 × table_tol, crossing by crossing.
    let rows =
        |out: &Path| records(&std::fs::read_to_string(out.join("crossings.csv")).expect("csv"));
    let (from_table, exact_rows) = (rows(&table), rows(&exact));
    assert_eq!(from_table.len(), exact_rows.len());
    for (t, e) in from_table.iter().zip(&exact_rows) {
        assert_eq!(t["vehicle_id"], e["vehicle_id"]);
        for key in ["wk_peak_ms2", "mtvv_ms2", "vdv_ms175"] {
            let (got, want): (f64, f64) = (t[key].parse().expect(key), e[key].parse().expect(key));
            assert!(
                (got - want).abs() <= 1e-3 * want.abs().max(1e-3),
                "{key} of {}: {got} vs {want}",
                t["vehicle_id"]
            );
        }
    }
}

#[test]
fn tables_give_the_same_bytes_for_any_thread_count_and_from_the_cache() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = dense_street(dir.path());
    let cache = dir.path().join("cache");
    let cache = cache.to_str().expect("utf-8");
    let one = run(dir.path(), &scenario, "one", &["--threads", "1"]);
    let two = run(
        dir.path(),
        &scenario,
        "two",
        &["--threads", "2", "--table-cache", cache],
    );
    let cached = run(dir.path(), &scenario, "cached", &["--table-cache", cache]);
    for name in ["crossings.csv", "sites_yearly.csv", "site_days.csv"] {
        let bytes = |out: &Path| std::fs::read(out.join(name)).expect(name);
        assert!(bytes(&one) == bytes(&two), "{name}: 1 vs 2 threads");
        assert!(bytes(&one) == bytes(&cached), "{name}: built vs cached");
    }
    let built = &summary(&two)["crossing_tables"];
    let read = &summary(&cached)["crossing_tables"];
    assert_eq!(built["panels_from_cache"], 0);
    assert_eq!(read["panels_from_cache"], built["panels"]);
    assert_eq!(read["exact_crossings_for_tables"], 0);
    // A cache file edited by hand (every energy ×10, the shape intact) or that does not read
    // back is rebuilt, not trusted.
    let files: Vec<_> = std::fs::read_dir(cache)
        .expect("cache")
        .map(|e| e.expect("entry").path())
        .collect();
    let sites = |out: &Path| std::fs::read(out.join("sites_yearly.csv")).expect("sites");
    for spoil in [tenfold_energies as fn(&str) -> String, |_: &str| {
        "{ not a table".into()
    }] {
        for file in &files {
            let text = std::fs::read_to_string(file).expect("cache file");
            std::fs::write(file, spoil(&text)).expect("spoil");
        }
        let rebuilt = run(dir.path(), &scenario, "rebuilt", &["--table-cache", cache]);
        assert_eq!(summary(&rebuilt)["crossing_tables"]["panels_from_cache"], 0);
        assert!(sites(&one) == sites(&rebuilt));
    }
}

#[test]
fn crossing_model_exact_in_the_scenario_is_as_exact_on_the_command_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = dir.path().join("lot");
    std::fs::create_dir_all(&folder).expect("folder");
    let shipped = std::fs::read_to_string(here().join("scenarios/campus-lot/scenario.toml"))
        .expect("scenario");
    let text = shipped.replacen(
        "[scenario]\n",
        "[scenario]\ncrossing_model = \"exact\"\n",
        1,
    );
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    let out = run(dir.path(), &folder, "out", &[]);
    assert_eq!(summary(&out)["crossing_tables"]["crossing_model"], "exact");
    let bad = text_with(&shipped, "table_tol = 0.5");
    std::fs::write(folder.join("scenario.toml"), bad).expect("write");
    let r = bumpyield(dir.path(), &["run", "lot", "--out", "bad"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("scenario.table_tol"), "{}", r.stderr);
}

fn text_with(shipped: &str, line: &str) -> String {
    shipped.replacen("[scenario]\n", &format!("[scenario]\n{line}\n"), 1)
}

/// A cache file with every node's energy (the first figure of a node) multiplied by ten.
fn tenfold_energies(text: &str) -> String {
    let mut table: Value = serde_json::from_str(text).expect("a cached table");
    let rows = table["panel"]["rows"].as_array_mut().expect("rows");
    for leaf in rows
        .iter_mut()
        .flat_map(|r| r["leaves"].as_array_mut().expect("leaves"))
    {
        for node in leaf["nodes"].as_array_mut().expect("nodes") {
            let e = node["fig"][0].as_f64().expect("energy");
            node["fig"][0] = serde_json::json!(10.0 * e);
        }
    }
    serde_json::to_string(&table).expect("json")
}

/// A cache file edited with its SHA-256 recomputed (every node's energy × 1.001: ten times
/// table_tol, which moved the yearly kWh by 6.6e-4 while such a file was trusted) is caught by
/// the exact crossings a cached panel is checked at: said, naming the file, and rebuilt, so the
/// run's bytes are those of a fresh build. An untouched cache still serves.
#[test]
fn a_cache_file_forged_with_its_hash_recomputed_is_rebuilt() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = dense_street(dir.path());
    let cache = dir.path().join("cache");
    let cache_arg = cache.to_str().expect("utf-8");
    let fresh = run(
        dir.path(),
        &scenario,
        "fresh",
        &["--table-cache", cache_arg],
    );
    let cached = run(
        dir.path(),
        &scenario,
        "cached",
        &["--table-cache", cache_arg],
    );
    let panels = summary(&fresh)["crossing_tables"]["panels"].clone();
    assert!(panels.as_u64() >= Some(1), "{panels}");
    assert_eq!(
        summary(&cached)["crossing_tables"]["panels_from_cache"],
        panels
    );
    let files: Vec<_> = std::fs::read_dir(&cache)
        .expect("cache")
        .map(|e| e.expect("entry").path())
        .collect();
    for file in &files {
        let text = std::fs::read_to_string(file).expect("cache file");
        std::fs::write(file, forged(&text, 1.001)).expect("forge");
    }
    let scenario = scenario.to_str().expect("utf-8");
    let r = bumpyield(
        dir.path(),
        &[
            "run",
            scenario,
            "--out",
            "forged",
            "--quiet",
            "--table-cache",
            cache_arg,
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let forged_out = dir.path().join("forged");
    assert_eq!(
        summary(&forged_out)["crossing_tables"]["panels_from_cache"],
        0
    );
    for file in &files {
        let name = file.file_name().expect("name").to_string_lossy();
        assert!(
            r.stderr.contains("warning: the table cache file") && r.stderr.contains(&*name),
            "{name}: {}",
            r.stderr
        );
    }
    for name in ["crossings.csv", "sites_yearly.csv", "site_days.csv"] {
        let bytes = |out: &Path| std::fs::read(out.join(name)).expect(name);
        assert!(
            bytes(&fresh) == bytes(&forged_out),
            "{name}: fresh vs forged cache"
        );
    }
}

/// A cache file with every node's energy multiplied by `factor` and its `panel_sha256` made to
/// match (checked first on the file as written: the hash is over the panel's JSON as stored).
fn forged(text: &str, factor: f64) -> String {
    use sha2::{Digest, Sha256};
    let hash = |panel: &Value| {
        let bytes = serde_json::to_vec(panel).expect("json");
        format!("{:x}", Sha256::digest(bytes))
    };
    let mut table: Value = serde_json::from_str(text).expect("a cached table");
    assert_eq!(
        table["panel_sha256"],
        hash(&table["panel"]),
        "the hash as kept"
    );
    let rows = table["panel"]["rows"].as_array_mut().expect("rows");
    for leaf in rows
        .iter_mut()
        .flat_map(|r| r["leaves"].as_array_mut().expect("leaves"))
    {
        for node in leaf["nodes"].as_array_mut().expect("nodes") {
            let e = node["fig"][0].as_f64().expect("energy");
            node["fig"][0] = serde_json::json!(factor * e);
        }
    }
    table["panel_sha256"] = serde_json::json!(hash(&table["panel"]));
    serde_json::to_string(&table).expect("json")
}
