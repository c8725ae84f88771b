//! The vehicle alone on a flat road, every tyre on the ground: docs/model.md §3 with g_i = 0 is the
//! linear system ẋ = A·x, so its motion over any stretch is exactly x(t) = e^{A·t}·x(0). A
//! crossing uses this between axles and after the last one, where the harvester rests and the
//! cover carries no tyre (the vehicle's ringing would otherwise take most of the solver's steps).

use crate::vehicle::{Vehicle, MAX_AXLES};
use nalgebra::{SMatrix, SVector};

/// Length of the vehicle's state: z, θ, ż, θ̇, then w_i and ẇ_i for MAX_AXLES axles (unused
/// axles and, with one axle, the pitch have zero rows and stay at 0).
pub(crate) const VEHICLE_DIM: usize = 4 + 2 * MAX_AXLES;
pub(crate) type VehicleState = SVector<f64, VEHICLE_DIM>;
type Matrix = SMatrix<f64, VEHICLE_DIM, VEHICLE_DIM>;
pub(crate) type Row = SMatrix<f64, 1, VEHICLE_DIM>;

pub(crate) const Z: usize = 0;
pub(crate) const TH: usize = 1;
pub(crate) const ZD: usize = 2;
pub(crate) const THD: usize = 3;
pub(crate) const W: usize = 4;
pub(crate) const WD: usize = 4 + MAX_AXLES;

/// A = ∂ẋ/∂x of the vehicle on a flat road, and the linear read-outs a crossing watches.
pub(crate) struct FlatRoad {
    a: Matrix,
    /// Heave acceleration z̈ = Σ F_si / m_s, and its rate.
    heave_accel: Row,
    heave_jerk: Row,
    /// Vertical acceleration at the driver's seat, z̈ + driver_x·θ̈, and its rate: a function of
    /// the vehicle's state alone on any ground (the suspension forces move the body).
    seat_accel: Row,
    seat_jerk: Row,
    /// Tyre force minus the static load, F_ti − W_i = −k_ti·w_i − c_ti·ẇ_i, per axle.
    tyre_dynamic: [Row; MAX_AXLES],
}

impl FlatRoad {
    pub(crate) fn new(v: &Vehicle) -> Self {
        let mut a = Matrix::zeros();
        let mut tyre_dynamic = [Row::zeros(); MAX_AXLES];
        a[(Z, ZD)] = 1.0;
        if v.axles.len() > 1 {
            a[(TH, THD)] = 1.0;
        }
        for (i, ax) in v.axles.iter().enumerate() {
            // F_si = −k_si (z + a_i θ − w_i) − c_si (ż + a_i θ̇ − ẇ_i) (docs/model.md §3).
            let mut suspension = Row::zeros();
            suspension[Z] = -ax.k_s;
            suspension[TH] = -ax.k_s * ax.a;
            suspension[W + i] = ax.k_s;
            suspension[ZD] = -ax.c_s;
            suspension[THD] = -ax.c_s * ax.a;
            suspension[WD + i] = ax.c_s;
            tyre_dynamic[i][W + i] = -ax.k_t;
            tyre_dynamic[i][WD + i] = -ax.c_t;
            let mut heave = a.row_mut(ZD);
            heave += suspension / v.m_s;
            if v.axles.len() > 1 {
                let mut pitch = a.row_mut(THD);
                pitch += suspension * (ax.a / v.i_y);
            }
            a[(W + i, WD + i)] = 1.0;
            let mut wheel = a.row_mut(WD + i);
            wheel += (tyre_dynamic[i] - suspension) / ax.m_u;
        }
        let heave_accel = a.row(ZD).into_owned();
        let seat_accel = heave_accel + a.row(THD) * v.driver_x;
        Self {
            heave_jerk: heave_accel * a,
            heave_accel,
            seat_jerk: seat_accel * a,
            seat_accel,
            a,
            tyre_dynamic,
        }
    }

    /// e^{A·dt}: the state after dt from the state now.
    pub(crate) fn transition(&self, dt: f64) -> Matrix {
        (self.a * dt).exp()
    }

    pub(crate) fn heave_accel(&self, x: &VehicleState) -> f64 {
        (self.heave_accel * x)[0]
    }

    pub(crate) fn heave_jerk(&self, x: &VehicleState) -> f64 {
        (self.heave_jerk * x)[0]
    }

    pub(crate) fn seat_accel_row(&self) -> &Row {
        &self.seat_accel
    }

    /// The seat's acceleration and its rate.
    pub(crate) fn seat_motion(&self, x: &VehicleState) -> (f64, f64) {
        ((self.seat_accel * x)[0], (self.seat_jerk * x)[0])
    }

    pub(crate) fn tyre_dynamic(&self, x: &VehicleState, axle: usize) -> f64 {
        (self.tyre_dynamic[axle] * x)[0]
    }
}

/// Largest |q| on a step of length h from the cubic Hermite interpolant of q and its rate at
/// both ends (q0, r0) and (q1, r1).
pub(crate) fn hermite_peak(q0: f64, r0: f64, q1: f64, r1: f64, h: f64) -> f64 {
    // q(θ) = c0 + c1 θ + c2 θ² + c3 θ³ on θ ∈ [0, 1].
    let (m0, m1) = (r0 * h, r1 * h);
    let c1 = m0;
    let c2 = 3.0 * (q1 - q0) - 2.0 * m0 - m1;
    let c3 = 2.0 * (q0 - q1) + m0 + m1;
    let at = |th: f64| q0 + th * (c1 + th * (c2 + th * c3));
    let mut peak = q0.abs().max(q1.abs());
    // q'(θ) = c1 + 2 c2 θ + 3 c3 θ² = 0.
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
    let mut consider = |th: f64| {
        if th > 0.0 && th < 1.0 {
            peak = peak.max(at(th).abs());
        }
    };
    if qa.abs() < 1e-14 * (qb.abs() + qc.abs()) {
        if qb != 0.0 {
            consider(-qc / qb);
        }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let root = disc.sqrt();
            consider((-qb + root) / (2.0 * qa));
            consider((-qb - root) / (2.0 * qa));
        }
    }
    peak
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_peak_of_a_sine_sampled_coarsely() {
        // sin on [1.2, 1.9] has its peak 1 at π/2 inside; 0.7 rad steps.
        let (t0, t1) = (1.2_f64, 1.9_f64);
        let peak = hermite_peak(t0.sin(), t0.cos(), t1.sin(), t1.cos(), t1 - t0);
        assert!((peak - 1.0).abs() < 2e-3, "{peak}");
        // A monotone stretch peaks at an end.
        assert_eq!(hermite_peak(0.1, 1.0, 0.3, 1.0, 0.2), 0.3);
    }

    #[test]
    fn flat_road_transition_agrees_with_a_fine_euler_march() {
        let vehicle = Vehicle::named("class-c").expect("library vehicle");
        let road = FlatRoad::new(&vehicle);
        let mut x = VehicleState::zeros();
        x[W] = 0.01;
        x[ZD] = 0.2;
        let exact = road.transition(0.05) * x;
        // Classic Runge–Kutta, 5 000 steps of 1e-5 s (ω·h ≈ 7e-4: error ~1e-13).
        let (mut y, h) = (x, 1e-5);
        for _ in 0..5_000 {
            let k1 = road.a * y;
            let k2 = road.a * (y + k1 * (h / 2.0));
            let k3 = road.a * (y + k2 * (h / 2.0));
            let k4 = road.a * (y + k3 * h);
            y += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        assert!((exact - y).norm() < 1e-9 * x.norm(), "{exact} vs {y}");
    }
}
