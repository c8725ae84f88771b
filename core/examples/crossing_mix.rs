//! A fixed mix of crossings (four library vehicles, 2–5.6 m/s, disc tyre, rtol 1e-6 as `run`
//! uses), for comparing the solver's cost between versions where wall time is too noisy:
//!
//!     cargo build --release -p bumpyield-core --example crossing_mix
//!     valgrind --tool=callgrind target/release/examples/crossing_mix 20
//!
//! counts instructions (the same for the same binary and input, whatever else the machine does).
//! It prints the time and steps per crossing and a checksum of the results.

use bumpyield_core::{
    simulate_crossing, CrossingOptions, HarvesterDesign, HarvesterState, Tyre, Vehicle,
};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let per_vehicle: usize = match std::env::args().nth(1) {
        Some(n) => n.parse()?,
        None => 20,
    };
    let design = HarvesterDesign::thesis();
    let start = HarvesterState::at_rest(&design);
    let options = CrossingOptions {
        rtol: 1e-6,
        ..CrossingOptions::default()
    };
    let (mut checksum, mut steps, mut count) = (0.0, 0, 0);
    let clock = Instant::now();
    for name in ["class-c", "class-d", "class-e", "pickup"] {
        let vehicle = Vehicle::named(name)?;
        for i in 0..per_vehicle {
            let speed = 2.0 + (i % 10) as f64 * 0.4;
            let r = simulate_crossing(&design, &vehicle, speed, Tyre::Disc, &start, &options)?;
            checksum += r.energy_load_j + r.peak_body_accel_g;
            steps += r.solver.accepted_steps;
            count += 1;
        }
    }
    println!(
        "{count} crossings: {:.1} µs and {:.1} steps per crossing, checksum {checksum:.9}",
        clock.elapsed().as_secs_f64() * 1e6 / count as f64,
        steps as f64 / count as f64
    );
    Ok(())
}
