//! docs/model.md §8: values from an independent implementation of docs/model.md, to 0.1 % in energy.

use bumpyield_core::{
    simulate_crossing, CrossingOptions, HarvesterDesign, HarvesterState, Tyre, Vehicle,
};

struct Reference {
    vehicle: &'static str,
    speed_mps: f64,
    tyre: Tyre,
    mmr: bool,
    energy_load_j: f64,
    energy_gen_j: f64,
    peak_power_gen_w: f64,
    impact_loss_j: f64,
    tyre_work_j: f64,
    peak_body_accel_g: f64,
}

const MPH: f64 = 0.44704;

fn references() -> [Reference; 4] {
    [
        Reference {
            vehicle: "class-d",
            speed_mps: 5.0 * MPH,
            tyre: Tyre::Disc,
            mmr: true,
            energy_load_j: 588.21,
            energy_gen_j: 645.32,
            peak_power_gen_w: 436.4,
            impact_loss_j: 278.5,
            tyre_work_j: 923.8,
            peak_body_accel_g: 0.254,
        },
        Reference {
            vehicle: "class-d",
            speed_mps: 5.0 * MPH,
            tyre: Tyre::Point,
            mmr: true,
            energy_load_j: 577.78,
            energy_gen_j: 633.87,
            peak_power_gen_w: 431.3,
            impact_loss_j: 296.6,
            tyre_work_j: 930.5,
            peak_body_accel_g: 0.300,
        },
        Reference {
            vehicle: "thesis-quarter",
            speed_mps: 0.894,
            tyre: Tyre::Point,
            mmr: true,
            energy_load_j: 302.43,
            energy_gen_j: 331.79,
            peak_power_gen_w: 378.1,
            impact_loss_j: 80.8,
            tyre_work_j: 412.6,
            peak_body_accel_g: 0.353,
        },
        Reference {
            vehicle: "thesis-quarter",
            speed_mps: 0.894,
            tyre: Tyre::Point,
            mmr: false,
            energy_load_j: 24.69,
            energy_gen_j: 27.09,
            peak_power_gen_w: 378.1,
            impact_loss_j: 429.2,
            tyre_work_j: 456.3,
            peak_body_accel_g: 0.354,
        },
    ]
}

fn close(name: &str, case: &str, got: f64, want: f64, rel: f64) -> Option<String> {
    let err = (got - want).abs() / want.abs();
    (err > rel).then(|| {
        format!(
            "{case}: {name} = {got:.3}, reference {want} ({:.3} %)",
            err * 100.0
        )
    })
}

#[test]
fn crossings_match_the_independent_implementation() {
    let options = CrossingOptions {
        rtol: 1e-10,
        ..CrossingOptions::default()
    };
    let mut failures = Vec::new();
    for r in references() {
        let design = HarvesterDesign {
            mmr: r.mmr,
            ..HarvesterDesign::thesis()
        };
        let vehicle = Vehicle::named(r.vehicle).expect("library vehicle");
        let start = HarvesterState::at_rest(&design);
        let out = simulate_crossing(&design, &vehicle, r.speed_mps, r.tyre, &start, &options)
            .expect("crossing runs");
        let case = format!(
            "{} {:.3} m/s {:?} mmr={}",
            r.vehicle, r.speed_mps, r.tyre, r.mmr
        );
        println!(
            "{case}: load {:.2} gen {:.2} peak {:.1} impact {:.1} tyre {:.1} accel {:.3} stroke {:.4} residual {:e} steps {} events {}",
            out.energy_load_j,
            out.energy_gen_j,
            out.peak_power_gen_w,
            out.impact_loss_j,
            out.tyre_work_j,
            out.peak_body_accel_g,
            out.max_stroke_m,
            out.balance_residual_j,
            out.solver.accepted_steps,
            out.solver.events
        );
        failures.extend(close(
            "energy to load",
            &case,
            out.energy_load_j,
            r.energy_load_j,
            1e-3,
        ));
        failures.extend(close(
            "energy generated",
            &case,
            out.energy_gen_j,
            r.energy_gen_j,
            1e-3,
        ));
        failures.extend(close(
            "tyre work",
            &case,
            out.tyre_work_j,
            r.tyre_work_j,
            1e-3,
        ));
        failures.extend(close(
            "impact loss",
            &case,
            out.impact_loss_j,
            r.impact_loss_j,
            2e-3,
        ));
        failures.extend(close(
            "peak generated power",
            &case,
            out.peak_power_gen_w,
            r.peak_power_gen_w,
            2e-3,
        ));
        failures.extend(close(
            "peak body accel",
            &case,
            out.peak_body_accel_g,
            r.peak_body_accel_g,
            5e-3,
        ));
        if !(out.bottomed_out && (out.max_stroke_m - design.s_max).abs() < 1e-12) {
            failures.push(format!(
                "{case}: expected to bottom out, max stroke {}",
                out.max_stroke_m
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
