//! One vehicle crossing one harvester (docs/model.md §5–6): the coupled vehicle/harvester system,
//! its guards and events, and the per-crossing results.

use crate::comfort::ComfortFigures;
use crate::design::{HarvesterDesign, G};
use crate::error::{CoreError, Result};
use crate::flat_road::{self, hermite_peak, FlatRoad, VehicleState, VEHICLE_DIM};
use crate::harvester::{HarvesterMode, HarvesterState};
use crate::profile::CoverShape;
use crate::seat::SeatRecorder;
use crate::solver::{integrate, Guards, HybridSystem, SolverSettings, SolverStats, Step, Stop};
use crate::tyre::{ContactEdge, Feature, GroundInput, Tyre, TyreContact};
use crate::vehicle::{Vehicle, MAX_AXLES};
use nalgebra::SVector;
use serde::Serialize;

/// Length of the state vector: cover (s, v, u), body (z, θ, ż, θ̇), axles (w, ẇ), and three
/// running integrals (damping work on the generator side, tyre work on the cover, guide losses).
pub const DIM: usize = 7 + 2 * MAX_AXLES + 3;
type State = SVector<f64, DIM>;

const S: usize = 0;
const V: usize = 1;
const U: usize = 2;
/// The vehicle's block, laid out as `flat_road` lays out the vehicle's own state.
const VEHICLE: usize = 3;
const Z: usize = VEHICLE + flat_road::Z;
const TH: usize = VEHICLE + flat_road::TH;
const ZD: usize = VEHICLE + flat_road::ZD;
const THD: usize = VEHICLE + flat_road::THD;
const W: usize = VEHICLE + flat_road::W;
const WD: usize = VEHICLE + flat_road::WD;
const Q_DAMP: usize = VEHICLE + VEHICLE_DIM;
const Q_TYRE: usize = Q_DAMP + 1;
const Q_GUIDE: usize = Q_DAMP + 2;

/// A rebound slower than this (m/s) pins the cover at the stop (docs/model.md §2.1).
const PIN_SPEED: f64 = 1e-6;
/// A generator slower than this (m/s) counts as at rest, so a cover leaving a stop engages at
/// once (docs/model.md §2.1: σ = sign(f) where u = v = 0).
const GENERATOR_AT_REST: f64 = 1e-12;
/// Oscillation amplitude about s_eq below which a cover without preload is at rest (m, docs/model.md §5).
const REST_AMPLITUDE: f64 = 1e-6;
/// Road margin before and after the cover (m, docs/model.md §3 and §5).
const MARGIN: f64 = 0.05;
/// Time the body is watched after the last axle has left (s, docs/model.md §5).
const WATCH_AFTER: f64 = 1.0;
/// How long a cover may take to settle once the vehicle has gone and been watched (s): a safety
/// limit on docs/model.md §5's end of a crossing, not a model value (past it: CoverNeverSettles).
const SETTLE_LIMIT: f64 = 300.0;
/// An edge hold starts when a tyre is this close to the pressed cover's edge (m, docs/model.md §4) ...
const HOLD_GAP: f64 = 1e-8;
/// ... and the edge moves with the cover to within this speed (m/s, docs/model.md §4).
const HOLD_SPEED_MATCH: f64 = 1e-4;
// The flat-road shortcut's numerics (module flat_road), not docs/model.md values.
/// Longest sample spacing on an exact flat-road stretch (s); the body's peak between samples
/// comes from a cubic Hermite interpolant (about 1e-4 relative on the ~11 Hz wheel hop).
const FLAT_SAMPLE_STEP: f64 = 0.005;
/// Shortest stretch worth advancing exactly (s).
const FLAT_MIN_STRETCH: f64 = 0.01;
/// A sampled tyre force below this share of its static load could lift off between samples:
/// the stretch is then integrated numerically, lift-off as an event.
const FLAT_MIN_TYRE_SHARE: f64 = 0.5;
/// After such a refusal, the next try is this much later (s): the wheel hop decays meanwhile.
const FLAT_RETRY_AFTER: f64 = 0.1;

/// Accuracy and safety settings of one crossing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CrossingOptions {
    /// Relative tolerance of the Runge–Kutta pair.
    pub rtol: f64,
    /// Most mode switches in one crossing before it is an error.
    pub max_switches: usize,
    /// Advance the vehicle exactly where it rides a flat road beside a resting harvester
    /// (between axles and after the last one; module `flat_road`). false integrates those
    /// stretches numerically too, to check the shortcut.
    pub exact_flat_road: bool,
}

impl Default for CrossingOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-9,
            max_switches: 5_000,
            exact_flat_road: true,
        }
    }
}

