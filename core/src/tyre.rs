//! The tyre's ground input (docs/model.md §4): a point follower or a rigid disc on G(x, s).
//!
//! The solver keeps, for every axle, the feature of the ground its contact is on (road,
//! a cover segment, a convex cover corner, a smooth cover curve). Between events the
//! right-hand side evaluates that feature's formula alone, so it is smooth; guard functions
//! (positive while the feature holds) tell the solver where the contact moves on.

use crate::profile::{CoverShape, Curve};
use serde::{Deserialize, Serialize};

/// Tyre model (docs/model.md §4). `Disc` is the default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tyre {
    /// The thesis' point follower, g = G(x, s).
    Point,
    /// A rigid disc of radius R_w rolling on G.
    #[default]
    Disc,
}

impl Tyre {
    /// Its name in scenario files and outputs (`point`, `disc`).
    pub fn name(self) -> &'static str {
        match self {
            Tyre::Point => "point",
            Tyre::Disc => "disc",
        }
    }
}

/// Where an axle's contact is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// The road or the frame around a pressed cover: g = 0, the force goes to the road.
    Road,
    /// Polyline segment k of the cover (tangent contact for the disc).
    Segment(usize),
    /// Interior, convex corner k of the cover polyline (disc only).
    Corner(usize),
    /// The smooth cover curve.
    Curve,
}

impl Feature {
    /// Whether a contact on this feature loads the cover (every feature but the road).
    pub fn on_cover(self) -> bool {
        self != Feature::Road
    }
}

/// What a contact guard watches: each is positive while the contact stays on its feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactEdge {
    /// On the road: the cover coming up to the tyre (the point follower: the pressed cover's
    /// surface rising through the road under it; the disc: the two-point contact at the
    /// concave road/cover edge).
    Cover,
    /// On the cover: the feature sinking to the road (for the disc, to the road's envelope).
    Road,
    /// The disc's contact leaving the feature at its start ...
    Start,
    /// ... or at its end; for the point follower on a segment, the next corner of the profile.
    End,
}

/// Ground input of one axle: height g (m, up +), ∂g/∂x, and whether the force goes to the cover
/// (then ∂g/∂s = −1, the whole cover moving down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundInput {
    /// The ground input g_i of docs/model.md §4 (m, up +): the contact point's height for the
    /// point follower, the wheel centre's rise over its flat-road height for the disc.
    pub g: f64,
    /// Its slope along the road, ∂g/∂x (dimensionless).
    pub dg_dx: f64,
    /// ∂²g/∂x², for a cover held against the tyre (docs/model.md §4, edge hold).
    pub d2g_dx2: f64,
    /// Whether the contact is on the cover, so the tyre force goes to it.
    pub on_cover: bool,
}

const ROAD: GroundInput = GroundInput {
    g: 0.0,
    dg_dx: 0.0,
    d2g_dx2: 0.0,
    on_cover: false,
};

/// The tyre model on one cover shape, for a wheel of radius `r_w`.
#[derive(Debug, Clone, Copy)]
pub struct TyreContact {
    /// Point follower or disc.
    pub tyre: Tyre,
    /// The uncompressed cover's shape.
    pub shape: CoverShape,
    /// Tyre radius R_w (m); the point follower ignores it.
    pub r_w: f64,
}

impl TyreContact {
    /// The contact of `tyre`, of radius `r_w` (m), on `shape`.
    pub fn new(tyre: Tyre, shape: CoverShape, r_w: f64) -> Self {
        Self { tyre, shape, r_w }
    }

    /// Ground input of the given feature at road position x and stroke s (the feature's formula,
    /// continued smoothly a little past where it stops being the real contact).
    pub fn eval(&self, feature: Feature, x: f64, s: f64) -> GroundInput {
        match (self.tyre, feature) {
            (_, Feature::Road) => ROAD,
            (Tyre::Point, Feature::Segment(k)) => {
                let (m, x0, y0) = self.shape.segment_line(k);
                cover(y0 + m * (x - x0) - s, m, 0.0)
            }
            (Tyre::Point, _) => match self.shape {
                CoverShape::Curve(c) => {
                    let (m, m2) = c.slope_and_curvature(x);
                    cover(c.p(x) - s, m, m2)
                }
                CoverShape::Polyline { .. } => ROAD,
            },
            (Tyre::Disc, Feature::Segment(k)) => {
                let (m, x0, y0) = self.shape.segment_line(k);
                // Tangent to the line: the centre rides R_w·sqrt(1+m²) above it.
                cover(
                    y0 + m * (x - x0) - s + self.r_w * ((1.0 + m * m).sqrt() - 1.0),
                    m,
                    0.0,
                )
            }
            (Tyre::Disc, Feature::Corner(k)) => {
                let (xc, yc) = self.vertex(k);
                let (rise, slope, curvature) = circle(self.r_w, x - xc);
                cover(yc - s + rise, slope, curvature)
            }
            (Tyre::Disc, Feature::Curve) => match self.shape {
                CoverShape::Curve(c) => {
                    let xi = disc_tangent_point(&c, self.r_w, x);
                    let (rise, _, _) = circle(self.r_w, x - xi);
                    let (m, m2) = c.slope_and_curvature(xi);
                    // g' = p'(ξ*), and ξ* moves with x as 1/X'(ξ*) (see disc_tangent_point).
                    let dxi_dx = 1.0 / (1.0 - self.r_w * m2 / (1.0 + m * m).powf(1.5));
                    cover(c.p(xi) - s + rise, m, m2 * dxi_dx)
                }
                CoverShape::Polyline { .. } => ROAD,
            },
        }
    }

