//! The vertical acceleration at the driver's seat over a crossing, sampled every 1/fs
//! (fs = [`SAMPLE_RATE_HZ`]) and weighted per ISO 2631-1 (module `comfort`).
//!
//! Sample k is at t = k/fs from the front axle at x_0; before it the vehicle rests, so the
//! signal and the filter start at 0. The crossing hands over its accepted steps (their
//! continuous extension) and its exact flat-road stretches (cubic Hermite between their
//! nodes); the signal ends [`SEAT_WATCH_AFTER`] after the last axle has left the cover, the
//! stretch past the crossing's own end being the vehicle alone on the flat road, advanced
//! exactly. That stretch is the body's ringing after the bump: the harvester plays no part in
//! it, so no harvester figure changes.

use crate::comfort::{weighted_figures, ComfortFigures, SAMPLE_RATE_HZ};
use crate::flat_road::{FlatRoad, VehicleState};

/// How long the seat is watched after the last axle has left the cover (s): the second the
/// crossing watches the body anyway (docs/model.md §5), so the crossing's own steps cover it. Its
/// fourth power — VDV — has the body's ringing in: watching 8 s instead changes VDV by less
/// than 3e-4 on the library vehicles (class-f at 1 m/s the most; its heave at 1.7 Hz with 9 %
/// damping decays slowest), and MTVV's largest second lies earlier, on the bump.
pub const SEAT_WATCH_AFTER: f64 = 1.0;

/// Time between samples (s).
const SAMPLE_STEP: f64 = 1.0 / SAMPLE_RATE_HZ;

pub(crate) struct SeatRecorder {
    /// The samples so far, unweighted (m/s²).
    samples: Vec<f64>,
    /// The next sample's index.
    next: u64,
    /// The last sample's time (s).
    end_s: f64,
}

impl SeatRecorder {
    /// A recorder for a crossing whose last axle has left the cover at `t_gone` (s).
    pub(crate) fn new(t_gone: f64) -> Self {
        let end_s = t_gone + SEAT_WATCH_AFTER;
        Self {
            samples: Vec::with_capacity((end_s * SAMPLE_RATE_HZ) as usize + 1),
            next: 1,
            end_s,
        }
    }

    fn next_time(&self) -> f64 {
        self.next as f64 * SAMPLE_STEP
    }

    /// Takes the samples due up to `until` (s) from `accel_at` (m/s²).
    pub(crate) fn record_until(&mut self, until: f64, accel_at: impl Fn(f64) -> f64) {
        let until = until.min(self.end_s);
        loop {
            let t = self.next_time();
            if t > until {
                break;
            }
            self.samples.push(accel_at(t));
            self.next += 1;
        }
    }

    /// Takes the samples due up to t1 from the cubic Hermite interpolant of the acceleration
    /// and its rate at t0 and t1 ((a, ȧ) at each).
    pub(crate) fn record_hermite(&mut self, t0: f64, start: (f64, f64), t1: f64, end: (f64, f64)) {
        let h = t1 - t0;
        let per_h = 1.0 / h;
        let ((a0, r0), (a1, r1)) = (start, end);
        let (m0, m1) = (r0 * h, r1 * h);
        let c2 = 3.0 * (a1 - a0) - 2.0 * m0 - m1;
        let c3 = 2.0 * (a0 - a1) + m0 + m1;
        self.record_until(t1, |t| {
            let th = (t - t0) * per_h;
            a0 + th * (m0 + th * (c2 + th * c3))
        });
    }

    /// The comfort figures, once the crossing has ended at `t` with the vehicle in state `x`:
    /// the samples still due come from the vehicle alone on the flat road, advanced exactly in
    /// nodes at most `node_step` apart.
    pub(crate) fn finish(
        &mut self,
        t: f64,
        x: &VehicleState,
        road: &FlatRoad,
        node_step: f64,
    ) -> ComfortFigures {
        let span = self.end_s - t;
        if span > 0.0 && self.next_time() <= self.end_s {
            let nodes = (span / node_step).ceil();
            let dt = span / nodes;
            let step = road.transition(dt);
            let (mut x, mut motion) = (*x, road.seat_motion(x));
            let n = nodes as usize;
            let end_s = self.end_s;
            let node_time = |k: usize| if k == n { end_s } else { t + k as f64 * dt };
            for k in 1..=n {
                x = step * x;
                let next = road.seat_motion(&x);
                self.record_hermite(node_time(k - 1), motion, node_time(k), next);
                motion = next;
            }
        }
        weighted_figures(&self.samples, SAMPLE_RATE_HZ)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::Vehicle;

    #[test]
    fn the_tail_on_the_flat_road_follows_the_exact_motion() {
        // A car bouncing on the flat road from t = 0, the crossing over at once: the whole
        // watch is the tail, Hermite between 5 ms nodes against the exact state at every sample.
        let road = FlatRoad::new(&Vehicle::named("class-d").expect("library vehicle"));
        let mut x = VehicleState::zeros();
        x[crate::flat_road::ZD] = 0.3;
        x[crate::flat_road::THD] = -0.2;
        x[crate::flat_road::W] = 0.01;
        let mut seat = SeatRecorder::new(0.0);
        let figures = seat.finish(0.0, &x, &road, 0.005);
        assert_eq!(seat.samples.len(), SAMPLE_RATE_HZ as usize);
        let step = road.transition(SAMPLE_STEP);
        let (mut exact, mut worst, mut largest) = (x, 0.0_f64, 0.0_f64);
        for &sampled in &seat.samples {
            exact = step * exact;
            let a = road.seat_motion(&exact).0;
            worst = worst.max((sampled - a).abs());
            largest = largest.max(a.abs());
        }
        assert!(worst < 1e-4 * largest, "{worst} of {largest} m/s²");
        assert!(figures.vdv_ms175 > 0.0 && figures.mtvv_ms2 > 0.0);
    }
}