/// The results of docs/model.md §6 for one crossing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossingResult {
    /// Electrical energy generated (J): during the crossing, plus the generator's analytic tail
    /// to rest, minus the tail the crossing inherited from an earlier one (so a site's crossings
    /// add up to its total).
    pub energy_gen_j: f64,
    /// Energy delivered to the external load (J), on the same basis.
    pub energy_load_j: f64,
    /// Largest electrical power generated, P_gen = C_e·u² (W, docs/model.md §2.3).
    pub peak_power_gen_w: f64,
    /// Largest power to the external load, P_gen·R_o/(R_i + R_o) (W).
    pub peak_power_load_w: f64,
    /// Deepest the cover went, stroke s measured down from the top stop (m, at most s_max).
    pub max_stroke_m: f64,
    /// Whether the cover hit the bottom stop (s = s_max) at least once.
    pub bottomed_out: bool,
    /// Kinetic energy lost in stop impacts (J).
    pub impact_loss_j: f64,
    /// Work of the tyres on the cover, ∫F_cov·v dt (J).
    pub tyre_work_j: f64,
    /// Work of gravity on the cover mass, m_b·g·Δs (J).
    pub gravity_work_j: f64,
    /// Largest |z̈| of the body at its centre of gravity, heave only (in g = 9.81 m/s²;
    /// docs/model.md §6).
    pub peak_body_accel_g: f64,
    /// ISO 2631-1 comfort at the driver's seat (module `comfort`, docs/model.md §6.1; the seat
    /// watched until 1 s after the last axle has left the cover): the largest Wk-weighted
    /// acceleration |a_w| (m/s²).
    pub wk_peak_ms2: f64,
    /// Maximum transient vibration value: the largest 1 s running RMS of a_w (m/s²); the
    /// report's comfort bands sort crossings by it.
    pub mtvv_ms2: f64,
    /// Vibration dose value, (∫ a_w⁴ dt)^¼ (m/s^1.75).
    pub vdv_ms175: f64,
    /// Largest tyre force per axle, front first (N).
    pub peak_tyre_force_n: Vec<f64>,
    /// Whether any tyre left the ground (its force fell to 0, docs/model.md §3).
    pub liftoff: bool,
    /// Simulated time from the front axle at x_0 to the end of the crossing (s).
    pub duration_s: f64,
    /// Time from the front axle at x_0 until the harvester was clear: the last axle gone and the
    /// cover at rest (s). Another vehicle may arrive from then on.
    pub clear_s: f64,
    /// Energy balance of docs/model.md §6 over the simulated time; ideally 0 (J).
    pub balance_residual_j: f64,
    /// Generator energy of the analytic tail after the crossing (J), included in energy_gen_j.
    pub tail_gen_j: f64,
    /// Generator energy the crossing started with and that an earlier crossing already counted (J).
    pub inherited_gen_j: f64,
    /// The harvester at the end of the crossing (s = duration_s).
    pub end_state: HarvesterState,
    /// The integrator's work on this crossing (steps, events), for performance checks.
    pub solver: SolverStats,
}

/// One sample of a crossing's time history (for `--series`), in the sign conventions of
/// docs/model.md §1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CrossingSample {
    /// Time since the front axle was at x_0, before the cover (s).
    pub t_s: f64,
    /// Front axle position along the road (m; 0 at the cover's leading edge, + in the driving
    /// direction).
    pub front_axle_x_m: f64,
    /// Cover stroke s (m, down +, 0 at the top stop).
    pub stroke_m: f64,
    /// Cover speed v = ds/dt (m/s, down +).
    pub cover_speed_mps: f64,
    /// Generator-side speed seen at the rack, u (m/s; ω_gen = n·u/r); with direct drive the
    /// signed train speed, equal to v (docs/model.md §2).
    pub generator_speed_mps: f64,
    /// The harvester's mode ([`HarvesterMode::label`]: `free`, `engaged_down`, ...).
    pub mode: &'static str,
    /// Electrical power generated, C_e·u² (W).
    pub power_gen_w: f64,
    /// Power to the external load (W).
    pub power_load_w: f64,
    /// F_cov, the tyre forces on the cover (N, down +).
    pub cover_force_n: f64,
    /// The body's heave acceleration z̈ at its centre of gravity (g, up +).
    pub body_accel_g: f64,
    /// Bit i set: axle i (front = 0) loads the cover.
    pub axles_on_cover: u8,
}

/// Watches a crossing as it is integrated, e.g. to record its time history.
pub trait CrossingObserver {
    /// Called in time order with samples: the middle and end of every accepted solver step, and
    /// every 5 ms at most on flat-road stretches advanced exactly.
    fn on_sample(&mut self, sample: &CrossingSample);
}

/// Simulates one crossing at constant speed (m/s) from the given harvester state.
pub fn simulate_crossing(
    design: &HarvesterDesign,
    vehicle: &Vehicle,
    speed_mps: f64,
    tyre: Tyre,
    start: &HarvesterState,
    options: &CrossingOptions,
) -> Result<CrossingResult> {
    run(design, vehicle, speed_mps, tyre, start, options, None)
}

/// As [`simulate_crossing`], reporting every accepted step to `observer`.
pub fn simulate_crossing_observed(
    design: &HarvesterDesign,
    vehicle: &Vehicle,
    speed_mps: f64,
    tyre: Tyre,
    start: &HarvesterState,
    options: &CrossingOptions,
    observer: &mut dyn CrossingObserver,
) -> Result<CrossingResult> {
    run(
        design,
        vehicle,
        speed_mps,
        tyre,
        start,
        options,
        Some(observer),
    )
}

fn run(
    design: &HarvesterDesign,
    vehicle: &Vehicle,
    speed_mps: f64,
    tyre: Tyre,
    start: &HarvesterState,
    options: &CrossingOptions,
    observer: Option<&mut dyn CrossingObserver>,
) -> Result<CrossingResult> {
    design.validate()?;
    vehicle.validate()?;
    start.validate(design)?;
    if !(speed_mps > 0.0 && speed_mps.is_finite()) {
        return Err(CoreError::InvalidSpeed(speed_mps));
    }
    let mut sys = CrossingSystem::new(design, vehicle, speed_mps, tyre, start, options, observer);
    let mut y = State::zeros();
    y[S] = start.s;
    y[V] = start.v;
    y[U] = start.u;
    let settings = SolverSettings {
        rtol: options.rtol,
        scale: state_scale(),
        initial_step: 1e-4,
        max_switches: options.max_switches,
    };
    let mut stats = SolverStats::default();
    let settle_by = sys.t_gone + WATCH_AFTER + SETTLE_LIMIT;
    let end = integrate(&mut sys, &settings, 0.0, y, settle_by, &mut stats)?;
    match end.stop {
        Stop::Finished => {
            let vehicle_end = end.y.fixed_rows::<VEHICLE_DIM>(VEHICLE).into_owned();
            let comfort = sys
                .seat
                .finish(end.t, &vehicle_end, &sys.flat_road, FLAT_SAMPLE_STEP);
            Ok(sys.result(start, end.t, &end.y, stats, comfort))
        }
        Stop::EndTime => Err(CoreError::CoverNeverSettles {
            limit_s: SETTLE_LIMIT,
        }),
    }
}