    /// The feature that really carries the tyre at (x, s).
    pub fn locate(&self, x: f64, s: f64) -> Feature {
        match self.tyre {
            Tyre::Point => self.locate_point(x, s),
            Tyre::Disc => {
                let range = self.shape.visible_range(s);
                match self.best_cover_contact(x, s, range) {
                    Some((g, feature)) if g > self.road_envelope(x, range) => feature,
                    _ => Feature::Road,
                }
            }
        }
    }

    /// Visits the guards of `feature` (each positive while the contact stays on it) with what
    /// each watches.
    pub fn guards(&self, feature: Feature, x: f64, s: f64, out: &mut impl FnMut(ContactEdge, f64)) {
        self.visit_guards(feature, x, s, None, out);
    }

    /// The guard of `feature` that watches `edge` alone, as [`TyreContact::guards`] gives it
    /// (the others are not worked out); 0 where `feature` has no such guard.
    pub fn guard(&self, feature: Feature, x: f64, s: f64, edge: ContactEdge) -> f64 {
        let mut value = 0.0;
        self.visit_guards(feature, x, s, Some(edge), &mut |_, g| value = g);
        value
    }

    /// Visits the guards of `feature`, or with `only` just that one.
    fn visit_guards(
        &self,
        feature: Feature,
        x: f64,
        s: f64,
        only: Option<ContactEdge>,
        out: &mut impl FnMut(ContactEdge, f64),
    ) {
        let want = |edge: ContactEdge| only.is_none_or(|o| o == edge);
        match self.tyre {
            Tyre::Point => self.point_guards(feature, x, s, want, out),
            Tyre::Disc => self.disc_guards(feature, x, s, want, out),
        }
    }

    /// Road position from which this tyre can first touch the cover (a breakpoint for the solver).
    pub fn reach(&self) -> f64 {
        match self.tyre {
            Tyre::Point => 0.0,
            Tyre::Disc => self.r_w,
        }
    }

    fn vertex(&self, k: usize) -> (f64, f64) {
        match self.shape {
            CoverShape::Polyline { vertices, .. } => vertices[k],
            CoverShape::Curve(_) => (0.0, 0.0),
        }
    }

    fn locate_point(&self, x: f64, s: f64) -> Feature {
        if x <= 0.0 || x >= self.shape.length() || self.shape.p_ext(x) <= s {
            return Feature::Road;
        }
        match self.shape {
            CoverShape::Polyline { .. } => Feature::Segment(self.shape.segment_at(x)),
            CoverShape::Curve(_) => Feature::Curve,
        }
    }

    fn point_guards(
        &self,
        feature: Feature,
        x: f64,
        s: f64,
        want: impl Fn(ContactEdge) -> bool,
        out: &mut impl FnMut(ContactEdge, f64),
    ) {
        use ContactEdge::{Cover, End, Road};
        match feature {
            Feature::Road if want(Cover) => out(Cover, s - self.shape.p_ext(x)),
            Feature::Road => {}
            _ => {
                if want(Road) {
                    out(Road, self.eval(feature, x, s).g);
                }
                if let (Feature::Segment(k), CoverShape::Polyline { vertices, n }) =
                    (feature, self.shape)
                {
                    if k + 2 < n && want(End) {
                        out(End, vertices[k + 1].0 - x); // the next corner of the profile
                    }
                }
            }
        }
    }

