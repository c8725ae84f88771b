//! Physics checks of the crossing model: energy balance, closed-form cases, convergence,
//! carried state, and the thesis behaviours of docs/model.md §7.

use bumpyield_core::{
    simulate_crossing, simulate_crossing_observed, Axle, CoreError, CrossingObserver,
    CrossingOptions, CrossingResult, CrossingSample, HarvesterDesign, HarvesterMode,
    HarvesterState, Profile, SiteState, Tyre, Vehicle, G, VEHICLE_NAMES,
};

const MPH: f64 = 0.44704;

fn cross(design: &HarvesterDesign, vehicle: &str, speed: f64, tyre: Tyre) -> CrossingResult {
    let vehicle = Vehicle::named(vehicle).expect("library vehicle");
    let start = HarvesterState::at_rest(design);
    simulate_crossing(
        design,
        &vehicle,
        speed,
        tyre,
        &start,
        &CrossingOptions::default(),
    )
    .expect("crossing runs")
}

#[test]
fn energy_balance_closes_for_every_library_vehicle() {
    let mut worst = (0.0, String::new());
    for name in VEHICLE_NAMES {
        for speed in [0.5, 2.0, 5.0, 10.0] {
            for tyre in [Tyre::Disc, Tyre::Point] {
                for mmr in [true, false] {
                    let design = HarvesterDesign {
                        mmr,
                        ..HarvesterDesign::thesis()
                    };
                    let r = cross(&design, name, speed, tyre);
                    let rel = r.balance_residual_j.abs() / r.tyre_work_j.abs().max(1.0);
                    if rel > worst.0 {
                        worst = (rel, format!("{name} {speed} m/s {tyre:?} mmr={mmr}"));
                    }
                    assert!(
                        r.energy_load_j >= 0.0
                            && r.energy_load_j <= r.tyre_work_j + r.gravity_work_j
                    );
                }
            }
        }
    }
    assert!(
        worst.0 < 1e-6,
        "worst balance residual {:e} at {}",
        worst.0,
        worst.1
    );
}

#[test]
fn grazing_clutch_engagement_after_bottoming_out_keeps_the_balance() {
    // class-c just above 2.527 m/s at rtol 1e-6: after the front axle's bottom-out the rising
    // cover's speed only grazes the spinning generator's (u + v dips to about -4e-4 m/s between
    // two probes of one step) before the tyre leaves the cover in that same step. That clutch
    // engagement must be located where it happens, not at the tyre event, where snapping u up
    // to -v made up to 0.2 J that went on to the load.
    let design = HarvesterDesign::thesis();
    let vehicle = Vehicle::named("class-c").expect("library vehicle");
    let start = HarvesterState::at_rest(&design);
    for speed in [2.527372909496469, 2.5275, 2.5278162700850713] {
        let run = |rtol| {
            let options = CrossingOptions {
                rtol,
                ..CrossingOptions::default()
            };
            simulate_crossing(&design, &vehicle, speed, Tyre::Disc, &start, &options)
                .expect("crossing runs")
        };
        let (loose, tight) = (run(1e-6), run(1e-9));
        assert!(loose.bottomed_out);
        let rel = loose.balance_residual_j.abs() / loose.tyre_work_j;
        assert!(
            rel < 1e-6,
            "{speed} m/s: balance residual {rel:e} of the tyre work"
        );
        let gap = (loose.energy_load_j - tight.energy_load_j).abs() / tight.energy_load_j;
        assert!(
            gap < 1e-6,
            "{speed} m/s: energy to the load {gap:e} off rtol 1e-9"
        );
    }
}

#[test]
fn a_cover_let_go_at_the_top_as_the_force_turns_back_up_stays_on_its_stop() {
    // A motorcycle at 1.662 m/s, rtol 1e-6, finding the generator spinning at about 1 mm/s:
    // the pin lets the cover go at the top, and 12 µs later, before it has moved, the tyre
    // rolls off onto the road and the net force turns back up. The cover sat a rounding above
    // the stop (s = -5e-14 m) with the stop's guard below zero, rose 2.9 mm past the stop
    // unseen, and the impact that put it back booked 0.98 J that never was (3 % of the cover
    // work). The city-year benchmark met it 11 times in 80 M crossings.
    let design = HarvesterDesign::thesis();
    let vehicle = Vehicle::named("motorcycle").expect("library vehicle");
    let options = CrossingOptions {
        rtol: 1e-6,
        ..CrossingOptions::default()
    };
    let run = |u0: f64| {
        let mut start = HarvesterState::at_rest(&design);
        start.u = u0;
        simulate_crossing(&design, &vehicle, 1.662, Tyre::Disc, &start, &options)
            .expect("crossing runs")
    };
    let outside = run(0.0008);
    for u0 in [0.0009, 0.0012, 0.0016] {
        let r = run(u0);
        let rel = r.balance_residual_j.abs() / (r.tyre_work_j + r.gravity_work_j).abs();
        assert!(
            rel < 1e-6,
            "u0 {u0}: balance residual {rel:e} of the cover work"
        );
        let jump = (r.impact_loss_j - outside.impact_loss_j).abs();
        assert!(
            jump < 0.05,
            "u0 {u0}: impact loss {jump} J off u0 = 0.0008's"
        );
    }
}

