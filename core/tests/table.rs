//! The crossing table against exact crossings (module `table`, issue #14).

use bumpyield_core::table::{panel_bounds, panel_of, panels, MAX_TABLE_U0};
use bumpyield_core::{
    CrossingOptions, HarvesterDesign, Lookup, OdeReason, Panel, TableInputs, Tyre, Vehicle,
    VEHICLE_NAMES,
};
use proptest::prelude::*;

const TABLE_TOL: f64 = 1e-4;
/// The least a run lets rows over the spin spend (src/batch/tables.rs).
const SPIN_BUDGET: usize = 8_000;

fn inputs(vehicle: &str, design: &str, tyre: Tyre) -> TableInputs {
    TableInputs {
        design: HarvesterDesign::named(design).expect("library design"),
        vehicle: Vehicle::named(vehicle).expect("library vehicle"),
        tyre,
        options: CrossingOptions {
            rtol: 1e-6,
            ..CrossingOptions::default()
        },
        table_tol: TABLE_TOL,
    }
}

/// The table's figures against the exact crossing's: energies and tyre work within table_tol,
/// peaks (ISO 2631-1 comfort figures among them) within 10 × table_tol, the bottoming-out
/// flag equal.
fn assert_close(inputs: &TableInputs, panel: &Panel, speed: f64, u0: f64) -> bool {
    let Lookup::Served(t) = panel.lookup(speed, u0, &inputs.design) else {
        return false;
    };
    let r = inputs.exact(speed, u0).expect("exact crossing");
    let rel = |got: f64, exact: f64, floor: f64| (got - exact).abs() / exact.abs().max(floor);
    let what = format!("{:?} at {speed} m/s, u0 = {u0} m/s", inputs.vehicle.name);
    assert_eq!(t.bottomed_out, r.bottomed_out, "bottoming out, {what}");
    for (name, got, exact, tol) in [
        ("energy", t.energy_gen_j, r.energy_gen_j, TABLE_TOL),
        ("tyre work", t.tyre_work_j, r.tyre_work_j, TABLE_TOL),
        (
            "peak power",
            t.peak_power_gen_w,
            r.peak_power_gen_w,
            10.0 * TABLE_TOL,
        ),
        ("stroke", t.max_stroke_m, r.max_stroke_m, 10.0 * TABLE_TOL),
        (
            "body accel",
            t.peak_body_accel_g,
            r.peak_body_accel_g,
            10.0 * TABLE_TOL,
        ),
        ("Wk peak", t.wk_peak_ms2, r.wk_peak_ms2, 10.0 * TABLE_TOL),
        ("MTVV", t.mtvv_ms2, r.mtvv_ms2, 10.0 * TABLE_TOL),
        ("VDV", t.vdv_ms175, r.vdv_ms175, 10.0 * TABLE_TOL),
    ] {
        let e = rel(got, exact, 1e-3);
        assert!(e <= tol, "{name}: {got} vs {exact} ({e:.2e}), {what}");
    }
    true
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Every library vehicle × both tyres × thesis / thesis-direct, a random panel within
    /// 1–20 mph, random speeds and inherited generator speeds in it.
    #[test]
    fn the_table_is_within_table_tol_of_exact_crossings(
        vehicle in 0..VEHICLE_NAMES.len(),
        direct in any::<bool>(),
        point in any::<bool>(),
        speed in 0.45_f64..8.9,
        points in proptest::collection::vec((0.0_f64..1.0, 0.0_f64..1.0), 8),
    ) {
        let design = if direct { "thesis-direct" } else { "thesis" };
        let tyre = if point { Tyre::Point } else { Tyre::Disc };
        let inputs = inputs(VEHICLE_NAMES[vehicle], design, tyre);
        let k = panel_of(speed.max(0.5)).expect("in range");
        let panel = inputs.build_panel(k, Some(SPIN_BUDGET)).expect("panel");
        let (lo, hi) = panel_bounds(k);
        for (a, b) in points {
            // Half the arrivals from rest, half with the generator still spinning (up to the
            // 0.6 m/s a car leaves it at: every u0 here is a real spin).
            let u0 = if direct || a < 0.5 { 0.0 } else { 0.6 * b };
            assert_close(&inputs, &panel, lo + (hi - lo) * a, u0);
        }
    }
}

