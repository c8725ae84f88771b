//! Cover profiles of docs/model.md §1: their height p(ξ) above the road and the geometry the
//! tyre models need (segments, corners, the visible part of a pressed cover).

use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// Shape of the cover, uncompressed, leading edge at ξ = 0 (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    /// Ramp up over l1, flat over l2, ramp down over l3 (m); L = l1 + l2 + l3.
    FlatTop {
        /// Height of the flat top above the road (m; thesis 0.0889).
        h: f64,
        /// Length of the leading ramp along the road (m).
        l1: f64,
        /// Length of the flat top (m; 0 for a triangular cover).
        l2: f64,
        /// Length of the trailing ramp (m).
        l3: f64,
    },
    /// Circular arc of chord `l` and rise `h` (m).
    Circular {
        /// Rise of the arc above the road (m).
        h: f64,
        /// Chord: the cover's length L along the road (m).
        l: f64,
    },
    /// Parabola p = 4hξ(l−ξ)/l² (m).
    Parabolic {
        /// Height at the middle (m).
        h: f64,
        /// The cover's length L along the road (m).
        l: f64,
    },
}

impl Profile {
    /// The thesis prototype: h = 3.5 in, L = 14.5 in, 30° ramps (docs/model.md §1).
    pub fn thesis() -> Self {
        let h = 0.0889;
        let ramp = h * 3f64.sqrt(); // h / tan 30°
        Profile::FlatTop {
            h,
            l1: ramp,
            l2: 0.3683 - 2.0 * ramp,
            l3: ramp,
        }
    }

    /// Height of the uncompressed cover's top (m).
    pub fn height(&self) -> f64 {
        match *self {
            Profile::FlatTop { h, .. }
            | Profile::Circular { h, .. }
            | Profile::Parabolic { h, .. } => h,
        }
    }

    /// Length of the cover along the direction of travel, L (m).
    pub fn length(&self) -> f64 {
        match *self {
            Profile::FlatTop { l1, l2, l3, .. } => l1 + l2 + l3,
            Profile::Circular { l, .. } | Profile::Parabolic { l, .. } => l,
        }
    }

    /// The profile seen driving the other way: l1 and l3 swap (docs/model.md §5).
    pub fn mirrored(&self) -> Self {
        match *self {
            Profile::FlatTop { h, l1, l2, l3 } => Profile::FlatTop {
                h,
                l1: l3,
                l2,
                l3: l1,
            },
            other => other,
        }
    }

    /// Checks the dimensions; the error names the profile key.
    pub fn validate(&self) -> Result<()> {
        const MAX_HEIGHT_M: f64 = 0.3;
        const MAX_LENGTH_M: f64 = 20.0;
        let bad = |key: &str, value: f64, expected: &'static str| CoreError::InvalidParameter {
            what: "profile",
            key: key.to_string(),
            value,
            expected,
        };
        // Speed bumps, humps and tables: at most 0.3 m high and 20 m long, the bounds of the
        // model's road-profile geometry (docs/model.md §1, §4) with room to spare.
        let height = |key: &str, value: f64| {
            if value > 0.0 && value <= MAX_HEIGHT_M {
                Ok(())
            } else {
                Err(bad(key, value, "a height above 0 m, at most 0.3 m"))
            }
        };
        let length = |key: &str, value: f64, zero_ok: bool| {
            if (value > 0.0 || (zero_ok && value == 0.0)) && value <= MAX_LENGTH_M {
                Ok(())
            } else if zero_ok {
                Err(bad(key, value, "a length of at least 0 m, at most 20 m"))
            } else {
                Err(bad(key, value, "a length above 0 m, at most 20 m"))
            }
        };
        match *self {
            Profile::FlatTop { h, l1, l2, l3 } => {
                height("h", h)?;
                length("l1", l1, false)?;
                length("l3", l3, false)?;
                length("l2", l2, true)?;
                Ok(())
            }
            Profile::Circular { h, l } => {
                height("h", h)?;
                length("l", l, false)?;
                if h > l / 2.0 {
                    return Err(bad(
                        "h",
                        h,
                        "a rise of at most half the chord l (a circular arc)",
                    ));
                }
                Ok(())
            }
            Profile::Parabolic { h, l } => {
                height("h", h)?;
                length("l", l, false)
            }
        }
    }
}

