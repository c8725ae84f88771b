//! A full year of the shipped campus lot, and the batch's overhead over bare crossings:
//! `cargo bench --bench run`. Compare "run, 1 thread" with "bare crossings, 1 thread" (same
//! crossings, same solver tolerance, measured side by side).

use bumpyield::batch::tables::Tables;
use bumpyield::batch::{self, on_threads, BatchSettings, CrossingRow};
use bumpyield::cancel::Cancel;
use bumpyield::scenario::Scenario;
use bumpyield::traffic::{materialize, TrafficPlan};
use bumpyield_core::{simulate_crossing, HarvesterState};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::path::Path;

/// The batch of a scenario's year on `threads` workers; every crossing goes to `each`.
fn run_batch(
    scenario: &Scenario,
    plan: &TrafficPlan,
    threads: Option<usize>,
    each: &mut (dyn FnMut(usize, &CrossingRow) + Send),
) {
    let design_of = |site: usize| scenario.site_design(site);
    let cancel = Cancel::default();
    // Every crossing from the ODE: this bench measures the batch around it.
    let tables = Tables::none("exact", 1e-4);
    let settings = BatchSettings {
        balance_tol: 1e-6,
        cancel: &cancel,
        progress: &|_| {},
        tables: &tables,
    };
    let units = batch::units(scenario);
    on_threads(threads, || {
        batch::run(
            scenario,
            plan,
            &units,
            &design_of,
            &settings,
            &mut |unit, outcome| {
                for row in &outcome.expect("every unit runs") {
                    each(unit.site, row);
                }
                Ok(())
            },
        )
    })
    .expect("threads")
    .expect("runs");
}

fn campus_lot(c: &mut Criterion) {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/campus-lot");
    let scenario = Scenario::load(&folder, None).expect("shipped scenario loads");
    let plan = materialize(&scenario, &Cancel::default()).expect("traffic");
    let design_of = |site: usize| scenario.site_design(site);
    let mut crossings: Vec<(usize, String, f64)> = Vec::new();
    run_batch(&scenario, &plan, Some(1), &mut |site, r| {
        crossings.push((site, r.vehicle.clone(), r.speed_mps))
    });
    let mut group = c.benchmark_group("campus-lot year");
    group.sample_size(10);
    group.throughput(Throughput::Elements(crossings.len() as u64));
    group.bench_function("run, all cores", |b| {
        b.iter(|| run_batch(&scenario, &plan, None, &mut |_, _| {}))
    });
    group.bench_function("run, 1 thread", |b| {
        b.iter(|| run_batch(&scenario, &plan, Some(1), &mut |_, _| {}))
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
