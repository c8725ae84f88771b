//! Traffic without SUMO: arrivals at a harvester as a non-homogeneous Poisson process over
//! the day, a class mix and per-class speed distributions, from a seeded, portable RNG.

use anyhow::{bail, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Poisson};

/// Named diurnal profiles shipped with the program: relative volume per hour, 0:00 first.
pub const PROFILES: &[(&str, [f64; 24])] = &[
    ("flat", [1.0; 24]),
    // Staff clocking in: a sharp peak 7-9 h, a lunch return, little else.
    (
        "office-arrivals",
        [
            0.0, 0.0, 0.0, 0.0, 0.1, 0.5, 3.0, 14.0, 22.0, 9.0, 4.0, 3.0, 6.0, 5.0, 3.0, 2.0, 1.5,
            1.0, 0.8, 0.5, 0.4, 0.2, 0.1, 0.0,
        ],
    ),
    // Staff clocking out: lunch departures and a peak 16-18 h.
    (
        "office-departures",
        [
            0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.3, 0.8, 1.0, 1.5, 2.0, 4.0, 6.0, 4.0, 3.0, 6.0, 17.0,
            20.0, 8.0, 3.0, 1.5, 0.8, 0.4, 0.1,
        ],
    ),
    // A weekend or holiday at a campus: a low, broad midday hump.
    (
        "weekend",
        [
            0.1, 0.0, 0.0, 0.0, 0.0, 0.1, 0.3, 0.8, 1.5, 2.5, 3.5, 4.0, 4.0, 4.0, 3.5, 3.0, 2.5,
            2.0, 1.5, 1.0, 0.7, 0.4, 0.2, 0.1,
        ],
    ),
    // An urban street in both directions: morning and evening peaks over a busy day.
    (
        "urban-street",
        [
            0.8, 0.5, 0.4, 0.4, 0.6, 1.5, 3.5, 6.0, 6.5, 5.0, 4.5, 4.8, 5.2, 5.0, 5.0, 5.5, 6.5,
            7.0, 6.0, 4.5, 3.5, 2.8, 2.0, 1.3,
        ],
    ),
];

/// Hourly shares (summing to 1) of a named profile.
pub fn named_profile(name: &str) -> Option<[f64; 24]> {
    PROFILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, w)| normalised(w))
}

/// `weights` scaled to sum to 1 (all zero stays zero).
pub fn normalised(weights: &[f64; 24]) -> [f64; 24] {
    let total: f64 = weights.iter().sum();
    let mut out = [0.0; 24];
    if total > 0.0 {
        for (o, w) in out.iter_mut().zip(weights) {
            *o = w / total;
        }
    }
    out
}

/// Crossing speed of one class: normal, clipped to [min, max] (all m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedDistribution {
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub max: f64,
}

impl SpeedDistribution {
    pub fn validate(&self, key: &str) -> Result<()> {
        crate::units::check_crossing_speed(self.min, &format!("key `{key}.min`"))?;
        crate::units::check_crossing_speed(self.max, &format!("key `{key}.max`"))?;
        if !(self.min > 0.0
            && self.min <= self.mean
            && self.mean <= self.max
            && self.max.is_finite())
        {
            bail!(
                "key `{key}`: expected 0 < min ≤ mean ≤ max, got min {:.3}, mean {:.3}, max {:.3} m/s",
                self.min,
                self.mean,
                self.max
            );
        }
        if !(self.sd >= 0.0 && self.sd.is_finite()) {
            bail!(
                "key `{key}.sd`: expected a spread of at least 0, got {} m/s",
                self.sd
            );
        }
        Ok(())
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        let draw = match Normal::new(self.mean, self.sd) {
            Ok(normal) if self.sd > 0.0 => normal.sample(rng),
            _ => self.mean,
        };
        draw.clamp(self.min, self.max)
    }
}

/// One day of traffic on one lane.
#[derive(Debug, Clone, PartialEq)]
pub struct DailyTraffic {
    pub vehicles_per_day: f64,
    /// Share of the day's vehicles per hour, summing to 1.
    pub hourly_shares: [f64; 24],
    /// No two vehicles reach the harvester closer than this (s); later ones wait.
    pub min_headway_s: f64,
    /// Vehicle classes (keys of the scenario's vehicle set) and their shares, summing to 1.
    pub mix: Vec<(String, f64)>,
    /// Speed distribution per entry of `mix`.
    pub speeds: Vec<SpeedDistribution>,
}