/// Largest number of corners a cover polyline has (flat top: 4).
pub const MAX_VERTICES: usize = 4;

/// A profile in the form the tyre models use.
#[derive(Debug, Clone, Copy)]
pub enum CoverShape {
    /// Piecewise linear: `n` vertices (ξ, p), first and last at p = 0, interior ones convex.
    Polyline {
        /// The corners (ξ along the road, p height above it; m), from the leading edge; only
        /// the first `n` are used.
        vertices: [(f64, f64); MAX_VERTICES],
        /// How many corners there are (3 for a triangle, 4 for a flat top).
        n: usize,
    },
    /// Smooth cap shape.
    Curve(Curve),
}

/// A smooth cap-shaped profile, extended past its ends by its end tangents (negative there).
#[derive(Debug, Clone, Copy)]
pub enum Curve {
    /// p = 4hξ(l−ξ)/l² ([`Profile::Parabolic`]).
    Parabolic {
        /// Height at the middle (m).
        h: f64,
        /// Length along the road (m).
        l: f64,
    },
    /// Arc of radius `rho` whose centre is at (l/2, h − rho).
    Circular {
        /// Rise above the road (m).
        h: f64,
        /// Chord along the road (m).
        l: f64,
        /// Arc radius, (l²/4 + h²)/(2h) (m).
        rho: f64,
    },
}

impl CoverShape {
    /// The tyre models' form of `profile`: a flat top as a polyline, the others as curves.
    pub fn new(profile: &Profile) -> Self {
        match *profile {
            Profile::FlatTop { h, l1, l2, l3 } => {
                let mut vertices = [(0.0, 0.0); MAX_VERTICES];
                vertices[1] = (l1, h);
                let n = if l2 > 0.0 {
                    vertices[2] = (l1 + l2, h);
                    vertices[3] = (l1 + l2 + l3, 0.0);
                    4
                } else {
                    vertices[2] = (l1 + l3, 0.0);
                    3
                };
                CoverShape::Polyline { vertices, n }
            }
            Profile::Parabolic { h, l } => CoverShape::Curve(Curve::Parabolic { h, l }),
            Profile::Circular { h, l } => CoverShape::Curve(Curve::Circular {
                h,
                l,
                rho: (l * l / 4.0 + h * h) / (2.0 * h),
            }),
        }
    }

    /// Cover length L (m).
    pub fn length(&self) -> f64 {
        match self {
            CoverShape::Polyline { vertices, n } => vertices[n - 1].0,
            CoverShape::Curve(c) => c.length(),
        }
    }

    /// Height of the uncompressed cover at ξ, extended linearly (negative) beyond its ends, so
    /// that `p_ext(ξ) − s` changes sign exactly where a point follower meets the pressed cover.
    pub fn p_ext(&self, xi: f64) -> f64 {
        match self {
            CoverShape::Polyline { .. } => {
                let k = self.segment_at(xi);
                let (m, x0, y0) = self.segment_line(k);
                y0 + m * (xi - x0)
            }
            CoverShape::Curve(c) => c.p(xi),
        }
    }

    /// Index of the polyline segment whose ξ-range holds `xi` (clamped to the end segments).
    pub fn segment_at(&self, xi: f64) -> usize {
        match self {
            CoverShape::Polyline { vertices, n } => (1..n - 1)
                .find(|&k| xi < vertices[k].0)
                .map_or(n - 2, |k| k - 1),
            CoverShape::Curve(_) => 0,
        }
    }

    /// Segment k as (slope m, ξ of its start, p of its start).
    pub fn segment_line(&self, k: usize) -> (f64, f64, f64) {
        match self {
            CoverShape::Polyline { vertices, .. } => {
                let (x0, y0) = vertices[k];
                let (x1, y1) = vertices[k + 1];
                ((y1 - y0) / (x1 - x0), x0, y0)
            }
            CoverShape::Curve(_) => (0.0, 0.0, 0.0),
        }
    }

