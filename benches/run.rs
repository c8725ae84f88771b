//! A full year of the shipped campus lot, and the batch's overhead over bare crossings:
//! `cargo bench --bench run`. Compare "run, 1 thread" with "bare crossings, 1 thread" (same
//! crossings, same solver tolerance, measured side by side).

use bumpyield::run::run_batch;
use bumpyield::scenario::Scenario;
use bumpyield_core::{simulate_crossing, HarvesterState};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::path::Path;

fn campus_lot(c: &mut Criterion) {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/campus-lot");
    let scenario = Scenario::load(&folder, None).expect("shipped scenario loads");
    let design_of = |site: usize| scenario.designs[&scenario.sites[site].design].clone();
    let first = run_batch(&scenario, Some(1), &design_of).expect("runs");
    let crossings: Vec<(usize, String, f64)> = first
        .units
        .iter()
        .zip(&first.rows)
        .flat_map(|(u, rows)| {
            rows.iter()
                .map(move |r| (u.site, r.vehicle.clone(), r.speed_mps))
        })
        .collect();
    let mut group = c.benchmark_group("campus-lot year");
    group.sample_size(10);
    group.throughput(Throughput::Elements(crossings.len() as u64));
    group.bench_function("run, all cores", |b| {
        b.iter(|| run_batch(&scenario, None, &design_of).expect("runs"))
    });
    group.bench_function("run, 1 thread", |b| {
        b.iter(|| run_batch(&scenario, Some(1), &design_of).expect("runs"))
    });
    group.bench_function("bare crossings, 1 thread", |b| {
        b.iter(|| {
            crossings
                .iter()
                .map(|(site, vehicle, speed)| {
                    let design = design_of(*site);
                    let start = HarvesterState::at_rest(&design);
                    let s = &scenario.sites[*site];
                    simulate_crossing(
                        &design,
                        &scenario.vehicles[vehicle],
                        *speed,
                        s.tyre,
                        &start,
                        &scenario.options,
                    )
                    .map(|r| r.energy_load_j)
                    .unwrap_or(f64::NAN)
                })
                .sum::<f64>()
        })
    });
    group.finish();
}

criterion_group!(benches, campus_lot);
criterion_main!(benches);