/// A vehicle reaching the harvester.
#[derive(Debug, Clone, PartialEq)]
pub struct Arrival {
    /// Seconds since midnight at which the front axle is at x_0 (docs/model.md §3).
    pub time_s: f64,
    /// Index into the traffic's mix.
    pub class: usize,
    pub speed_mps: f64,
}

impl DailyTraffic {
    /// The day's arrivals in time order: Poisson counts per hour with uniform times inside it
    /// (a Poisson process with a piecewise-constant rate), then the minimum headway enforced.
    pub fn arrivals(&self, seed: u64) -> Vec<Arrival> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut times = Vec::new();
        for (hour, share) in self.hourly_shares.iter().enumerate() {
            let mean = self.vehicles_per_day * share;
            if mean <= 0.0 {
                continue;
            }
            let count = Poisson::new(mean)
                .map(|p| p.sample(&mut rng))
                .unwrap_or(0.0) as usize;
            for _ in 0..count {
                times.push(3600.0 * (hour as f64 + rng.random::<f64>()));
            }
        }
        times.sort_by(f64::total_cmp);
        let mut last = f64::NEG_INFINITY;
        let cumulative: Vec<f64> = self
            .mix
            .iter()
            .scan(0.0, |acc, (_, share)| {
                *acc += share;
                Some(*acc)
            })
            .collect();
        times
            .into_iter()
            .map(|t| {
                let time_s = t.max(last + self.min_headway_s);
                last = time_s;
                let draw: f64 = rng.random::<f64>() * cumulative.last().copied().unwrap_or(1.0);
                let class = cumulative
                    .iter()
                    .position(|&c| draw < c)
                    .unwrap_or(self.mix.len() - 1);
                let speed_mps = self.speeds[class].sample(&mut rng);
                Arrival {
                    time_s,
                    class,
                    speed_mps,
                }
            })
            .collect()
    }
}

/// A seed for one stream, mixed from the scenario seed and the stream's indices (splitmix64),
/// so every (site, lane, day type, replication) has its own reproducible stream.
pub fn stream_seed(seed: u64, parts: &[u64]) -> u64 {
    let mut x = seed;
    for &p in parts {
        x = splitmix(x ^ splitmix(p.wrapping_add(0x9E37_79B9_7F4A_7C15)));
    }
    x
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traffic(n: f64) -> DailyTraffic {
        let speed = SpeedDistribution {
            mean: 3.0,
            sd: 0.5,
            min: 2.0,
            max: 4.0,
        };
        DailyTraffic {
            vehicles_per_day: n,
            hourly_shares: named_profile("office-arrivals").unwrap(),
            min_headway_s: 2.0,
            mix: vec![("class-c".into(), 0.7), ("pickup".into(), 0.3)],
            speeds: vec![speed, speed],
        }
    }

    #[test]
    fn arrivals_are_reproducible_ordered_and_spaced() {
        let a = traffic(400.0).arrivals(7);
        assert_eq!(a, traffic(400.0).arrivals(7));
        assert_ne!(a, traffic(400.0).arrivals(8));
        assert!(a
            .windows(2)
            .all(|w| w[1].time_s >= w[0].time_s + 2.0 - 1e-9));
        assert!(a.iter().all(|x| (2.0..=4.0).contains(&x.speed_mps)));
    }

    #[test]
    fn volume_and_mix_follow_the_spec_on_average() {
        let days = 200;
        let (mut total, mut pickups) = (0usize, 0usize);
        for d in 0..days {
            let a = traffic(300.0).arrivals(stream_seed(1, &[d]));
            total += a.len();
            pickups += a.iter().filter(|x| x.class == 1).count();
        }
        let mean = total as f64 / days as f64;
        assert!((mean - 300.0).abs() < 3.0, "{mean}");
        let share = pickups as f64 / total as f64;
        assert!((share - 0.3).abs() < 0.01, "{share}");
    }

    #[test]
    fn named_profiles_sum_to_one() {
        for (name, _) in PROFILES {
            let p = named_profile(name).unwrap();
            assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{name}");
        }
    }
}