/// Typical magnitudes of the state components: the absolute tolerance is rtol times these.
fn state_scale() -> State {
    let mut scale = State::repeat(0.0);
    scale[S] = 0.05;
    scale[V] = 1.0;
    scale[U] = 1.0;
    scale[Z] = 0.05;
    scale[TH] = 0.02;
    scale[ZD] = 0.5;
    scale[THD] = 0.5;
    for i in 0..MAX_AXLES {
        scale[W + i] = 0.02;
        scale[WD + i] = 1.0;
    }
    scale[Q_DAMP] = 100.0;
    scale[Q_TYRE] = 100.0;
    scale[Q_GUIDE] = 100.0;
    scale
}

/// Which physical condition a guard watches (docs/model.md §5's events).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Watch {
    /// Clutch 1 (down-stroke) or 2 (up-stroke) catching up with the generator (§2.1).
    ClutchEngage {
        down: bool,
    },
    /// The engaged clutch's force falling to 0 (§2.1).
    ClutchRelease,
    /// Edge hold: the cover's share of the tyre force falls to 0 (the cover falls away) ...
    HoldSeparates,
    /// ... or reaches the whole tyre force (the tyre rides the cover alone) (§4).
    HoldOnCover,
    /// The cover reaching the top stop (s = 0) or the bottom stop (s = s_max) (§2.1).
    TopStop,
    BottomStop,
    /// The net force turning against the pin of a pinned cover (§2.1).
    PinRelease,
    /// An axle's tyre force falling to 0 (lift-off) or, airborne, rising back (touch-down).
    TyreLoad {
        axle: usize,
    },
    /// An axle's contact moving off its feature at `edge` (§4).
    Contact {
        axle: usize,
        edge: ContactEdge,
    },
}

/// Fixed per-design quantities, seen at the rack (docs/model.md §2).
struct Rack {
    m_c: f64,
    m_e: f64,
    c_e: f64,
    c_g: f64,
    c_c: f64,
    k_b: f64,
    f_p: f64,
    m_b: f64,
    s_max: f64,
    e: f64,
    mmr: bool,
    load_share: f64,
    preload_holds: bool,
    s_eq: f64,
    spin_down_rate: f64,
}

impl Rack {
    fn new(d: &HarvesterDesign) -> Self {
        Self {
            m_c: d.cover_mass(),
            m_e: d.generator_mass(),
            c_e: d.electrical_damping(),
            c_g: d.c_g,
            c_c: d.c_c,
            k_b: d.k_b,
            f_p: d.f_p,
            m_b: d.m_b,
            s_max: d.s_max,
            e: d.e,
            mmr: d.mmr,
            load_share: d.load_share(),
            preload_holds: d.preload_holds_cover(),
            s_eq: d.rest_stroke(),
            spin_down_rate: d.spin_down_rate(),
        }
    }

    /// Share of the generator side's damping work that is electrical, C_e/(C_e + c_g).
    fn electrical_share(&self) -> f64 {
        let total = self.c_e + self.c_g;
        if total > 0.0 {
            self.c_e / total
        } else {
            0.0
        }
    }

    /// The generator's speed after spinning down freely from u for dt: u·e^(−λ·dt) (§2.3).
    fn spun_down(&self, u: f64, dt: f64) -> f64 {
        u * (-self.spin_down_rate * dt).exp()
    }

    /// Generator energy still to come from speed u with nothing else happening (docs/model.md §2.3, T → ∞).
    fn tail_energy(&self, u: f64) -> f64 {
        0.5 * self.m_e * u * u * self.electrical_share()
    }

    /// Oscillation amplitude about s_eq (docs/model.md §5).
    fn amplitude(&self, s: f64, v: f64) -> f64 {
        ((s - self.s_eq).powi(2) + self.m_c * v * v / self.k_b).sqrt()
    }
}

/// Vehicle quantities per axle, and where each axle starts.
struct Body {
    n: usize,
    m_s: f64,
    i_y: f64,
    a: [f64; MAX_AXLES],
    m_u: [f64; MAX_AXLES],
    k_s: [f64; MAX_AXLES],
    c_s: [f64; MAX_AXLES],
    k_t: [f64; MAX_AXLES],
    c_t: [f64; MAX_AXLES],
    w_static: [f64; MAX_AXLES],
    x_start: [f64; MAX_AXLES],
}

impl Body {
    fn new(v: &Vehicle) -> Self {
        let mut b = Body {
            n: v.axles.len(),
            m_s: v.m_s,
            i_y: v.i_y,
            a: [0.0; MAX_AXLES],
            m_u: [1.0; MAX_AXLES],
            k_s: [0.0; MAX_AXLES],
            c_s: [0.0; MAX_AXLES],
            k_t: [0.0; MAX_AXLES],
            c_t: [0.0; MAX_AXLES],
            w_static: [0.0; MAX_AXLES],
            x_start: [0.0; MAX_AXLES],
        };
        let loads = v.static_tyre_loads();
        let x0 = -(v.r_w + MARGIN);
        for (i, ax) in v.axles.iter().enumerate() {
            b.a[i] = ax.a;
            b.m_u[i] = ax.m_u;
            b.k_s[i] = ax.k_s;
            b.c_s[i] = ax.c_s;
            b.k_t[i] = ax.k_t;
            b.c_t[i] = ax.c_t;
            b.w_static[i] = loads[i];
            b.x_start[i] = x0 + ax.a - v.axles[0].a;
        }
        b
    }

    /// Suspension force on the body at axle i, up + (docs/model.md §3).
    fn suspension_force(&self, y: &State, i: usize) -> f64 {
        let a = self.a[i];
        -self.k_s[i] * (y[Z] + a * y[TH] - y[W + i])
            - self.c_s[i] * (y[ZD] + a * y[THD] - y[WD + i])
    }

    fn heave_accel(&self, y: &State) -> f64 {
        (0..self.n)
            .map(|i| self.suspension_force(y, i))
            .sum::<f64>()
            / self.m_s
    }
}

/// A cover held against a tyre at its edge (docs/model.md §4): it follows s = c₀(x) of `feature`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Hold {
    axle: usize,
    feature: Feature,
    /// Required cover acceleration c₀''·V² and the tyre force share λ it takes.
    accel: f64,
    share: f64,
}

