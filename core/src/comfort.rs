//! Ride comfort per ISO 2631-1:1997: the frequency weighting Wk for vertical acceleration at
//! the seat (Annex A) and the figures of a weighted signal: its peak, the maximum transient
//! vibration value MTVV (§6.3.1, the largest 1 s running RMS) and the fourth-power vibration
//! dose value VDV (§6.3.2). Signals are sampled at [`SAMPLE_RATE_HZ`].

use nalgebra::Complex;
use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// Sample rate of a weighted signal (Hz): ten times Wk's band limit f₂ = 100 Hz, so that the
/// bilinear filters below keep within 0.12 dB of the analogue Wk at the 1/3-octave bands up to
/// 80 Hz (at 500 Hz they would be off by 0.5 dB there, at 400 Hz by 0.8 dB: the transform
/// compresses frequencies towards Nyquist).
pub const SAMPLE_RATE_HZ: f64 = 1000.0;

/// The parameters of Wk, ISO 2631-1:1997 Table A.1 (the same in ISO 8041, Table 3.1 of the
/// Larson Davis HVM200 manual quoting it): band limiting f₁ = 0.4 Hz and f₂ = 100 Hz, both
/// Butterworth (Q₁ = Q₂ = 1/√2); acceleration–velocity transition f₃ = f₄ = 12.5 Hz, Q₄ = 0.63;
/// upward step f₅ = 2.37 Hz, Q₅ = 0.91, f₆ = 3.35 Hz, Q₆ = 0.91; gain K = 1.
const F1: f64 = 0.4;
const F2: f64 = 100.0;
const Q12: f64 = FRAC_1_SQRT_2;
const F3: f64 = 12.5;
const F4: f64 = 12.5;
const Q4: f64 = 0.63;
const F5: f64 = 2.37;
const Q5: f64 = 0.91;
const F6: f64 = 3.35;
const Q6: f64 = 0.91;

/// Integration time of the running RMS behind MTVV (s, ISO 2631-1 §6.3.1: τ = 1 s).
pub const MTVV_WINDOW_S: f64 = 1.0;

/// An analogue section (B₀ + B₁s + B₂s²)/(A₀ + A₁s + A₂s²), coefficients in rising powers.
struct Analogue {
    b: [f64; 3],
    a: [f64; 3],
}

impl Analogue {
    fn at(&self, s: Complex<f64>) -> Complex<f64> {
        let poly = |c: &[f64; 3]| c[0] + s * (c[1] + s * c[2]);
        poly(&self.b) / poly(&self.a)
    }
}

/// Wk's four sections (ISO 2631-1 Annex A, eqs. A.1–A.4) with circular frequencies `w(f)`:
/// the exact ones for the analogue filter, pre-warped ones for the bilinear transform.
fn wk_sections(w: impl Fn(f64) -> f64) -> [Analogue; 4] {
    let (w1, w2, w3, w4, w5, w6) = (w(F1), w(F2), w(F3), w(F4), w(F5), w(F6));
    [
        // High pass: s² / (s² + ω₁s/Q₁ + ω₁²).
        Analogue {
            b: [0.0, 0.0, 1.0],
            a: [w1 * w1, w1 / Q12, 1.0],
        },
        // Low pass: ω₂² / (s² + ω₂s/Q₂ + ω₂²).
        Analogue {
            b: [w2 * w2, 0.0, 0.0],
            a: [w2 * w2, w2 / Q12, 1.0],
        },
        // Acceleration–velocity transition: (1 + s/ω₃) / (1 + s/(Q₄ω₄) + s²/ω₄²).
        Analogue {
            b: [w4 * w4, w4 * w4 / w3, 0.0],
            a: [w4 * w4, w4 / Q4, 1.0],
        },
        // Upward step: (s² + ω₅s/Q₅ + ω₅²) / (s² + ω₆s/Q₆ + ω₆²), K = 1.
        Analogue {
            b: [w5 * w5, w5 / Q5, 1.0],
            a: [w6 * w6, w6 / Q6, 1.0],
        },
    ]
}

/// |Wk(j2πf)| of the analogue weighting (ISO 2631-1 Annex A).
pub fn wk_analogue_gain(f_hz: f64) -> f64 {
    let s = Complex::new(0.0, 2.0 * PI * f_hz);
    wk_sections(|f| 2.0 * PI * f)
        .iter()
        .map(|h| h.at(s))
        .product::<Complex<f64>>()
        .norm()
}

/// A second-order digital section, transposed direct form II:
/// y = b₀x + z₁, z₁ ← b₁x − a₁y + z₂, z₂ ← b₂x − a₂y.
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    /// The bilinear transform s = c·(1 − z⁻¹)/(1 + z⁻¹), c = 2·fs, of `h`.
    fn bilinear(h: &Analogue, fs: f64) -> Self {
        let c = 2.0 * fs;
        let map = |p: &[f64; 3]| {
            [
                p[0] + p[1] * c + p[2] * c * c,
                2.0 * (p[0] - p[2] * c * c),
                p[0] - p[1] * c + p[2] * c * c,
            ]
        };
        let (b, a) = (map(&h.b), map(&h.a));
        Self {
            b: [b[0] / a[0], b[1] / a[0], b[2] / a[0]],
            a: [a[1] / a[0], a[2] / a[0]],
            z: [0.0; 2],
        }
    }

    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    fn gain_at(&self, z_inv: Complex<f64>) -> Complex<f64> {
        let num = self.b[0] + z_inv * (self.b[1] + z_inv * self.b[2]);
        let den = 1.0 + z_inv * (self.a[0] + z_inv * self.a[1]);
        num / den
    }
}

