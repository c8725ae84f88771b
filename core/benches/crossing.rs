//! Crossings per second: class-d at 5 mph, each tyre, one core and all cores, at the solver
//! tolerance whose energy is converged to 1e-4 (rtol 1e-4 gives about 2e-5, see the
//! `convergence` example). Run: `cargo bench -p bumpyield-core --bench crossing`.

use bumpyield_core::{
    simulate_crossing, CrossingOptions, HarvesterDesign, HarvesterState, Tyre, Vehicle,
};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rayon::prelude::*;
use std::hint::black_box;

const BATCH: usize = 256;

fn crossings(c: &mut Criterion) {
    let design = HarvesterDesign::thesis();
    let vehicle = Vehicle::named("class-d").expect("library vehicle");
    let start = HarvesterState::at_rest(&design);
    let options = CrossingOptions {
        rtol: 1e-4,
        ..CrossingOptions::default()
    };
    let speed = 5.0 * 0.44704;
    let mut group = c.benchmark_group("class-d 5 mph");
    group.throughput(Throughput::Elements(BATCH as u64));
    group.sample_size(20);
    for tyre in [Tyre::Disc, Tyre::Point] {
        let one = |_: usize| {
            simulate_crossing(&design, &vehicle, black_box(speed), tyre, &start, &options)
                .map(|r| r.energy_load_j)
                .unwrap_or(f64::NAN)
        };
        group.bench_function(format!("{} tyre, one core", tyre.name()), |b| {
            b.iter(|| (0..BATCH).map(one).sum::<f64>())
        });
        group.bench_function(
            format!(
                "{} tyre, all {} cores",
                tyre.name(),
                rayon::current_num_threads()
            ),
            |b| b.iter(|| (0..BATCH).into_par_iter().map(one).collect::<Vec<f64>>()),
        );
    }
    group.finish();
}

criterion_group!(benches, crossings);
criterion_main!(benches);