/// Forces at one instant.
struct Forces {
    tyre: [f64; MAX_AXLES],
    /// Tyre force before the lift-off clamp (negative: the tyre would pull on the ground).
    tyre_raw: [f64; MAX_AXLES],
    cover: f64,
    /// Net force on the cover excluding clutch and stops, down + (docs/model.md §2).
    net: f64,
    /// The edge hold at this instant, if any.
    hold: Option<Hold>,
}

struct CrossingSystem<'o> {
    rack: Rack,
    body: Body,
    flat_road: FlatRoad,
    exact_flat_road: bool,
    /// After a flat-road stretch was refused (a tyre near lift-off), integrate up to here.
    flat_road_refused_until: f64,
    speed: f64,
    contact: TyreContact,
    mode: HarvesterMode,
    feature: [Feature; MAX_AXLES],
    airborne: [bool; MAX_AXLES],
    hold: Option<(usize, Feature)>,
    /// When the last hold ended: no new hold starts at that same instant.
    hold_ended: f64,
    breakpoints: Vec<f64>,
    /// The last axle has left the cover by R_w + 0.05 m.
    t_gone: f64,
    rest_since: Option<f64>,
    observer: Option<&'o mut dyn CrossingObserver>,
    /// The driver's seat: its acceleration as a read-out of the state, its recorder, and the
    /// nodes (t, (a, ȧ)) of a flat-road stretch until the stretch is accepted.
    seat_read_out: State,
    seat: SeatRecorder,
    seat_nodes: Vec<(f64, (f64, f64))>,
    // What the crossing did so far.
    peak_p_gen: f64,
    peak_accel: f64,
    peak_tyre: [f64; MAX_AXLES],
    max_stroke: f64,
    bottomed: bool,
    liftoff: bool,
    impact_loss: f64,
}

impl<'o> CrossingSystem<'o> {
    fn new(
        design: &HarvesterDesign,
        vehicle: &Vehicle,
        speed: f64,
        tyre: Tyre,
        start: &HarvesterState,
        options: &CrossingOptions,
        observer: Option<&'o mut dyn CrossingObserver>,
    ) -> Self {
        let shape = CoverShape::new(&design.profile);
        let contact = TyreContact::new(tyre, shape, vehicle.r_w);
        let body = Body::new(vehicle);
        let length = shape.length();
        let t_gone = (length + vehicle.r_w + MARGIN - body.x_start[body.n - 1]) / speed;
        let mut breakpoints = vec![t_gone, t_gone + WATCH_AFTER];
        for &x_start in &body.x_start[..body.n] {
            breakpoints.push((-contact.reach() - x_start) / speed);
            if let (Tyre::Point, CoverShape::Polyline { vertices, n }) = (tyre, shape) {
                breakpoints.extend(vertices[..n].iter().map(|(xi, _)| (xi - x_start) / speed));
            }
        }
        breakpoints.retain(|&t| t > 0.0);
        breakpoints.sort_by(f64::total_cmp);
        let flat_road = FlatRoad::new(vehicle);
        let mut seat_read_out = State::zeros();
        seat_read_out
            .fixed_rows_mut::<VEHICLE_DIM>(VEHICLE)
            .copy_from(&flat_road.seat_accel_row().transpose());
        let mut sys = Self {
            rack: Rack::new(design),
            body,
            flat_road,
            exact_flat_road: options.exact_flat_road,
            flat_road_refused_until: f64::NEG_INFINITY,
            speed,
            contact,
            mode: start.mode,
            feature: [Feature::Road; MAX_AXLES],
            airborne: [false; MAX_AXLES],
            hold: None,
            hold_ended: f64::NEG_INFINITY,
            breakpoints,
            t_gone,
            rest_since: None,
            observer,
            seat_read_out,
            seat: SeatRecorder::new(t_gone),
            seat_nodes: Vec::new(),
            peak_p_gen: 0.0,
            peak_accel: 0.0,
            peak_tyre: [0.0; MAX_AXLES],
            max_stroke: start.s,
            bottomed: false,
            liftoff: false,
            impact_loss: 0.0,
        };
        for i in 0..sys.body.n {
            sys.feature[i] = sys.contact.locate(sys.axle_x(0.0, i), start.s);
            sys.peak_tyre[i] = sys.body.w_static[i];
        }
        sys
    }

    fn axle_x(&self, t: f64, i: usize) -> f64 {
        self.body.x_start[i] + self.speed * t
    }

    fn forces(&self, t: f64, y: &State) -> Forces {
        let mut f = Forces {
            tyre: [0.0; MAX_AXLES],
            tyre_raw: [0.0; MAX_AXLES],
            cover: 0.0,
            net: 0.0,
            hold: None,
        };
        for i in 0..self.body.n {
            let (ground, raw) = self.tyre_force(t, y, i);
            f.tyre_raw[i] = raw;
            f.tyre[i] = if self.airborne[i] { 0.0 } else { raw };
            if ground.on_cover {
                f.cover += f.tyre[i];
            }
        }
        let r = &self.rack;
        f.net = f.cover + r.m_b * G - r.f_p - r.k_b * y[S] - r.c_c * y[V];
        if let Some((axle, feature)) = self.hold {
            let edge = self.contact.edge_stroke(feature, self.axle_x(t, axle));
            let accel = edge.d2g_dx2 * self.speed * self.speed;
            // The share λ that makes the cover's own equation give s̈ = c₀''·V².
            let share = if r.mmr && !matches!(self.mode, HarvesterMode::Engaged { .. }) {
                r.m_c * accel - f.net
            } else {
                (r.m_c + r.m_e) * accel + (r.c_e + r.c_g) * y[V] - f.net
            };
            f.cover += share;
            f.net += share;
            f.hold = Some(Hold {
                axle,
                feature,
                accel,
                share,
            });
        }
        f
    }