/// Wk as a digital filter at a sample rate `fs`: each analogue section by the bilinear
/// transform with its characteristic frequencies pre-warped, ω' = 2fs·tan(ω/(2fs)), so that
/// the digital sections have their corners exactly where the analogue ones have theirs.
#[derive(Debug, Clone)]
pub struct WkFilter {
    sections: [Biquad; 4],
    fs: f64,
}

impl WkFilter {
    /// The filter at rest. `fs` must be well above 200 Hz (see [`SAMPLE_RATE_HZ`]).
    pub fn new(fs: f64) -> Self {
        let warped = |f: f64| 2.0 * fs * (PI * f / fs).tan();
        Self {
            sections: wk_sections(warped).map(|h| Biquad::bilinear(&h, fs)),
            fs,
        }
    }

    /// The weighted sample for the next input sample.
    #[inline]
    pub fn filter(&mut self, x: f64) -> f64 {
        self.sections.iter_mut().fold(x, |v, s| s.step(v))
    }

    /// |H(e^{j2πf/fs})| of the digital filter.
    pub fn gain(&self, f_hz: f64) -> f64 {
        let z_inv = Complex::from_polar(1.0, -2.0 * PI * f_hz / self.fs);
        self.sections
            .iter()
            .map(|s| s.gain_at(z_inv))
            .product::<Complex<f64>>()
            .norm()
    }
}

/// The comfort figures of one weighted acceleration signal.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ComfortFigures {
    /// Largest |a_w| (m/s²).
    pub peak_ms2: f64,
    /// Maximum transient vibration value: the largest running RMS of a_w over the last
    /// [`MTVV_WINDOW_S`] (m/s², ISO 2631-1 §6.3.1 eq. 6, linear integration).
    pub mtvv_ms2: f64,
    /// Vibration dose value (∫a_w⁴ dt)^¼ (m/s^1.75, ISO 2631-1 §6.3.2 eq. 8).
    pub vdv_ms175: f64,
}

/// Accumulates [`ComfortFigures`] over a signal sampled every `dt`, one sample at a time. The
/// signal is taken as zero before its first sample (a running RMS at time t < τ integrates
/// from 0 and still divides by τ).
#[derive(Debug, Clone)]
pub struct ComfortMeter {
    dt: f64,
    peak: f64,
    fourth: f64,
    /// The squares of the last window's samples, a ring, and their sum.
    window: Vec<f64>,
    next: usize,
    window_sum: f64,
    max_window_sum: f64,
}

impl ComfortMeter {
    /// A meter for a signal sampled at `fs` (Hz); the MTVV window is [`MTVV_WINDOW_S`]
    /// rounded to whole samples.
    pub fn new(fs: f64) -> Self {
        let n = (MTVV_WINDOW_S * fs).round().max(1.0) as usize;
        Self {
            dt: 1.0 / fs,
            peak: 0.0,
            fourth: 0.0,
            window: vec![0.0; n],
            next: 0,
            window_sum: 0.0,
            max_window_sum: 0.0,
        }
    }

    /// Adds the next sample of the Wk-weighted acceleration a_w (m/s²).
    #[inline]
    pub fn push(&mut self, a: f64) {
        let sq = a * a;
        self.peak = self.peak.max(a.abs());
        self.fourth += sq * sq;
        // The sum of the window's squares, kept by adding the new and dropping the oldest
        // (clamped: rounding may leave a hair below 0 after a loud stretch).
        self.window_sum = (self.window_sum + sq - self.window[self.next]).max(0.0);
        self.window[self.next] = sq;
        self.next += 1;
        if self.next == self.window.len() {
            self.next = 0;
        }
        self.max_window_sum = self.max_window_sum.max(self.window_sum);
    }

    /// The figures of the samples pushed so far (docs/model.md §6.1).
    pub fn figures(&self) -> ComfortFigures {
        let tau = self.window.len() as f64 * self.dt;
        ComfortFigures {
            peak_ms2: self.peak,
            mtvv_ms2: (self.max_window_sum * self.dt / tau).sqrt(),
            vdv_ms175: (self.fourth * self.dt).sqrt().sqrt(),
        }
    }
}

