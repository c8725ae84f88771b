//! Two cars over one harvester, the second arriving while the generator still spins down:
//! `cargo run --release --example two_cars`.

use bumpyield_core::{CrossingOptions, HarvesterDesign, SiteState, Tyre, Vehicle};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let car = Vehicle::named("class-d")?;
    let speed = 5.0 * 0.44704;
    let options = CrossingOptions::default();
    for gap_s in [0.5, 1.0, 2.0, 5.0, 30.0] {
        let mut site = SiteState::new(HarvesterDesign::thesis());
        let first = site.cross(0.0, &car, speed, Tyre::Disc, &options)?;
        let second = site.cross(first.clear_s + gap_s, &car, speed, Tyre::Disc, &options)?;
        println!(
            "gap {gap_s:>4} s after the first car cleared: first {:.1} J, second {:.1} J to the load (inherited {:.1} J of spin)",
            first.energy_load_j, second.energy_load_j, second.inherited_gen_j * HarvesterDesign::thesis().load_share()
        );
    }
    Ok(())
}