    /// The ground under axle i and its tyre force before the lift-off clamp (docs/model.md §3–4).
    fn tyre_force(&self, t: f64, y: &State, i: usize) -> (GroundInput, f64) {
        let b = &self.body;
        // A held tyre touches road and cover at once: its height is the road's (g = 0).
        let ground = if self.hold.is_some_and(|(axle, _)| axle == i) {
            self.contact.eval(Feature::Road, 0.0, 0.0)
        } else {
            self.contact.eval(self.feature[i], self.axle_x(t, i), y[S])
        };
        // ġ = ∂g/∂x·V + ∂g/∂s·v, with ∂g/∂s = −1 on the cover (docs/model.md §4).
        let g_rate = ground.dg_dx * self.speed - if ground.on_cover { y[V] } else { 0.0 };
        let raw =
            b.w_static[i] + b.k_t[i] * (ground.g - y[W + i]) + b.c_t[i] * (g_rate - y[WD + i]);
        (ground, raw)
    }

    /// Clutch force of an engaged clutch (docs/model.md §2.1).
    fn clutch_force(&self, net: f64, u: f64, down: bool) -> f64 {
        let r = &self.rack;
        let sigma = if down { 1.0 } else { -1.0 };
        (r.m_e * sigma * net + r.m_c * (r.c_e + r.c_g) * u) / (r.m_c + r.m_e)
    }

    /// What the guards on the harvester watch in the current mode, in order: the edge hold
    /// (docs/model.md §4) if there is one, then the clutches and the stops (§2.1).
    fn harvester_watches(&self) -> [&'static [Watch]; 2] {
        use Watch::*;
        let hold: &[Watch] = match self.hold {
            Some(_) => &[HoldSeparates, HoldOnCover],
            None => &[],
        };
        let mode: &[Watch] = match self.mode {
            HarvesterMode::Free if self.rack.mmr => &[
                ClutchEngage { down: true },
                ClutchEngage { down: false },
                TopStop,
                BottomStop,
            ],
            HarvesterMode::Free => &[TopStop, BottomStop],
            HarvesterMode::Engaged { .. } => &[ClutchRelease, TopStop, BottomStop],
            HarvesterMode::PinnedTop | HarvesterMode::PinnedBottom => &[PinRelease],
        };
        [hold, mode]
    }

    /// A guard on the cover's and the generator's motion alone, if `watch` is one: the stops,
    /// and the clutches catching up with the generator (docs/model.md §2.1).
    fn motion_guard(&self, watch: Watch, y: &State) -> Option<f64> {
        let (s, v, u) = (y[S], y[V], y[U]);
        Some(match watch {
            Watch::TopStop => s,
            Watch::BottomStop => self.rack.s_max - s,
            Watch::ClutchEngage { down: true } => u - v,
            Watch::ClutchEngage { down: false } => u + v,
            _ => return None,
        })
    }

    /// A guard on the harvester that needs the forces `f` at that instant: the engaged clutch's
    /// force, the net force on a pinned cover (docs/model.md §2.1), the edge hold's share (§4).
    /// 0 for any other watch.
    fn force_guard(&self, watch: Watch, y: &State, f: &Forces) -> f64 {
        let r = &self.rack;
        match (watch, self.mode) {
            (Watch::ClutchRelease, HarvesterMode::Engaged { down }) => match f.hold {
                // Held, the cover's acceleration is the edge's: the clutch force follows from it.
                Some(hold) => {
                    let sigma = if down { 1.0 } else { -1.0 };
                    r.m_e * sigma * hold.accel + (r.c_e + r.c_g) * y[U]
                }
                None => self.clutch_force(f.net, y[U], down),
            },
            (Watch::PinRelease, HarvesterMode::PinnedTop) => -f.net,
            (Watch::PinRelease, HarvesterMode::PinnedBottom) => f.net,
            (Watch::HoldSeparates, _) => f.hold.map_or(0.0, |hold| hold.share),
            (Watch::HoldOnCover, _) => f.hold.map_or(0.0, |hold| f.tyre[hold.axle] - hold.share),
            _ => 0.0,
        }
    }

    /// The guard on axle i's tyre force `raw` (before the lift-off clamp): positive while the
    /// tyre keeps its state, on the ground or airborne.
    fn tyre_load_guard(&self, i: usize, raw: f64) -> f64 {
        if self.airborne[i] {
            -raw
        } else {
            raw
        }
    }

    /// The cover hits a stop with speed v (docs/model.md §2.1 impact; §2.2 for direct drive).
    fn impact(&mut self, t: f64, y: &mut State, bottom: bool) {
        self.end_hold(t, None);
        let r = &self.rack;
        let v = y[V];
        let moving_mass = if r.mmr { r.m_c } else { r.m_c + r.m_e };
        self.impact_loss += 0.5 * moving_mass * v * v * (1.0 - r.e * r.e);
        y[S] = if bottom { r.s_max } else { 0.0 };
        let rebound = -r.e * v;
        if r.e == 0.0 || rebound.abs() < PIN_SPEED {
            y[V] = 0.0;
            self.mode = if bottom {
                HarvesterMode::PinnedBottom
            } else {
                HarvesterMode::PinnedTop
            };
        } else {
            y[V] = rebound;
            self.mode = HarvesterMode::Free;
        }
        if !r.mmr {
            y[U] = y[V]; // the whole train stops or rebounds with the cover
        }
        if bottom {
            self.bottomed = true;
        }
    }

    /// The net force has turned against the pin: the cover leaves the stop. A generator at rest
    /// is caught by the clutch at once, in the direction the force pushes (docs/model.md §2.1).
    fn release_pin(&mut self, t: f64, y: &State) {
        self.mode = HarvesterMode::Free;
        if self.rack.mmr && y[U] <= GENERATOR_AT_REST {
            let net = self.forces(t, y).net;
            self.mode = HarvesterMode::Engaged { down: net > 0.0 };
        }
    }

    fn relocate_axle(&mut self, t: f64, y: &mut State, i: usize) -> bool {
        let before = (self.feature[i], self.airborne[i]);
        if self.hold.is_none_or(|(axle, _)| axle != i) {
            self.feature[i] = self.contact.locate(self.axle_x(t, i), y[S]);
        }
        self.airborne[i] = self.tyre_force(t, y, i).1 < 0.0;
        if self.airborne[i] {
            self.liftoff = true;
        }
        let edge_feature = match (before.0, self.feature[i]) {
            (Feature::Road, f) | (f, Feature::Road) if f != Feature::Road => Some(f),
            _ => None,
        };
        if let Some(feature) = edge_feature.filter(|_| !self.airborne[i]) {
            self.try_hold(t, y, i, feature);
        }
        before != (self.feature[i], self.airborne[i])
    }

