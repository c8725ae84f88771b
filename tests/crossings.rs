//! `bumpyield run --crossings csv|parquet|none`: the same crossings in crossings.csv or
//! crossings.parquet, or in no file, and the same year whichever.

mod common;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type};
use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;
use bumpyield::report::csv::CROSSINGS_HEADER;
use common::{bumpyield, here, records};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `run scenarios/campus-lot --out DIR/NAME --crossings FORMAT --threads THREADS`; the folder.
fn campus_lot(dir: &Path, name: &str, format: &str, threads: &str) -> PathBuf {
    let out = dir.join(name);
    let scenario = here().join("scenarios/campus-lot");
    let run = bumpyield(
        dir,
        &[
            "run",
            &scenario.to_string_lossy(),
            "--out",
            &out.to_string_lossy(),
            "--crossings",
            format,
            "--threads",
            threads,
            "--quiet",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("kWh/year"), "{}", run.stdout);
    out
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The record batches of a Parquet file.
fn batches(path: &Path) -> Vec<RecordBatch> {
    let file = std::fs::File::open(path).expect("crossings.parquet");
    ParquetRecordBatchReaderBuilder::try_new(file)
        .expect("a Parquet file")
        .build()
        .expect("reader")
        .map(|b| b.expect("batch"))
        .collect()
}

/// The value of row `i` of a column as crossings.csv holds it, checked against its CSV text:
/// text and integers as written, floats parsed and compared bit for bit.
fn check_cell(column: &dyn Array, i: usize, csv: &str, what: &str) {
    match column.data_type() {
        DataType::Utf8 => assert_eq!(column.as_string::<i32>().value(i), csv, "{what}"),
        DataType::UInt32 => {
            let value = column.as_primitive::<UInt32Type>().value(i);
            assert_eq!(value.to_string(), csv, "{what}");
        }
        DataType::Boolean => {
            let value = column.as_boolean().value(i);
            assert_eq!(value.to_string(), csv, "{what}");
        }
        DataType::Float64 => {
            let value = column.as_primitive::<Float64Type>().value(i);
            let written: f64 = csv.parse().unwrap_or_else(|_| panic!("{what}: {csv:?}"));
            assert_eq!(
                value.to_bits(),
                written.to_bits(),
                "{what}: {value} vs {csv}"
            );
        }
        other => panic!("{what}: unexpected type {other}"),
    }
}

/// Every row and column of crossings.parquet against the rows of crossings.csv.
fn check_against_csv(batches: &[RecordBatch], csv: &[BTreeMap<String, String>]) {
    let mut rows = csv.iter().enumerate();
    for batch in batches {
        for i in 0..batch.num_rows() {
            let (n, row) = rows
                .next()
                .expect("no more rows in crossings.parquet than in csv");
            for (name, column) in CROSSINGS_HEADER.iter().zip(batch.columns()) {
                check_cell(column.as_ref(), i, &row[*name], &format!("row {n}, {name}"));
            }
        }
    }
    assert!(rows.next().is_none(), "as many rows as crossings.csv");
}

#[test]
fn crossings_parquet_holds_the_csv_columns_and_every_value_exactly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = campus_lot(dir.path(), "csv", "csv", "2");
    let parquet = campus_lot(dir.path(), "parquet", "parquet", "1");
    assert!(!csv.join("crossings.parquet").exists() && !parquet.join("crossings.csv").exists());
    let batches = batches(&parquet.join("crossings.parquet"));
    let schema = batches[0].schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(names, CROSSINGS_HEADER);
    for field in schema.fields() {
        let expected = match field.name().as_str() {
            "day_type" | "site" | "lane" | "vehicle_id" | "vehicle" => DataType::Utf8,
            "replication" => DataType::UInt32,
            "bottomed_out" => DataType::Boolean,
            _ => DataType::Float64,
        };
        assert_eq!(field.data_type(), &expected, "{}", field.name());
    }
    let rows = records(&read(&csv, "crossings.csv"));
    assert!(rows.len() > 3_000, "{}", rows.len());
    check_against_csv(&batches, &rows);
    // Everything else is the same as the CSV run's.
    for name in ["site_days.csv", "sites_yearly.csv"] {
        assert!(read(&csv, name) == read(&parquet, name), "{name} differs");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&read(&parquet, "summary.json")).expect("summary.json");
    assert_eq!(
        summary["crossings"],
        serde_json::json!({"format": "parquet", "file": "crossings.parquet"})
    );
}

#[test]
fn crossings_parquet_has_the_same_bytes_for_any_thread_count() {
    let dir = tempfile::tempdir().expect("temp dir");
    let one = campus_lot(dir.path(), "one", "parquet", "1");
    let two = campus_lot(dir.path(), "two", "parquet", "2");
    let (a, b) = (
        std::fs::read(one.join("crossings.parquet")).expect("1 thread"),
        std::fs::read(two.join("crossings.parquet")).expect("2 threads"),
    );
    assert!(a == b, "crossings.parquet differs between 1 and 2 threads");
}

/// summary.json without the parts that differ between a run with crossings and one without.
fn year_of(summary: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(summary).expect("summary.json");
    let map = v.as_object_mut().expect("object");
    map.remove("timing");
    map.remove("crossings");
    v
}

#[test]
fn no_crossings_file_and_the_same_year() {
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = campus_lot(dir.path(), "csv", "csv", "2");
    let none = campus_lot(dir.path(), "none", "none", "2");
    let mut names: Vec<String> = std::fs::read_dir(&none)
        .expect("folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".bumpyield-output",
            "site_days.csv",
            "sites_yearly.csv",
            "summary.json"
        ]
    );
    for name in ["site_days.csv", "sites_yearly.csv"] {
        assert!(read(&csv, name) == read(&none, name), "{name} differs");
    }
    let (with, without) = (read(&csv, "summary.json"), read(&none, "summary.json"));
    assert_eq!(year_of(&with), year_of(&without));
    assert_eq!(
        crossings_of(&with),
        serde_json::json!({"format": "csv", "file": "crossings.csv"})
    );
    assert_eq!(
        crossings_of(&without),
        serde_json::json!({"format": "none"})
    );
}