/// The comfort figures of an unweighted seat acceleration (m/s²) sampled at `fs`: Wk, then a
/// [`ComfortMeter`] (one pass over the samples, the filter's state in registers).
pub fn weighted_figures(samples: &[f64], fs: f64) -> ComfortFigures {
    let mut filter = WkFilter::new(fs);
    let mut meter = ComfortMeter::new(fs);
    for &a in samples {
        meter.push(filter.filter(a));
    }
    meter.figures()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1/3-octave band centres from 0.5 to 80 Hz (base 10: 10^(n/10) Hz).
    fn band_centres() -> impl Iterator<Item = f64> {
        (-3..=19).map(|n| 10f64.powf(n as f64 / 10.0))
    }

    fn db(x: f64) -> f64 {
        20.0 * x.log10()
    }

    #[test]
    fn digital_wk_follows_the_analogue_gain_within_half_a_decibel() {
        let filter = WkFilter::new(SAMPLE_RATE_HZ);
        for f in band_centres() {
            let (digital, analogue) = (filter.gain(f), wk_analogue_gain(f));
            let error = db(digital) - db(analogue);
            assert!(error.abs() < 0.5, "{f:.2} Hz: {error:.3} dB");
        }
    }

    #[test]
    fn analogue_wk_matches_the_standards_table_of_weights() {
        // ISO 2631-1:1997 Table 3, Wk × 1000 at the nominal band centres 0.5 … 80 Hz.
        let table = [
            418.0, 459.0, 477.0, 482.0, 484.0, 494.0, 531.0, 631.0, 804.0, 967.0, 1039.0, 1054.0,
            1036.0, 988.0, 902.0, 768.0, 636.0, 513.0, 405.0, 314.0, 246.0, 186.0, 132.0,
        ];
        for (f, w) in band_centres().zip(table) {
            let gain = 1000.0 * wk_analogue_gain(f);
            assert!((gain / w - 1.0).abs() < 0.02, "{f:.2} Hz: {gain:.1} vs {w}");
        }
    }

    #[test]
    fn the_filter_passes_a_sine_with_the_weighting_gain() {
        // 4 Hz, near Wk's maximum: after the start-up transient the output's amplitude is the
        // digital gain.
        let mut filter = WkFilter::new(SAMPLE_RATE_HZ);
        let f = 4.0;
        let mut peak: f64 = 0.0;
        for k in 0..20_000 {
            let t = k as f64 / SAMPLE_RATE_HZ;
            let y = filter.filter((2.0 * PI * f * t).sin());
            if t > 15.0 {
                peak = peak.max(y.abs());
            }
        }
        assert!((peak / filter.gain(f) - 1.0).abs() < 1e-3, "{peak}");
    }

    /// The meter's figures of `signal` sampled at SAMPLE_RATE_HZ over `duration` s.
    fn meter_of(signal: impl Fn(f64) -> f64, duration: f64) -> ComfortFigures {
        let mut meter = ComfortMeter::new(SAMPLE_RATE_HZ);
        let n = (duration * SAMPLE_RATE_HZ).round() as usize;
        for k in 0..n {
            meter.push(signal(k as f64 / SAMPLE_RATE_HZ));
        }
        meter.figures()
    }

    #[test]
    fn a_sine_has_rms_a_over_root_two_and_vdv_from_three_eighths() {
        // A = 2 m/s² at 5 Hz for 4 s (whole periods): every 1 s window holds whole periods.
        let (a, f, duration) = (2.0, 5.0, 4.0);
        let fig = meter_of(|t| a * (2.0 * PI * f * t).sin(), duration);
        assert!((fig.mtvv_ms2 - a / 2f64.sqrt()).abs() < 1e-9, "{fig:?}");
        let vdv = a * (3.0 * duration / 8.0).powf(0.25);
        assert!((fig.vdv_ms175 - vdv).abs() < 1e-9, "{fig:?} vs {vdv}");
        assert!((fig.peak_ms2 - a).abs() < 1e-12, "{fig:?}");
    }

    #[test]
    fn a_half_sine_shock_has_its_peak_dose_and_one_second_rms() {
        // One half-sine of A = 5 m/s² lasting d = 0.1 s, then quiet: ∫a⁴ = A⁴·3d/8 and the
        // 1 s window holding the whole shock has mean square A²·d/2 / 1 s.
        let (a, d) = (5.0, 0.1);
        let shock = |t: f64| if t < d { a * (PI * t / d).sin() } else { 0.0 };
        let fig = meter_of(shock, 3.0);
        assert!((fig.peak_ms2 - a).abs() < 1e-12, "{fig:?}");
        let vdv = a * (3.0 * d / 8.0).powf(0.25);
        assert!((fig.vdv_ms175 - vdv).abs() < 1e-9, "{fig:?} vs {vdv}");
        let mtvv = a * (d / 2.0 / MTVV_WINDOW_S).sqrt();
        assert!((fig.mtvv_ms2 - mtvv).abs() < 1e-9, "{fig:?} vs {mtvv}");
    }

    #[test]
    fn the_running_rms_forgets_what_left_the_window() {
        // 1 m/s² for 0.5 s, then 3 m/s² for 2 s: the largest 1 s RMS is the last second's, 3.
        let fig = meter_of(|t| if t < 0.5 { 1.0 } else { 3.0 }, 2.5);
        assert!((fig.mtvv_ms2 - 3.0).abs() < 1e-9, "{fig:?}");
    }
}