    /// Starts an edge hold if the tyre sits at the pressed cover's edge and the edge moves with
    /// the cover (docs/model.md §4); the small speed difference removed is booked as impact loss.
    fn try_hold(&mut self, t: f64, y: &mut State, axle: usize, feature: Feature) {
        if self.hold.is_some() || self.mode.is_pinned() || t <= self.hold_ended {
            return;
        }
        let x = self.axle_x(t, axle);
        let edge_speed = self.contact.edge_stroke(feature, x).dg_dx * self.speed;
        if self.contact.two_point_gap(feature, x, y[S]) > HOLD_GAP
            || (edge_speed - y[V]).abs() > HOLD_SPEED_MATCH
        {
            return;
        }
        let r = &self.rack;
        let train = match self.mode {
            HarvesterMode::Engaged { down } => {
                y[U] = if down { edge_speed } else { -edge_speed };
                r.m_c + r.m_e
            }
            _ if !r.mmr => {
                y[U] = edge_speed;
                r.m_c + r.m_e
            }
            _ => r.m_c,
        };
        self.impact_loss += 0.5 * train * (y[V] * y[V] - edge_speed * edge_speed);
        y[V] = edge_speed;
        self.hold = Some((axle, feature));
        self.feature[axle] = Feature::Road;
    }

    /// Ends the edge hold; the held tyre then rests on `feature` (None: wherever it is).
    fn end_hold(&mut self, t: f64, feature: Option<Feature>) {
        if let Some((axle, _)) = self.hold.take() {
            self.hold_ended = t;
            self.feature[axle] = feature.unwrap_or(Feature::Road);
        }
    }

    fn cover_at_rest(&self, y: &State) -> bool {
        if self.hold.is_some() {
            false
        } else if self.rack.preload_holds {
            self.mode == HarvesterMode::PinnedTop
        } else {
            !self.mode.is_pinned() && self.rack.amplitude(y[S], y[V]) < REST_AMPLITUDE
        }
    }

    fn sample(&self, t: f64, y: &State) -> CrossingSample {
        let p_gen = self.rack.c_e * y[U] * y[U];
        CrossingSample {
            t_s: t,
            front_axle_x_m: self.axle_x(t, 0),
            stroke_m: y[S],
            cover_speed_mps: y[V],
            generator_speed_mps: y[U],
            mode: self.mode.label(),
            power_gen_w: p_gen,
            power_load_w: p_gen * self.rack.load_share,
            cover_force_n: self.forces(t, y).cover,
            body_accel_g: self.body.heave_accel(y) / G,
            axles_on_cover: (0..self.body.n)
                .filter(|&i| {
                    let held = self.hold.is_some_and(|(axle, _)| axle == i);
                    (held || self.feature[i].on_cover()) && !self.airborne[i]
                })
                .fold(0, |mask, i| mask | 1 << i),
        }
    }

    /// The end of the flat-road stretch that starts at t, if one does: the cover pinned at the
    /// top by its preload, no hold, and every tyre on the road out of the cover's reach until
    /// the next breakpoint (an axle arriving, the last one gone, the watch over).
    fn flat_road_until(&self, t: f64) -> Option<f64> {
        if t < self.flat_road_refused_until {
            return None;
        }
        if !(self.exact_flat_road
            && self.rack.preload_holds
            && self.mode == HarvesterMode::PinnedTop)
            || self.hold.is_some()
        {
            return None;
        }
        let reach = self.contact.reach();
        let past = self.contact.shape.length() + reach;
        let mut end = self.next_breakpoint(t)?;
        for i in 0..self.body.n {
            if self.airborne[i] || self.feature[i] != Feature::Road {
                return None;
            }
            let arrival = (-reach - self.body.x_start[i]) / self.speed;
            if arrival > t + 1e-12 {
                end = end.min(arrival);
            } else if self.axle_x(t, i) < past {
                return None;
            }
        }
        (end - t >= FLAT_MIN_STRETCH).then_some(end)
    }

    /// Advances a flat-road stretch exactly (module `flat_road`): the vehicle by its matrix
    /// exponential, sampled for the peaks; the pinned harvester's generator by its exponential
    /// decay (docs/model.md §2.3). Leaves y alone and returns None where a tyre may lift off.
    fn ride_flat_road(&mut self, t: f64, y: &mut State) -> Option<f64> {
        let end = self.flat_road_until(t)?;
        let r = &self.rack;
        if !r.mmr && y[U] != 0.0 {
            return None;
        }
        let span = end - t;
        let samples = (span / FLAT_SAMPLE_STEP).ceil();
        let dt = span / samples;
        let start: VehicleState = y.fixed_rows::<VEHICLE_DIM>(VEHICLE).into_owned();
        let (mut peak_accel, mut peak_tyre) = (self.peak_accel, self.peak_tyre);
        let mut x = start;
        let mut sampled = Vec::new();
        self.seat_nodes.clear();
        if start != VehicleState::zeros() {
            let road = &self.flat_road;
            let step = road.transition(dt);
            let (mut accel, mut jerk) = (road.heave_accel(&x), road.heave_jerk(&x));
            self.seat_nodes.push((t, road.seat_motion(&x)));
            for k in 1..=samples as usize {
                x = step * x;
                let node_t = if k == samples as usize {
                    end
                } else {
                    t + k as f64 * dt
                };
                self.seat_nodes.push((node_t, road.seat_motion(&x)));
                let (accel_next, jerk_next) = (road.heave_accel(&x), road.heave_jerk(&x));
                peak_accel = peak_accel.max(hermite_peak(accel, jerk, accel_next, jerk_next, dt));
                (accel, jerk) = (accel_next, jerk_next);
                for (i, peak) in peak_tyre.iter_mut().enumerate().take(self.body.n) {
                    let force = self.body.w_static[i] + road.tyre_dynamic(&x, i);
                    if force < FLAT_MIN_TYRE_SHARE * self.body.w_static[i] {
                        self.flat_road_refused_until = end.min(t + FLAT_RETRY_AFTER);
                        return None;
                    }
                    *peak = peak.max(force);
                }
                if self.observer.is_some() {
                    sampled.push((t + k as f64 * dt, x));
                }
            }
        }
        let u0 = y[U];
        for (tk, xk) in sampled {
            let mut yk = *y;
            yk.fixed_rows_mut::<VEHICLE_DIM>(VEHICLE).copy_from(&xk);
            yk[U] = r.spun_down(u0, tk - t);
            let sample = self.sample(tk, &yk);
            if let Some(observer) = self.observer.as_deref_mut() {
                observer.on_sample(&sample);
            }
        }
        self.record_seat_stretch(end);
        let r = &self.rack;
        y.fixed_rows_mut::<VEHICLE_DIM>(VEHICLE).copy_from(&x);
        y[U] = r.spun_down(u0, span);
        // ∫(C_e + c_g)·u² dt of the decay = ½·M_e·(u₀² − u²).
        y[Q_DAMP] += 0.5 * self.rack.m_e * (u0 * u0 - y[U] * y[U]);
        self.peak_accel = peak_accel;
        self.peak_tyre = peak_tyre;
        Some(end)
    }