#[test]
fn exact_flat_road_stretches_agree_with_integrating_them() {
    // Between axles and after the last one the vehicle is advanced by its matrix exponential;
    // integrating those stretches numerically instead must give the same crossing.
    let design = HarvesterDesign::thesis();
    let start = HarvesterState::at_rest(&design);
    for name in VEHICLE_NAMES {
        let vehicle = Vehicle::named(name).expect("library vehicle");
        for speed in [1.0, 3.0, 8.0] {
            for tyre in [Tyre::Disc, Tyre::Point] {
                let run = |exact_flat_road| {
                    let options = CrossingOptions {
                        exact_flat_road,
                        ..CrossingOptions::default()
                    };
                    simulate_crossing(&design, &vehicle, speed, tyre, &start, &options)
                        .expect("crossing runs")
                };
                let (exact, numeric) = (run(true), run(false));
                let case = format!("{name} {speed} m/s {tyre:?}");
                assert!(exact.solver.exact_stretches > 0, "{case}: no exact stretch");
                assert_eq!(numeric.solver.exact_stretches, 0);
                let close = |a: f64, b: f64, rel: f64| (a - b).abs() <= rel * b.abs().max(1e-9);
                assert!(
                    close(exact.energy_load_j, numeric.energy_load_j, 1e-6),
                    "{case}: {} vs {} J",
                    exact.energy_load_j,
                    numeric.energy_load_j
                );
                assert!(close(exact.duration_s, numeric.duration_s, 1e-12), "{case}");
                assert!(
                    close(exact.peak_body_accel_g, numeric.peak_body_accel_g, 2e-3),
                    "{case}: peak {} vs {} g",
                    exact.peak_body_accel_g,
                    numeric.peak_body_accel_g
                );
                for (a, b) in exact
                    .peak_tyre_force_n
                    .iter()
                    .zip(&numeric.peak_tyre_force_n)
                {
                    assert!(close(*a, *b, 2e-3), "{case}: tyre peak {a} vs {b} N");
                }
                assert_eq!(exact.liftoff, numeric.liftoff, "{case}");
                // The seat's signal: Hermite between exact nodes vs the solver's extension.
                for (what, a, b) in [
                    ("Wk peak", exact.wk_peak_ms2, numeric.wk_peak_ms2),
                    ("MTVV", exact.mtvv_ms2, numeric.mtvv_ms2),
                    ("VDV", exact.vdv_ms175, numeric.vdv_ms175),
                ] {
                    assert!(a > 0.0 && close(a, b, 2e-3), "{case}: {what} {a} vs {b}");
                }
            }
        }
    }
}

/// A harvester no vehicle can move: a preload far above any wheel load.
fn immovable() -> HarvesterDesign {
    HarvesterDesign {
        f_p: 1e7,
        ..HarvesterDesign::thesis()
    }
}

#[test]
fn spinning_generator_decays_freely_as_in_closed_form() {
    let design = immovable();
    let u0 = 1.0;
    let start = HarvesterState {
        s: 0.0,
        v: 0.0,
        u: u0,
        mode: HarvesterMode::PinnedTop,
    };
    let vehicle = Vehicle::named("class-d").expect("library vehicle");
    let r = simulate_crossing(
        &design,
        &vehicle,
        3.0,
        Tyre::Disc,
        &start,
        &CrossingOptions::default(),
    )
    .expect("crossing runs");
    let lambda = design.electrical_damping() / design.generator_mass();
    let expected_u = u0 * (-lambda * r.duration_s).exp();
    assert!(
        (r.end_state.u - expected_u).abs() < 1e-8 * u0,
        "{} vs {expected_u}",
        r.end_state.u
    );
    // The vehicle added nothing: what was generated is exactly what the harvester held.
    assert!(r.tyre_work_j == 0.0);
    assert!(r.energy_gen_j.abs() < 1e-7, "{}", r.energy_gen_j);
    assert!((r.inherited_gen_j - 0.5 * design.generator_mass() * u0 * u0).abs() < 1e-9);
}