/// The table serves crossings (one that served none would pass the test above): every
/// crossing from rest of a car at the thesis' speed, and some with the generator spinning.
#[test]
fn the_table_serves_a_cars_crossings() {
    let inputs = inputs("class-d", "thesis", Tyre::Disc);
    let k = panel_of(2.2352).expect("in range");
    let panel = inputs.build_panel(k, Some(SPIN_BUDGET)).expect("panel");
    let (lo, hi) = panel_bounds(k);
    let at = |i: usize| lo + (hi - lo) * (i as f64 + 0.5) / 20.0;
    let from_rest = (0..20)
        .filter(|&i| assert_close(&inputs, &panel, at(i), 0.0))
        .count();
    let spinning = (0..20)
        .filter(|&i| assert_close(&inputs, &panel, at(i), 0.02 * (i + 1) as f64))
        .count();
    assert_eq!(from_rest, 20);
    assert!(spinning > 0, "no crossing with a spinning generator served");
    // A spin above the top row runs the ODE, and says so.
    assert_eq!(
        panel.lookup(at(10), 2.0 * MAX_TABLE_U0, &inputs.design),
        Lookup::Exact(OdeReason::SpinAboveTable)
    );
}

/// A panel built from rest alone serves crossings from rest and sends a spinning generator to
/// the ODE, saying why.
#[test]
fn a_panel_from_rest_sends_a_spinning_generator_to_the_ode() {
    let inputs = inputs("class-c", "thesis", Tyre::Disc);
    let k = panel_of(4.0).expect("in range");
    let panel = inputs.build_panel(k, None).expect("panel");
    let (lo, hi) = panel_bounds(k);
    let speed = 0.5 * (lo + hi);
    assert!(assert_close(&inputs, &panel, speed, 0.0));
    assert_eq!(
        panel.lookup(speed, 0.3, &inputs.design),
        Lookup::Exact(OdeReason::NoSpinRows)
    );
}

/// Right at the onset of bottoming out (found here by bisection on exact crossings), the
/// table's flag is the exact one on either side, or the ODE serves.
#[test]
fn the_bottoming_threshold_is_exact() {
    let inputs = inputs("class-c", "thesis", Tyre::Disc);
    let bottoms = |v: f64| inputs.exact(v, 0.0).expect("exact").bottomed_out;
    // class-c bottoms out at 5 mph (2.24 m/s) but not at 4 m/s, from rest.
    let (mut a, mut b) = (2.24, 4.0);
    assert!(bottoms(a) && !bottoms(b), "the bracket holds the onset");
    while b - a > 1e-9 {
        let mid = 0.5 * (a + b);
        if bottoms(mid) {
            a = mid;
        } else {
            b = mid;
        }
    }
    let panel = inputs
        .build_panel(panel_of(a).expect("in range"), None)
        .expect("panel");
    for speed in [a - 1e-6, a, b, b + 1e-6] {
        if let Lookup::Served(t) = panel.lookup(speed, 0.0, &inputs.design) {
            assert_eq!(t.bottomed_out, bottoms(speed), "at {speed} m/s");
        }
    }
}

/// The same panel whichever number of threads built it.
#[test]
fn a_panel_does_not_depend_on_the_thread_count() {
    let inputs = inputs("pickup", "thesis", Tyre::Disc);
    let k = panel_of(2.2).expect("in range");
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| inputs.build_panel(k, Some(SPIN_BUDGET)).expect("panel"))
    };
    assert_eq!(on(1), on(2));
}

#[test]
fn panels_cover_the_crossing_range_without_gaps() {
    assert_eq!(panel_bounds(0).0, 0.5);
    assert_eq!(panel_bounds(panels() - 1).1, 40.0);
    for k in 1..panels() {
        assert_eq!(panel_bounds(k - 1).1, panel_bounds(k).0);
    }
    for k in 0..panels() {
        let (lo, hi) = panel_bounds(k);
        assert_eq!(panel_of(lo), Some(k), "{lo}");
        assert_eq!(panel_of(0.5 * (lo + hi)), Some(k));
    }
    assert_eq!(panel_of(40.0), Some(panels() - 1));
    assert_eq!(panel_of(0.49), None);
    assert_eq!(panel_of(40.01), None);
}