    /// Hands an accepted flat-road stretch ending at `end` to the seat's recorder: Hermite
    /// between its nodes, or a vehicle at rest throughout.
    fn record_seat_stretch(&mut self, end: f64) {
        if self.seat_nodes.is_empty() {
            self.seat.record_until(end, |_| 0.0);
        }
        for pair in self.seat_nodes.windows(2) {
            let ((t0, start), (t1, stop)) = (pair[0], pair[1]);
            self.seat.record_hermite(t0, start, t1, stop);
        }
    }

    fn result(
        &self,
        start: &HarvesterState,
        t_end: f64,
        y: &State,
        solver: SolverStats,
        comfort: ComfortFigures,
    ) -> CrossingResult {
        let r = &self.rack;
        let mut end_state = HarvesterState {
            s: y[S],
            v: y[V],
            u: y[U],
            mode: self.mode,
        };
        if !r.preload_holds && !self.mode.is_pinned() {
            // At rest by docs/model.md §5's amplitude test: carry it as exactly at rest.
            end_state.s = r.s_eq;
            end_state.v = 0.0;
            if !r.mmr {
                end_state.u = 0.0;
            }
        }
        let stored = |s: f64, v: f64, u: f64| {
            0.5 * r.m_c * v * v + 0.5 * r.m_e * u * u + r.f_p * s + 0.5 * r.k_b * s * s
        };
        let gravity_work = r.m_b * G * (y[S] - start.s);
        let residual = y[Q_TYRE] + gravity_work
            - (stored(y[S], y[V], y[U]) - stored(start.s, start.v, start.u))
            - y[Q_DAMP]
            - y[Q_GUIDE]
            - self.impact_loss;
        let tail = r.tail_energy(end_state.u);
        let inherited = r.tail_energy(start.u);
        let energy_gen = y[Q_DAMP] * r.electrical_share() + tail - inherited;
        let clear = self.rest_since.unwrap_or(t_end).max(self.t_gone);
        CrossingResult {
            energy_gen_j: energy_gen,
            energy_load_j: energy_gen * r.load_share,
            peak_power_gen_w: self.peak_p_gen,
            peak_power_load_w: self.peak_p_gen * r.load_share,
            max_stroke_m: self.max_stroke,
            bottomed_out: self.bottomed,
            impact_loss_j: self.impact_loss,
            tyre_work_j: y[Q_TYRE],
            gravity_work_j: gravity_work,
            peak_body_accel_g: self.peak_accel / G,
            wk_peak_ms2: comfort.peak_ms2,
            mtvv_ms2: comfort.mtvv_ms2,
            vdv_ms175: comfort.vdv_ms175,
            peak_tyre_force_n: self.peak_tyre[..self.body.n].to_vec(),
            liftoff: self.liftoff,
            duration_s: t_end,
            clear_s: clear.min(t_end),
            balance_residual_j: residual,
            tail_gen_j: tail,
            inherited_gen_j: inherited,
            end_state,
            solver,
        }
    }
}