    fn disc_guards(
        &self,
        feature: Feature,
        x: f64,
        s: f64,
        want: impl Fn(ContactEdge) -> bool,
        out: &mut impl FnMut(ContactEdge, f64),
    ) {
        use ContactEdge::{Cover, End, Road, Start};
        let range = self.shape.visible_range(s);
        if feature == Feature::Road {
            if want(Cover) {
                // The two-point contact at the concave road/cover edge (docs/model.md §4).
                let road = self.road_envelope(x, range);
                let cover = self
                    .best_cover_contact(x, s, range)
                    .map_or(-self.r_w, |(g, _)| g);
                out(Cover, road - cover);
            }
            return;
        }
        if want(Road) {
            out(
                Road,
                self.eval(feature, x, s).g - self.road_envelope(x, range),
            );
        }
        if !(want(Start) || want(End)) {
            return;
        }
        let (xa, xb) = range;
        // Where the contact is, and the feature's start and end on the same scale.
        let (at, start, end) = match (feature, self.shape) {
            (Feature::Segment(k), CoverShape::Polyline { vertices, n }) => {
                let (m, _, _) = self.shape.segment_line(k);
                let xi = x + tangent_offset(m, self.r_w);
                let start = if k == 0 { xa } else { vertices[k].0 };
                let end = if k + 2 == n { xb } else { vertices[k + 1].0 };
                (xi, start, end)
            }
            (Feature::Corner(k), CoverShape::Polyline { vertices, .. }) => {
                let (m_in, _, _) = self.shape.segment_line(k - 1);
                let (m_out, _, _) = self.shape.segment_line(k);
                let start = vertices[k].0 - tangent_offset(m_in, self.r_w);
                let end = vertices[k].0 - tangent_offset(m_out, self.r_w);
                (x, start, end)
            }
            (Feature::Curve, CoverShape::Curve(c)) => (disc_tangent_point(&c, self.r_w, x), xa, xb),
            _ => return,
        };
        if want(Start) {
            out(Start, at - start);
        }
        if want(End) {
            out(End, end - at);
        }
    }

    /// Best contact of the disc with the visible cover: (g, feature), or None when the best
    /// is only the cover's edge (a point at road level, which the road carries). `(xa, xb)` is
    /// the visible range of the cover at stroke s.
    fn best_cover_contact(&self, x: f64, s: f64, (xa, xb): (f64, f64)) -> Option<(f64, Feature)> {
        if x < xa - self.r_w || x > xb + self.r_w || xa >= xb {
            return None;
        }
        let r = self.r_w;
        match self.shape {
            CoverShape::Curve(c) => {
                let xi = disc_tangent_point(&c, r, x);
                (xa..=xb)
                    .contains(&xi)
                    .then(|| (self.eval(Feature::Curve, x, s).g, Feature::Curve))
            }
            CoverShape::Polyline { vertices, n } => {
                let mut best: Option<(f64, Feature)> = None;
                let mut offer = |g: f64, f: Feature| {
                    if best.is_none_or(|(b, _)| g > b) {
                        best = Some((g, f));
                    }
                };
                for k in 0..n - 1 {
                    let (m, _, _) = self.shape.segment_line(k);
                    let lo = if k == 0 { xa } else { vertices[k].0 };
                    let hi = if k + 2 == n { xb } else { vertices[k + 1].0 };
                    let xi = x + tangent_offset(m, r);
                    if (lo..=hi).contains(&xi) {
                        offer(self.eval(Feature::Segment(k), x, s).g, Feature::Segment(k));
                    }
                }
                for (k, &(xc, _)) in vertices.iter().enumerate().take(n - 1).skip(1) {
                    let (m_in, _, _) = self.shape.segment_line(k - 1);
                    let (m_out, _, _) = self.shape.segment_line(k);
                    let from = xc - tangent_offset(m_in, r);
                    let to = xc - tangent_offset(m_out, r);
                    if (from..=to).contains(&x) {
                        offer(self.eval(Feature::Corner(k), x, s).g, Feature::Corner(k));
                    }
                }
                best
            }
        }
    }

    /// Upper envelope of the disc on the road and frame alone: 0 where the wheel centre is over
    /// the road, less where it is over the visible cover (then only the cover's edges reach it).
    fn road_envelope(&self, x: f64, (xa, xb): (f64, f64)) -> f64 {
        if x <= xa || x >= xb {
            return 0.0;
        }
        let nearest = (x - xa).min(xb - x);
        circle(self.r_w, nearest).0
    }

    /// How far the contact on `feature` is from touching road and cover at once (m).
    pub fn two_point_gap(&self, feature: Feature, x: f64, s: f64) -> f64 {
        let road = match self.tyre {
            Tyre::Point => 0.0,
            Tyre::Disc => self.road_envelope(x, self.shape.visible_range(s)),
        };
        (self.eval(feature, x, s).g - road).abs()
    }

    /// Ground height where the road meets the pressed cover's feature, as a function of x:
    /// the stroke c₀(x) at which the tyre touches both (docs/model.md §4, edge hold), with its
    /// first and second derivatives.
    pub fn edge_stroke(&self, feature: Feature, x: f64) -> GroundInput {
        self.eval(feature, x, 0.0)
    }
}