/// summary.json's `crossings`.
fn crossings_of(summary: &str) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(summary).expect("summary.json");
    v["crossings"].clone()
}

/// Two sites, the second with an undamped harvester whose cover never settles: its site-days
/// fail while the first site's run.
const ONE_SITE_FAILS: &str = r#"
[scenario]
name = "t"
[calendar]
year = 2027
[designs.undamped]
base = "thesis"
f_p = 0.0
k_e = 0.0
k_t = 0.0
mmr = false
[[site]]
id = "a"
[[site]]
id = "b"
design = "undamped"
[[traffic]]
site = "a"
day_types = ["weekday"]
vehicles_per_day = 10
mix = { class-c = 1.0 }
speed = { mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }
[[traffic]]
site = "b"
day_types = ["weekday"]
vehicles_per_day = 3
mix = { class-c = 1.0 }
speed = { mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }
"#;

#[test]
fn a_failed_run_names_the_crossings_file_it_kept() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    std::fs::write(d.join("scenario.toml"), ONE_SITE_FAILS).expect("write");
    let run = bumpyield(d, &["run", ".", "--out", "out", "--crossings", "parquet"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("the crossings of the others are in out.partial/crossings.parquet"),
        "{}",
        run.stderr
    );
    assert!(!run.stderr.contains("crossings.csv"), "{}", run.stderr);
    let sites: Vec<String> = batches(&d.join("out.partial/crossings.parquet"))
        .iter()
        .flat_map(|b| {
            let column = b.column_by_name("site").expect("site").as_string::<i32>();
            column
                .iter()
                .map(|s| s.expect("a site").to_string())
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(
        !sites.is_empty() && sites.iter().all(|s| s == "a"),
        "{sites:?}"
    );

    let run = bumpyield(d, &["run", ".", "--out", "out", "--crossings", "none"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(run.stderr.contains("the errors are in"), "{}", run.stderr);
    assert!(!run.stderr.contains("crossings."), "{}", run.stderr);
    let partial = d.join("out.partial");
    assert!(partial.join("errors.txt").is_file());
    assert!(!partial.join("crossings.parquet").exists() && !partial.join("crossings.csv").exists());
}

#[test]
fn a_set_with_crossings_parquet_is_replaced_by_the_next_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    std::fs::write(
        d.join("scenario.toml"),
        ONE_SITE_FAILS.replace("design = \"undamped\"\n", ""),
    )
    .expect("write");
    for format in ["parquet", "csv"] {
        let run = bumpyield(d, &["run", ".", "--out", "out", "--crossings", format]);
        assert_eq!(run.code, 0, "{format}: {}", run.stderr);
    }
    assert!(d.join("out/crossings.csv").is_file());
    assert!(
        !d.join("out/crossings.parquet").exists(),
        "the earlier file survived"
    );
}