impl HybridSystem<DIM> for CrossingSystem<'_> {
    type Watch = Watch;

    fn rhs(&self, t: f64, y: &State) -> State {
        let b = &self.body;
        let r = &self.rack;
        let f = self.forces(t, y);
        let mut dy = State::zeros();
        let (mut heave, mut pitch) = (0.0, 0.0);
        for i in 0..b.n {
            let fs = b.suspension_force(y, i);
            heave += fs;
            pitch += b.a[i] * fs;
            dy[W + i] = y[WD + i];
            dy[WD + i] = (f.tyre[i] - b.w_static[i] - fs) / b.m_u[i];
        }
        dy[Z] = y[ZD];
        dy[ZD] = heave / b.m_s;
        if b.n > 1 {
            dy[TH] = y[THD];
            dy[THD] = pitch / b.i_y;
        }
        let damping = r.c_e + r.c_g;
        let generator_decay = -damping * y[U] / r.m_e;
        if let Some(hold) = f.hold {
            dy[S] = y[V];
            dy[V] = hold.accel;
            dy[U] = match self.mode {
                HarvesterMode::Engaged { down: true } => hold.accel,
                HarvesterMode::Engaged { down: false } => -hold.accel,
                _ if !r.mmr => hold.accel,
                _ => generator_decay,
            };
        } else {
            match self.mode {
                HarvesterMode::Free if r.mmr => {
                    dy[S] = y[V];
                    dy[V] = f.net / r.m_c;
                    dy[U] = generator_decay;
                }
                HarvesterMode::Free => {
                    // Direct drive: one rigid train, u mirrors v (docs/model.md §2.2).
                    dy[S] = y[V];
                    dy[V] = (f.net - damping * y[V]) / (r.m_c + r.m_e);
                    dy[U] = dy[V];
                }
                HarvesterMode::Engaged { down } => {
                    dy[S] = y[V];
                    dy[V] = (f.net - damping * y[V]) / (r.m_c + r.m_e);
                    dy[U] = if down { dy[V] } else { -dy[V] };
                }
                HarvesterMode::PinnedTop | HarvesterMode::PinnedBottom => {
                    dy[U] = if r.mmr { generator_decay } else { 0.0 };
                }
            }
        }
        dy[Q_DAMP] = damping * y[U] * y[U];
        dy[Q_TYRE] = f.cover * y[V];
        dy[Q_GUIDE] = r.c_c * y[V] * y[V];
        dy
    }

    fn guards(&self, t: f64, y: &State, out: &mut Guards<Watch>) {
        let f = self.forces(t, y);
        for watches in self.harvester_watches() {
            for &watch in watches {
                let g = self
                    .motion_guard(watch, y)
                    .unwrap_or_else(|| self.force_guard(watch, y, &f));
                out.push(watch, g);
            }
        }
        for axle in 0..self.body.n {
            out.push(
                Watch::TyreLoad { axle },
                self.tyre_load_guard(axle, f.tyre_raw[axle]),
            );
            if self.hold.is_some_and(|(held, _)| held == axle) {
                continue;
            }
            let x = self.axle_x(t, axle);
            self.contact
                .guards(self.feature[axle], x, y[S], &mut |edge, g| {
                    out.push(Watch::Contact { axle, edge }, g)
                });
        }
    }

    /// Works out only what `watch` needs: the state alone, one axle's tyre force or contact,
    /// or the forces for the rest.
    fn guard_value(&self, t: f64, y: &State, watch: Watch) -> f64 {
        match watch {
            Watch::TyreLoad { axle } => self.tyre_load_guard(axle, self.tyre_force(t, y, axle).1),
            Watch::Contact { axle, edge } => {
                let x = self.axle_x(t, axle);
                self.contact.guard(self.feature[axle], x, y[S], edge)
            }
            _ => self
                .motion_guard(watch, y)
                .unwrap_or_else(|| self.force_guard(watch, y, &self.forces(t, y))),
        }
    }

    fn on_event(&mut self, t: f64, y: &mut State, watch: Watch) -> Result<bool> {
        let before = self.mode;
        match watch {
            Watch::ClutchEngage { down } => {
                self.mode = HarvesterMode::Engaged { down };
                y[U] = if down { y[V] } else { -y[V] };
            }
            Watch::ClutchRelease => self.mode = HarvesterMode::Free,
            Watch::TopStop if y[V] < 0.0 => self.impact(t, y, false),
            Watch::BottomStop if y[V] > 0.0 => self.impact(t, y, true),
            // A rounding past a stop, not moving into it (a cover the pin has just let go):
            // back on the stop's face, so that its guard, at zero again, sees the cover should
            // it then move past the stop (left below zero, it never would).
            Watch::TopStop if y[S] < 0.0 => y[S] = 0.0,
            Watch::BottomStop if y[S] > self.rack.s_max => y[S] = self.rack.s_max,
            Watch::TopStop | Watch::BottomStop => return Ok(false),
            Watch::PinRelease => self.release_pin(t, y),
            Watch::HoldSeparates => self.end_hold(t, Some(Feature::Road)),
            Watch::HoldOnCover => {
                let feature = self.hold.map(|(_, f)| f);
                self.end_hold(t, feature);
            }
            Watch::TyreLoad { axle } | Watch::Contact { axle, .. } => {
                return Ok(self.relocate_axle(t, y, axle))
            }
        }
        if before == HarvesterMode::PinnedTop || self.mode == HarvesterMode::PinnedTop {
            self.rest_since = (self.mode == HarvesterMode::PinnedTop).then_some(t);
        }
        Ok(true)
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.breakpoints.iter().copied().find(|&b| b > t + 1e-12)
    }

    fn on_breakpoint(&mut self, t: f64, y: &mut State) -> Result<()> {
        for i in 0..self.body.n {
            self.relocate_axle(t, y, i);
        }
        Ok(())
    }

    fn max_step(&self, t: f64) -> f64 {
        let length = self.contact.shape.length();
        let reach = self.contact.reach();
        let near_cover = (0..self.body.n).any(|i| {
            let x = self.axle_x(t, i);
            x > -reach - MARGIN && x < length + reach
        });
        if near_cover {
            (0.25 * length / self.speed).min(0.05)
        } else {
            0.1
        }
    }

    fn on_step(&mut self, step: &Step<'_, DIM>) {
        let c_e = self.rack.c_e;
        for k in 1..=4 {
            let t = step.t0 + step.h * k as f64 / 4.0;
            let y = step.state_at(t);
            self.peak_p_gen = self.peak_p_gen.max(c_e * y[U] * y[U]);
            self.peak_accel = self.peak_accel.max(self.body.heave_accel(&y).abs());
            // Dense output may run a hair past a stop before the event is handled.
            self.max_stroke = self.max_stroke.max(y[S].min(self.rack.s_max));
            if k % 2 == 0 {
                let f = self.forces(t, &y);
                for i in 0..self.body.n {
                    self.peak_tyre[i] = self.peak_tyre[i].max(f.tyre[i]);
                }
                if self.observer.is_some() {
                    let sample = self.sample(t, &y);
                    if let Some(observer) = self.observer.as_deref_mut() {
                        observer.on_sample(&sample);
                    }
                }
            }
        }
        let t1 = step.t1();
        let seat = step.read_out(&self.seat_read_out);
        self.seat.record_until(t1, |t| seat.at(t));
        if !self.rack.preload_holds {
            let y1 = step.state_at(t1);
            if t1 >= self.t_gone && self.cover_at_rest(&y1) {
                self.rest_since.get_or_insert(t1);
            } else {
                self.rest_since = None;
            }
        }
    }

    fn finished(&self, t: f64, y: &State) -> bool {
        t >= self.t_gone + WATCH_AFTER - 1e-12 && self.cover_at_rest(y)
    }

    fn advance_exactly(&mut self, t: f64, y: &mut State) -> Result<Option<f64>> {
        Ok(self.ride_flat_road(t, y))
    }
}