fn cover(g: f64, dg_dx: f64, d2g_dx2: f64) -> GroundInput {
    GroundInput {
        g,
        dg_dx,
        d2g_dx2,
        on_cover: true,
    }
}

/// Horizontal offset from the wheel centre to its tangent point on a line of slope m.
fn tangent_offset(m: f64, r: f64) -> f64 {
    m * r / (1.0 + m * m).sqrt()
}

/// A disc of radius r resting on a point at horizontal distance dx: (rise of the centre above
/// the point, minus R), its slope and its curvature in x. Clamped at −r beyond the disc's reach.
fn circle(r: f64, dx: f64) -> (f64, f64, f64) {
    let q = r * r - dx * dx;
    if q <= 0.0 {
        return (-r, 0.0, 0.0);
    }
    let root = q.sqrt();
    (root - r, -dx / root, -r * r / (q * root))
}

/// Tangent point ξ of a disc of radius r whose centre is above x on a cap-shaped curve: solves
/// ξ − r·p'(ξ)/sqrt(1 + p'(ξ)²) = x by Newton's method (the left side grows monotonically).
fn disc_tangent_point(c: &Curve, r: f64, x: f64) -> f64 {
    let mut xi = x;
    for _ in 0..60 {
        let (m, m2) = c.slope_and_curvature(xi);
        let q = (1.0 + m * m).sqrt();
        let residual = xi - r * m / q - x;
        let derivative = 1.0 - r * m2 / (q * q * q);
        let step = residual / derivative;
        xi -= step;
        if step.abs() < 1e-14 {
            break;
        }
    }
    xi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::Profile;

    fn brute_force_disc(shape: &CoverShape, r: f64, x: f64, s: f64) -> f64 {
        let n = 200_000;
        (0..=n)
            .map(|i| {
                let xi = x - r + 2.0 * r * i as f64 / n as f64;
                let ground = if xi > 0.0 && xi < shape.length() {
                    (shape.p_ext(xi) - s).max(0.0)
                } else {
                    0.0
                };
                ground + (r * r - (x - xi) * (x - xi)).max(0.0).sqrt() - r
            })
            .fold(f64::MIN, f64::max)
    }

    #[test]
    fn disc_envelope_matches_brute_force_on_every_profile() {
        let profiles = [
            Profile::thesis(),
            Profile::Circular { h: 0.07, l: 0.6 },
            Profile::Parabolic { h: 0.07, l: 0.6 },
        ];
        for profile in profiles {
            let contact = TyreContact::new(Tyre::Disc, CoverShape::new(&profile), 0.32);
            for s in [0.0, 0.02, 0.05] {
                for i in 0..200 {
                    let x = -0.4 + 1.4 * i as f64 / 200.0;
                    let feature = contact.locate(x, s);
                    let g = contact.eval(feature, x, s).g;
                    let expected = brute_force_disc(&contact.shape, 0.32, x, s);
                    assert!(
                        (g - expected).abs() < 2e-6,
                        "{profile:?} x={x} s={s}: {g} vs {expected} ({feature:?})"
                    );
                }
            }
        }
    }

    #[test]
    fn point_follower_rides_the_pressed_cover() {
        let contact = TyreContact::new(Tyre::Point, CoverShape::new(&Profile::thesis()), 0.32);
        assert_eq!(contact.locate(-0.01, 0.0), Feature::Road);
        assert_eq!(contact.locate(0.05, 0.01), Feature::Segment(0));
        assert_eq!(contact.locate(0.05, 0.04), Feature::Road);
        assert_eq!(contact.locate(0.18, 0.04), Feature::Segment(1));
        let g = contact.eval(Feature::Segment(0), 0.1, 0.01).g;
        assert!((g - (0.1 / 3f64.sqrt() - 0.01)).abs() < 1e-12);
    }

    #[test]
    fn guards_are_positive_on_the_located_feature() {
        let contact = TyreContact::new(Tyre::Disc, CoverShape::new(&Profile::thesis()), 0.32);
        for i in 0..100 {
            let x = -0.4 + 1.2 * (i as f64 + 0.5) / 100.0;
            let feature = contact.locate(x, 0.01);
            let mut values = Vec::new();
            contact.guards(feature, x, 0.01, &mut |edge, v| values.push((edge, v)));
            assert!(
                values.iter().all(|&(_, v)| v >= -1e-12),
                "x={x} {feature:?}: {values:?}"
            );
            for (edge, v) in values {
                assert_eq!(contact.guard(feature, x, 0.01, edge), v, "{edge:?}");
            }
        }
    }
}
