//! What a panel's budget of exact crossings buys: one panel of speeds built with the budgets a
//! run may give its rows over the inherited spin, each then serving the same street of
//! Poisson traffic (one vehicle, speeds uniform over the panel, each crossing starting with the
//! spin the one before left), with the share the table served and why the ODE served the rest:
//! `cargo run --release -p bumpyield-core --example table_budget -- [VEHICLE] [SPEED_MPS]
//! [VEHICLES_PER_DAY]` (defaults class-c, 4.0, 10000; thesis design, disc tyre, rtol 1e-6,
//! table_tol 1e-4, as a run's defaults).

use bumpyield_core::table::{panel_bounds, panel_of};
use bumpyield_core::{
    CrossingOptions, HarvesterDesign, Lookup, OdeReason, SiteState, TableInputs, Tyre, Vehicle,
};
use std::time::Instant;

/// The budgets src/batch/tables.rs gives rows over the spin, smallest to largest.
const BUDGETS: [usize; 5] = [8_000, 16_000, 32_000, 64_000, 128_000];
const ARRIVALS: usize = 4_000;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let vehicle = Vehicle::named(args.first().map_or("class-c", String::as_str))?;
    let speed: f64 = args.get(1).map_or(Ok(4.0), |s| s.parse())?;
    let per_day: f64 = args.get(2).map_or(Ok(10_000.0), |s| s.parse())?;
    let k = panel_of(speed).ok_or("SPEED_MPS: outside the table's 0.5–40 m/s")?;
    let (lo, hi) = panel_bounds(k);
    let inputs = TableInputs {
        design: HarvesterDesign::thesis(),
        vehicle,
        tyre: Tyre::Disc,
        options: CrossingOptions {
            rtol: 1e-6,
            ..CrossingOptions::default()
        },
        table_tol: 1e-4,
    };
    println!(
        "{} at {lo:.3}–{hi:.3} m/s, {per_day} vehicles a day (Poisson), {ARRIVALS} arrivals:",
        inputs.vehicle.name
    );
    for budget in BUDGETS {
        let started = Instant::now();
        let panel = inputs.build_panel(k, Some(budget))?;
        let build_s = started.elapsed().as_secs_f64();
        let mut ode = [0usize; OdeReason::ALL.len()];
        let mut site = SiteState::new(inputs.design.clone());
        let mut random = XorShift(0x9e37_79b9_7f4a_7c15);
        let mut t = 0.0;
        for _ in 0..ARRIVALS {
            t += -86_400.0 / per_day * (1.0 - random.next()).ln();
            let v = lo + (hi - lo) * random.next();
            let at = t.max(site.clear_s());
            let u0 = site.state_at(at)?.u;
            match panel.lookup(v, u0, &inputs.design) {
                Lookup::Served(c) => site.carry_tabulated(at, &c),
                Lookup::Exact(why) => {
                    ode[why.index()] += 1;
                    site.cross(at, &inputs.vehicle, v, inputs.tyre, &inputs.options)?;
                }
            }
        }
        let from_ode: usize = ode.iter().sum();
        let reasons: Vec<String> = OdeReason::ALL
            .iter()
            .zip(ode)
            .filter(|(_, n)| *n > 0)
            .map(|(why, n)| format!("{} {:.1} %", why.name(), percent(n)))
            .collect();
        println!(
            "  budget {budget:>7}: {:>7} exact crossings spent ({build_s:.1} s), the table served {:.1} %; the ODE: {}",
            panel.stats.exact_crossings,
            percent(ARRIVALS - from_ode),
            reasons.join(", ")
        );
    }
    Ok(())
}

fn percent(n: usize) -> f64 {
    100.0 * n as f64 / ARRIVALS as f64
}

/// A fixed-seed xorshift64: the same street for every budget.
struct XorShift(u64);

impl XorShift {
    /// Uniform on [0, 1).
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