    /// Where the pressed cover (stroke s) rises above the road: [ξ_a, ξ_b], with p(ξ_a) = p(ξ_b) = s.
    pub fn visible_range(&self, s: f64) -> (f64, f64) {
        match self {
            CoverShape::Polyline { vertices, n } => {
                let (m0, _, _) = self.segment_line(0);
                let (ml, _, _) = self.segment_line(n - 2);
                (s / m0, vertices[n - 1].0 + s / ml)
            }
            CoverShape::Curve(c) => c.visible_range(s),
        }
    }
}

impl Curve {
    /// Cover length L along the road (m).
    pub fn length(&self) -> f64 {
        match *self {
            Curve::Parabolic { l, .. } | Curve::Circular { l, .. } => l,
        }
    }

    fn end_slope(&self) -> f64 {
        match *self {
            Curve::Parabolic { h, l } => 4.0 * h / l,
            Curve::Circular { h, l, rho } => (l / 2.0) / (rho - h),
        }
    }

    /// p(ξ), extended by the end tangents outside [0, l].
    pub fn p(&self, xi: f64) -> f64 {
        let l = self.length();
        if xi < 0.0 {
            return self.end_slope() * xi;
        }
        if xi > l {
            return -self.end_slope() * (xi - l);
        }
        match *self {
            Curve::Parabolic { h, l } => 4.0 * h * xi * (l - xi) / (l * l),
            Curve::Circular { h, l, rho } => {
                let d = xi - l / 2.0;
                h - rho + (rho * rho - d * d).max(0.0).sqrt()
            }
        }
    }

    /// p'(ξ) and p''(ξ), with the same extension.
    pub fn slope_and_curvature(&self, xi: f64) -> (f64, f64) {
        let l = self.length();
        if xi < 0.0 {
            return (self.end_slope(), 0.0);
        }
        if xi > l {
            return (-self.end_slope(), 0.0);
        }
        match *self {
            Curve::Parabolic { h, l } => (4.0 * h * (l - 2.0 * xi) / (l * l), -8.0 * h / (l * l)),
            Curve::Circular { l, rho, .. } => {
                let d = xi - l / 2.0;
                let root = (rho * rho - d * d).max(1e-300).sqrt();
                (-d / root, -rho * rho / (root * root * root))
            }
        }
    }

    fn visible_range(&self, s: f64) -> (f64, f64) {
        let l = self.length();
        let xa = match *self {
            Curve::Parabolic { h, l } => l / 2.0 * (1.0 - (1.0 - s / h).max(0.0).sqrt()),
            Curve::Circular { h, l, rho } => {
                let dy = s - (h - rho);
                l / 2.0 - (rho * rho - dy * dy).max(0.0).sqrt()
            }
        };
        (xa, l - xa)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_profile_has_the_thesis_dimensions() {
        let Profile::FlatTop { h, l1, l2, l3 } = Profile::thesis() else {
            panic!("flat top expected")
        };
        assert!((l1 - 0.15398).abs() < 1e-5 && (l3 - l1).abs() < 1e-15);
        assert!((l2 - 0.06034).abs() < 1e-5);
        assert!((h + 0.0 - 0.0889).abs() < 1e-12);
        assert!((Profile::thesis().length() - 0.3683).abs() < 1e-12);
    }

    #[test]
    fn curves_meet_the_road_at_their_ends_and_peak_at_h() {
        for profile in [
            Profile::Circular { h: 0.08, l: 0.5 },
            Profile::Parabolic { h: 0.08, l: 0.5 },
        ] {
            let CoverShape::Curve(c) = CoverShape::new(&profile) else {
                panic!("curve expected")
            };
            assert!(c.p(0.0).abs() < 1e-12 && c.p(0.5).abs() < 1e-12);
            assert!((c.p(0.25) - 0.08).abs() < 1e-12);
            let (xa, xb) = c.visible_range(0.03);
            assert!((c.p(xa) - 0.03).abs() < 1e-12 && (c.p(xb) - 0.03).abs() < 1e-12);
        }
    }

    #[test]
    fn pressed_flat_top_shows_between_its_ramps() {
        let shape = CoverShape::new(&Profile::thesis());
        let (xa, xb) = shape.visible_range(0.02);
        assert!((shape.p_ext(xa) - 0.02).abs() < 1e-12);
        assert!((shape.p_ext(xb) - 0.02).abs() < 1e-12);
        assert!(shape.p_ext(-0.1) < 0.0 && shape.p_ext(0.5) < 0.0);
    }
}
