//! A SUMO user's own scenario, Bologna's Pasubio peak hour (`scenarios/bologna-pasubio`, its
//! `run.sumocfg` as published), run by bumpyield against SUMO alone on the same configuration,
//! measured side by side in one run. Pin to one core, as docs/sumo-notes.md says:
//!
//!     SUMO_HOME=... taskset -c 0 cargo bench --bench pasubio_overhead
//!
//! "sumo alone" is `sumo -c run.sumocfg` (its own detectors, tripinfo and log written, no step
//! log); "sumo-output" and "traci" are bumpyield's traffic stage and batch with that source:
//! SUMO run with the configuration's files and options plus bumpyield's loops at the four sites,
//! the crossings read and every crossing simulated (no output files written). The ratios to
//! "sumo alone" are bumpyield's overheads (the goals: 1.05 and 1.15).

use bumpyield::batch::tables::{TableSettings, Tables};
use bumpyield::batch::{self, BatchSettings};
use bumpyield::cancel::Cancel;
use bumpyield::scenario::Scenario;
use bumpyield::traffic::materialize;
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::{Path, PathBuf};

/// The shipped scenario copied into `dir` with `source`.
fn copy(dir: &Path, source: &str) -> PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/bologna-pasubio");
    let folder = dir.join(source);
    std::fs::create_dir_all(folder.join("sumo")).expect("folder");
    for entry in std::fs::read_dir(shipped.join("sumo")).expect("sumo files") {
        let path = entry.expect("entry").path();
        std::fs::copy(
            &path,
            folder.join("sumo").join(path.file_name().expect("name")),
        )
        .expect("copy");
    }
    let text = std::fs::read_to_string(shipped.join("scenario.toml")).expect("scenario");
    let text = text.replace(
        "day_types = [\"weekday\"]\n",
        &format!("day_types = [\"weekday\"]\nsource = \"{source}\"\n"),
    );
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    folder
}

/// Bumpyield's traffic stage and batch for the scenario: the number of crossings.
fn harvest(scenario: &Scenario) -> usize {
    let cancel = Cancel::default();
    let plan = materialize(scenario, &cancel).expect("traffic");
    assert!(plan.failed_runs.is_empty(), "{:?}", plan.failed_runs);
    let design_of = |site: usize| scenario.site_design(site);
    let units = batch::units(scenario);
    // The crossing tables a run would build for this traffic.
    let table_settings = TableSettings {
        table_tol: scenario.table_tol,
        cache: None,
        balance_tol: 1e-5,
        cancel: &cancel,
    };
    let tables =
        Tables::build(scenario, &plan, &units, &design_of, &table_settings).expect("tables");
    let settings = BatchSettings {
        balance_tol: 1e-5,
        cancel: &cancel,
        progress: &|_| {},
        tables: &tables,
    };
    let mut crossings = 0;
    batch::run(
        scenario,
        &plan,
        &units,
        &design_of,
        &settings,
        &mut |_, outcome| {
            crossings += outcome.expect("every unit runs").len();
            Ok(())
        },
    )
    .expect("batch");
    crossings
}

fn overhead(c: &mut Criterion) {
    let Ok(sumo) = sumo_bridge::sumo::sumo_binary() else {
        eprintln!("!!! pasubio_overhead needs SUMO: run it with `cargo xtask bench --bench pasubio_overhead`");
        return;
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let alone = copy(dir.path(), "alone");
    let scenarios: Vec<(&str, Scenario)> = ["sumo-output", "traci"]
        .into_iter()
        .map(|s| {
            (
                s,
                Scenario::load(&copy(dir.path(), s), None).expect("loads"),
            )
        })
        .collect();
    let mut group = c.benchmark_group("bologna-pasubio peak hour");
    group.sample_size(10);
    group.bench_function("sumo alone", |b| {
        b.iter(|| {
            let status = std::process::Command::new(&sumo)
                .args(["-c", "run.sumocfg", "--no-warnings"])
                .current_dir(alone.join("sumo"))
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .status()
                .expect("sumo runs");
            assert!(status.success());
        })
    });
    for (source, scenario) in &scenarios {
        group.bench_function(*source, |b| b.iter(|| harvest(scenario)));
    }
    group.finish();
}

criterion_group!(benches, overhead);
criterion_main!(benches);
