//! How a crossing's energy converges as the solver tolerance tightens, and what each
//! tolerance costs: `cargo run --release -p bumpyield-core --example convergence`.

use bumpyield_core::{
    simulate_crossing, CrossingOptions, HarvesterDesign, HarvesterState, Tyre, Vehicle,
};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let design = HarvesterDesign::thesis();
    let vehicle = Vehicle::named("class-d")?;
    let speed = 5.0 * 0.44704;
    let start = HarvesterState::at_rest(&design);
    for tyre in [Tyre::Disc, Tyre::Point] {
        let reference = simulate_crossing(
            &design,
            &vehicle,
            speed,
            tyre,
            &start,
            &CrossingOptions {
                rtol: 1e-12,
                ..Default::default()
            },
        )?;
        println!(
            "{} tyre, reference energy to load {:.6} J (rtol 1e-12)",
            tyre.name(),
            reference.energy_load_j
        );
        println!(
            "{:>8} {:>14} {:>12} {:>8} {:>8} {:>12}",
            "rtol", "energy (J)", "rel. error", "steps", "events", "µs/crossing"
        );
        for exp in 3..=10 {
            let options = CrossingOptions {
                rtol: 10f64.powi(-exp),
                ..Default::default()
            };
            let runs = 200;
            let clock = Instant::now();
            let mut out = None;
            for _ in 0..runs {
                out = Some(simulate_crossing(
                    &design, &vehicle, speed, tyre, &start, &options,
                )?);
            }
            let micros = clock.elapsed().as_secs_f64() * 1e6 / runs as f64;
            let out = out.ok_or("no run")?;
            let rel = (out.energy_load_j - reference.energy_load_j).abs() / reference.energy_load_j;
            println!(
                "{:>8.0e} {:>14.6} {:>12.2e} {:>8} {:>8} {:>12.1}",
                options.rtol,
                out.energy_load_j,
                rel,
                out.solver.accepted_steps,
                out.solver.events,
                micros
            );
        }
    }
    Ok(())
}