/// The cover released from s_max with the generator at rest: clutch 2 engages at once and
/// cover and generator move as one damped oscillator, M·s̈ + C_e·ṡ + k_b·s = −(f_p − m_b·g),
/// until the top stop. Closed form: the damped oscillator's trajectory.
#[test]
fn cover_released_from_bottom_stop_matches_closed_form() {
    let design = HarvesterDesign::thesis();
    let light = Vehicle {
        name: "feather".into(),
        m_s: 10.0,
        i_y: 0.0,
        r_w: 0.3,
        driver_x: 0.0,
        axles: vec![Axle {
            a: 0.0,
            m_u: 5.0,
            k_s: 5_000.0,
            c_s: 100.0,
            k_t: 100_000.0,
            c_t: 0.0,
        }],
    };
    let start = HarvesterState {
        s: design.s_max,
        v: 0.0,
        u: 0.0,
        mode: HarvesterMode::PinnedBottom,
    };
    // Slow enough that the cover is back at the top stop before the wheel can reach it.
    let r = simulate_crossing(
        &design,
        &light,
        0.1,
        Tyre::Disc,
        &start,
        &CrossingOptions::default(),
    )
    .expect("crossing runs");
    assert!(
        r.tyre_work_j.abs() < 1e-9,
        "the feather must not move the cover: {}",
        r.tyre_work_j
    );

    let (mc, me, c, k) = (
        design.cover_mass(),
        design.generator_mass(),
        design.electrical_damping(),
        design.k_b,
    );
    let m = mc + me;
    let s_eq = (design.m_b * G - design.f_p) / k; // negative: the equilibrium lies above the top stop
    let (zeta, w0) = (c / (2.0 * (k * m).sqrt()), (k / m).sqrt());
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let a0 = design.s_max - s_eq;
    let s_of = |t: f64| {
        s_eq + a0 * (-zeta * w0 * t).exp() * ((wd * t).cos() + zeta * w0 / wd * (wd * t).sin())
    };
    let v_of = |t: f64| -a0 * (-zeta * w0 * t).exp() * (w0 * w0 / wd) * (wd * t).sin();
    let (mut lo, mut hi) = (0.0, std::f64::consts::PI / wd);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if s_of(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let v_top = v_of(0.5 * (lo + hi));
    let stored =
        (design.f_p - design.m_b * G) * design.s_max + 0.5 * k * design.s_max * design.s_max;
    let impact = 0.5 * mc * v_top * v_top;
    assert!(
        (r.impact_loss_j - impact).abs() < 1e-6 * stored,
        "impact {} vs {impact}",
        r.impact_loss_j
    );
    assert!(
        (r.energy_gen_j - (stored - impact)).abs() < 1e-6 * stored,
        "gen {} vs {}",
        r.energy_gen_j,
        stored - impact
    );
    assert!((r.gravity_work_j + design.m_b * G * design.s_max).abs() < 1e-9);
}

#[test]
fn vehicle_on_a_flat_road_stays_at_rest() {
    // A bump of 0.1 µm that the preload holds: the road is flat for the vehicle.
    let design = HarvesterDesign {
        s_max: 5e-8,
        profile: Profile::FlatTop {
            h: 1e-7,
            l1: 0.1,
            l2: 0.1,
            l3: 0.1,
        },
        ..immovable()
    };
    for name in ["class-d", "class-f", "thesis-quarter"] {
        let vehicle = Vehicle::named(name).expect("library vehicle");
        let r = cross(&design, name, 5.0, Tyre::Disc);
        assert!(
            r.peak_body_accel_g < 1e-5,
            "{name}: {}",
            r.peak_body_accel_g
        );
        for (peak, w) in r.peak_tyre_force_n.iter().zip(vehicle.static_tyre_loads()) {
            assert!(
                (peak - w).abs() < 1e-3 * w,
                "{name}: tyre force {peak} vs static {w}"
            );
        }
        assert!(r.energy_gen_j == 0.0 && r.max_stroke_m == 0.0);
    }
}

#[test]
fn energy_converges_as_the_tolerance_tightens() {
    let design = HarvesterDesign::thesis();
    let vehicle = Vehicle::named("class-d").expect("library vehicle");
    let start = HarvesterState::at_rest(&design);
    for tyre in [Tyre::Disc, Tyre::Point] {
        let energy = |rtol: f64| {
            simulate_crossing(
                &design,
                &vehicle,
                5.0 * MPH,
                tyre,
                &start,
                &CrossingOptions {
                    rtol,
                    ..Default::default()
                },
            )
            .expect("crossing runs")
            .energy_load_j
        };
        let reference = energy(1e-12);
        let errors: Vec<f64> = [1e-4, 1e-6, 1e-8]
            .iter()
            .map(|&t| (energy(t) - reference).abs() / reference)
            .collect();
        assert!(
            errors[0] < 1e-4,
            "{tyre:?}: rtol 1e-4 gives {:e}",
            errors[0]
        );
        assert!(
            errors[1] < errors[0] && errors[2] < 1e-7,
            "{tyre:?}: {errors:?}"
        );
    }
}

#[test]
fn second_car_depends_on_the_carried_state_and_not_after_a_long_gap() {
    let design = HarvesterDesign::thesis();
    let car = Vehicle::named("class-d").expect("library vehicle");
    let options = CrossingOptions::default();
    let alone = cross(&design, "class-d", 5.0 * MPH, Tyre::Disc);

    let mut site = SiteState::new(design.clone());
    let first = site
        .cross(0.0, &car, 5.0 * MPH, Tyre::Disc, &options)
        .expect("first car");
    assert_eq!(first.energy_gen_j, alone.energy_gen_j);
    let second = site
        .cross(first.clear_s + 1.0, &car, 5.0 * MPH, Tyre::Disc, &options)
        .expect("second car");
    assert!(
        second.inherited_gen_j > 1.0,
        "the generator still spins: {}",
        second.inherited_gen_j
    );
    assert!(
        (second.energy_gen_j - alone.energy_gen_j).abs() > 1.0,
        "{} vs {}",
        second.energy_gen_j,
        alone.energy_gen_j
    );
    // Before the first car has cleared the harvester, the second cannot arrive.
    let mut busy = SiteState::new(design.clone());
    let first = busy
        .cross(0.0, &car, 5.0 * MPH, Tyre::Disc, &options)
        .expect("first car");
    assert!(busy
        .cross(first.clear_s * 0.5, &car, 5.0 * MPH, Tyre::Disc, &options)
        .is_err());

    let mut quiet = SiteState::new(design);
    let first = quiet
        .cross(0.0, &car, 5.0 * MPH, Tyre::Disc, &options)
        .expect("first car");
    let later = quiet
        .cross(
            first.duration_s + 100.0,
            &car,
            5.0 * MPH,
            Tyre::Disc,
            &options,
        )
        .expect("second car");
    assert!((later.energy_gen_j - alone.energy_gen_j).abs() < 1e-9 * alone.energy_gen_j);
}

#[test]
fn mmr_harvests_far_more_than_direct_drive() {
    // docs/model.md §7: the thesis reports 3-5x; with ideal stops direct drive loses the generator's
    // kinetic energy at every impact, so the ratio here is far larger (measured: 12.3x at 2 mph).
    let mmr = HarvesterDesign::thesis();
    let direct = HarvesterDesign {
        mmr: false,
        ..HarvesterDesign::thesis()
    };
    for mph in [2.0, 5.0] {
        let a = cross(&mmr, "thesis-quarter", mph * MPH, Tyre::Point);
        let b = cross(&direct, "thesis-quarter", mph * MPH, Tyre::Point);
        assert!(
            a.energy_load_j > 3.0 * b.energy_load_j,
            "{mph} mph: {} vs {}",
            a.energy_load_j,
            b.energy_load_j
        );
        assert!(
            b.impact_loss_j > a.impact_loss_j,
            "direct drive loses more in the stops"
        );
    }
}

#[test]
fn heavier_flywheel_lowers_the_energy_per_crossing() {
    // Thesis §6.5: class D at 7 mph, flywheels of 1.5-3 kg; here with a 50 mm radius,
    // I_f = ½·M·R_f². Measured: 351, 290, 246, 213 J.
    let energies: Vec<f64> = [1.5, 2.0, 2.5, 3.0]
        .iter()
        .map(|mass| {
            let design = HarvesterDesign {
                i_f: 0.5 * mass * 0.05 * 0.05,
                ..HarvesterDesign::thesis()
            };
            cross(&design, "class-d", 7.0 * MPH, Tyre::Disc).energy_load_j
        })
        .collect();
    assert!(energies.windows(2).all(|w| w[1] < w[0]), "{energies:?}");
    let bare = cross(&HarvesterDesign::thesis(), "class-d", 7.0 * MPH, Tyre::Disc).energy_load_j;
    assert!(
        bare > energies[0],
        "no flywheel gives more: {bare} vs {energies:?}"
    );
}

#[derive(Default)]
struct Samples(Vec<CrossingSample>);

impl CrossingObserver for Samples {
    fn on_sample(&mut self, sample: &CrossingSample) {
        self.0.push(*sample);
    }
}

#[test]
fn power_peaks_on_the_down_stroke_then_smaller_on_the_rebound() {
    let design = HarvesterDesign::thesis();
    let car = Vehicle::named("thesis-quarter").expect("library vehicle");
    let mut samples = Samples::default();
    let start = HarvesterState::at_rest(&design);
    simulate_crossing_observed(
        &design,
        &car,
        2.0 * MPH,
        Tyre::Point,
        &start,
        &CrossingOptions::default(),
        &mut samples,
    )
    .expect("crossing runs");
    let peak = |mode: &str| {
        samples
            .0
            .iter()
            .filter(|s| s.mode == mode)
            .map(|s| s.power_gen_w)
            .fold(0.0, f64::max)
    };
    let (down, up) = (peak("engaged_down"), peak("engaged_up"));
    assert!(
        up > 0.3 * down && up < down,
        "down-stroke {down} W, rebound {up} W"
    );
    // The generator keeps producing after the cover bottoms out (docs/model.md §7, Fig. 6-1).
    let pinned: Vec<&CrossingSample> = samples
        .0
        .iter()
        .filter(|s| s.mode == "pinned_bottom")
        .collect();
    assert!(!pinned.is_empty() && pinned.iter().all(|s| s.power_gen_w > 10.0));
}

#[test]
fn reversed_crossing_sees_the_mirrored_profile() {
    let asymmetric = HarvesterDesign {
        profile: Profile::FlatTop {
            h: 0.0889,
            l1: 0.1,
            l2: 0.06,
            l3: 0.3,
        },
        ..HarvesterDesign::thesis()
    };
    let forward = cross(&asymmetric, "class-d", 2.0, Tyre::Disc);
    let backward = cross(&asymmetric.mirrored(), "class-d", 2.0, Tyre::Disc);
    assert!((forward.energy_load_j - backward.energy_load_j).abs() > 1.0);
    let twice = cross(
        &asymmetric.mirrored().mirrored(),
        "class-d",
        2.0,
        Tyre::Disc,
    );
    assert_eq!(twice.energy_load_j, forward.energy_load_j);
}

#[test]
fn curved_profiles_cross_with_both_tyres() {
    for profile in [
        Profile::Circular { h: 0.08, l: 0.5 },
        Profile::Parabolic { h: 0.08, l: 0.5 },
    ] {
        let design = HarvesterDesign {
            profile,
            ..HarvesterDesign::thesis()
        };
        for tyre in [Tyre::Disc, Tyre::Point] {
            let r = cross(&design, "class-c", 3.0, tyre);
            assert!(
                r.energy_load_j > 10.0,
                "{profile:?} {tyre:?}: {}",
                r.energy_load_j
            );
            assert!(
                r.balance_residual_j.abs() < 1e-6 * r.tyre_work_j,
                "{profile:?} {tyre:?}"
            );
        }
    }
}

#[test]
fn slow_heavy_truck_finishes_through_the_edge_hold() {
    // docs/model.md §4: a 24 t truck at 1 mph makes the cover chatter at its edge; without the
    // edge hold the crossing exceeds the switch cap.
    let r = cross(&HarvesterDesign::thesis(), "class-f", 1.0 * MPH, Tyre::Disc);
    assert!(r.balance_residual_j.abs() < 1e-6 * r.tyre_work_j);
    assert!(r.solver.events < CrossingOptions::default().max_switches);
}

#[test]
fn body_acceleration_stays_under_one_g_up_to_20_mph() {
    // Thesis §6.2.5 holds here for the thesis' class D and the larger derived vehicles
    // (measured at 20 mph: class-d 0.55 g, class-e 0.89 g, pickup 0.87 g, bus 0.47 g); the
    // derived small cars exceed it near 20 mph (class-a 1.15 g, class-c 1.03 g).
    for name in ["class-d", "class-e", "pickup", "bus"] {
        for mph in [5.0, 10.0, 20.0] {
            let r = cross(&HarvesterDesign::thesis(), name, mph * MPH, Tyre::Disc);
            assert!(
                r.peak_body_accel_g < 1.0,
                "{name} at {mph} mph: {} g",
                r.peak_body_accel_g
            );
        }
    }
}

/// Without any damping a cover below its preload (direct drive: no clutch events) oscillates
/// about s_eq for ever: the crossing stops at its settle limit with an error, not a hang.
#[test]
fn undamped_cover_that_never_settles_is_an_error() {
    let design = HarvesterDesign {
        f_p: 0.0,
        k_e: 0.0,
        c_g: 0.0,
        c_c: 0.0,
        mmr: false,
        ..HarvesterDesign::thesis()
    };
    assert!(!design.preload_holds_cover());
    let vehicle = Vehicle::named("class-d").expect("library vehicle");
    let start = HarvesterState::at_rest(&design);
    let options = CrossingOptions {
        rtol: 1e-6,
        ..CrossingOptions::default()
    };
    let err = simulate_crossing(&design, &vehicle, 3.0, Tyre::Disc, &start, &options)
        .expect_err("an undamped cover cannot settle");
    assert!(
        matches!(err, CoreError::CoverNeverSettles { .. }),
        "unexpected {err:?}"
    );
}

#[test]
fn invalid_inputs_are_refused_with_the_key_named() {
    let car = Vehicle::named("class-d").expect("library vehicle");
    let start = HarvesterState::at_rest(&HarvesterDesign::thesis());
    let run = |design: &HarvesterDesign, vehicle: &Vehicle, speed: f64| {
        simulate_crossing(
            design,
            vehicle,
            speed,
            Tyre::Disc,
            &start,
            &CrossingOptions::default(),
        )
        .expect_err("must be refused")
        .to_string()
    };
    let thesis = HarvesterDesign::thesis;
    assert!(run(
        &HarvesterDesign {
            m_b: -1.0,
            ..thesis()
        },
        &car,
        2.0
    )
    .contains("`m_b`"));
    assert!(run(
        &HarvesterDesign {
            s_max: 0.0,
            ..thesis()
        },
        &car,
        2.0
    )
    .contains("`s_max`"));
    let flat = Profile::FlatTop {
        h: 0.0889,
        l1: 0.15,
        l2: -0.01,
        l3: 0.15,
    };
    assert!(run(
        &HarvesterDesign {
            profile: flat,
            ..thesis()
        },
        &car,
        2.0
    )
    .contains("`l2`"));
    assert!(run(&thesis(), &car, -1.0).contains("speed"));
    let mut bad = car.clone();
    bad.axles[1].k_s = 0.0;
    assert!(run(&thesis(), &bad, 2.0).contains("`axles[1].k_s`"));
    bad.axles.clear();
    assert!(run(&thesis(), &bad, 2.0).contains("axles"));
}

#[test]
fn the_seat_feels_the_pitch_where_the_driver_sits() {
    // The seat's acceleration is z̈ + driver_x·θ̈: a driver in the bus's front overhang rides
    // the pitch the bump gives the body, one above the centre of gravity heave alone. Moving
    // the seat changes no harvester figure.
    let design = HarvesterDesign::thesis();
    let start = HarvesterState::at_rest(&design);
    let front = Vehicle::named("bus").expect("library vehicle");
    let centre = Vehicle {
        driver_x: 0.0,
        ..front.clone()
    };
    let run = |v: &Vehicle| {
        simulate_crossing(
            &design,
            v,
            3.0,
            Tyre::Disc,
            &start,
            &CrossingOptions::default(),
        )
        .expect("crossing runs")
    };
    let (at_front, at_centre) = (run(&front), run(&centre));
    assert_eq!(at_front.energy_load_j, at_centre.energy_load_j);
    assert_eq!(at_front.peak_body_accel_g, at_centre.peak_body_accel_g);
    for (what, a, b) in [
        ("Wk peak", at_front.wk_peak_ms2, at_centre.wk_peak_ms2),
        ("MTVV", at_front.mtvv_ms2, at_centre.mtvv_ms2),
        ("VDV", at_front.vdv_ms175, at_centre.vdv_ms175),
    ] {
        assert!(
            (a / b - 1.0).abs() > 0.05,
            "{what}: {a} at the front, {b} at the centre"
        );
    }
}
