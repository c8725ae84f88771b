//! The scan report's pictures, drawn as plain SVG: the network map (every lane in light grey,
//! the candidates coloured by yearly energy, the best labelled) and the ranking's bars.

use crate::report::style::{escape, sequential, FONT, INK, SEQUENTIAL};
use std::fmt::Write;

/// Width of the map (px); its height follows the network's shape, at most [`MAP_MAX_H`].
const MAP_W: f64 = 1000.0;
const MAP_MAX_H: f64 = 900.0;
const MAP_PAD: f64 = 30.0;
/// Height of the legend strip below the map (px).
const LEGEND_H: f64 = 50.0;
/// A label's letters (px): their width is estimated as `LABEL_CHAR_W` per character.
const LABEL_FONT_PX: f64 = 11.0;
const LABEL_CHAR_W: f64 = 6.6;
/// A candidate on the map: its lane shape (network coordinates), its yearly energy and, for
/// the best, its label.
pub struct MapLane<'a> {
    pub shape: &'a [(f64, f64)],
    pub kwh_per_year: f64,
    pub label: Option<String>,
}

/// Network coordinates to the picture's (y down).
struct Frame {
    min_x: f64,
    max_y: f64,
    scale: f64,
    height: f64,
}

impl Frame {
    fn fit(lanes: &[Vec<(f64, f64)>]) -> Self {
        let points = || lanes.iter().flatten();
        let fold = |f: fn(f64, f64) -> f64, start: f64, pick: fn(&(f64, f64)) -> f64| {
            points().map(pick).fold(start, f)
        };
        let (min_x, max_x) = (
            fold(f64::min, f64::INFINITY, |p| p.0),
            fold(f64::max, f64::NEG_INFINITY, |p| p.0),
        );
        let (min_y, max_y) = (
            fold(f64::min, f64::INFINITY, |p| p.1),
            fold(f64::max, f64::NEG_INFINITY, |p| p.1),
        );
        let (w, h) = ((max_x - min_x).max(1.0), (max_y - min_y).max(1.0));
        let inner_w = MAP_W - 2.0 * MAP_PAD;
        let scale = (inner_w / w).min((MAP_MAX_H - 2.0 * MAP_PAD) / h);
        let scale = if scale.is_finite() { scale } else { 1.0 };
        Self {
            min_x: if min_x.is_finite() { min_x } else { 0.0 },
            max_y: if max_y.is_finite() { max_y } else { 0.0 },
            scale,
            height: h * scale + 2.0 * MAP_PAD,
        }
    }

    fn at(&self, p: (f64, f64)) -> (f64, f64) {
        (
            MAP_PAD + (p.0 - self.min_x) * self.scale,
            MAP_PAD + (self.max_y - p.1) * self.scale,
        )
    }

    fn polyline(&self, shape: &[(f64, f64)]) -> String {
        let mut points = String::new();
        for &p in shape {
            let (x, y) = self.at(p);
            let _ = write!(points, "{x:.1},{y:.1} ");
        }
        points.trim_end().to_string()
    }
}

/// A label's box: left, top, right, bottom (px).
type LabelBox = (f64, f64, f64, f64);

fn overlaps(a: LabelBox, b: LabelBox) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Where a label of `width` goes near the point `(x, y)`: the first of eight places around it
/// that overlaps no label placed before (else the first place).
fn place_label(x: f64, y: f64, width: f64, placed: &[LabelBox]) -> LabelBox {
    let h = LABEL_FONT_PX + 2.0;
    let offsets = [
        (6.0, -h - 2.0),
        (6.0, 4.0),
        (-width - 6.0, -h - 2.0),
        (-width - 6.0, 4.0),
        (-width / 2.0, -2.0 * h - 4.0),
        (-width / 2.0, h + 6.0),
        (12.0, -h / 2.0),
        (-width - 12.0, -h / 2.0),
    ];
    let boxes = offsets.map(|(dx, dy)| (x + dx, y + dy, x + dx + width, y + dy + h));
    boxes
        .iter()
        .copied()
        .find(|b| !placed.iter().any(|p| overlaps(*b, *p)))
        .unwrap_or(boxes[0])
}

/// The midpoint of a polyline (by its drawn length).
fn midpoint(shape: &[(f64, f64)]) -> (f64, f64) {
    let total: f64 = shape
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum();
    let mut left = total / 2.0;
    for w in shape.windows(2) {
        let len = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        if left <= len && len > 0.0 {
            let t = left / len;
            return (
                w[0].0 + t * (w[1].0 - w[0].0),
                w[0].1 + t * (w[1].1 - w[0].1),
            );
        }
        left -= len;
    }
    shape.first().copied().unwrap_or((0.0, 0.0))
}

/// The network map: `lanes` (every lane's shape, network coordinates) in light grey, the
/// candidates over them coloured by kWh/yr with a legend, the labelled ones labelled.
pub fn network_map(lanes: &[Vec<(f64, f64)>], candidates: &[MapLane<'_>]) -> String {
    let frame = Frame::fit(lanes);
    let height = frame.height + LEGEND_H;
    let mut svg = format!(
        "<svg id=\"map\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{MAP_W:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {MAP_W:.0} {height:.0}\" font-family=\"{FONT}\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<g fill=\"none\" stroke=\"#d0d0d0\" stroke-width=\"1.5\" stroke-linecap=\"round\">\n"
    );
    for shape in lanes {
        let _ = writeln!(svg, "<polyline points=\"{}\"/>", frame.polyline(shape));
    }
    svg.push_str("</g>\n<g fill=\"none\" stroke-width=\"3.5\" stroke-linecap=\"round\">\n");
    let top = candidates
        .iter()
        .map(|c| c.kwh_per_year)
        .fold(0.0, f64::max);
    // Least first, so the best lie on top.
    let mut order: Vec<&MapLane<'_>> = candidates.iter().collect();
    order.sort_by(|a, b| a.kwh_per_year.total_cmp(&b.kwh_per_year));
    for c in &order {
        let share = if top > 0.0 { c.kwh_per_year / top } else { 0.0 };
        let _ = writeln!(
            svg,
            "<polyline points=\"{}\" stroke=\"{}\"><title>{:.3} kWh/yr</title></polyline>",
            frame.polyline(c.shape),
            sequential(share),
            c.kwh_per_year
        );
    }
    let _ = writeln!(
        svg,
        "</g>\n<g font-size=\"11\" fill=\"{INK}\" stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\">"
    );
    let mut placed: Vec<LabelBox> = Vec::new();
    for c in candidates {
        let Some(label) = &c.label else { continue };
        let (x, y) = frame.at(midpoint(c.shape));
        let width = label.chars().count() as f64 * LABEL_CHAR_W;
        let b = place_label(x, y, width, &placed);
        placed.push(b);
        let _ = writeln!(
            svg,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"{INK}\" stroke=\"none\"/><text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            b.0,
            b.3 - 3.0,
            escape(label)
        );
    }
    svg.push_str("</g>\n");
    legend(&mut svg, frame.height, top);
    svg.push_str("</svg>");
    svg
}

/// The colour scale's legend under the map: a gradient from 0 to `top` kWh/yr.
fn legend(svg: &mut String, y: f64, top: f64) {
    let stops: String = (0..SEQUENTIAL.len())
        .map(|i| {
            let share = i as f64 / (SEQUENTIAL.len() - 1) as f64;
            format!(
                "<stop offset=\"{:.0}%\" stop-color=\"{}\"/>",
                100.0 * share,
                sequential(share)
            )
        })
        .collect();
    let _ = writeln!(
        svg,
        "<defs><linearGradient id=\"kwh-scale\">{stops}</linearGradient></defs>\n<g font-size=\"12\" fill=\"{INK}\"><text x=\"{MAP_PAD:.0}\" y=\"{:.1}\">kWh per year</text><rect x=\"{:.0}\" y=\"{:.1}\" width=\"300\" height=\"12\" fill=\"url(#kwh-scale)\" stroke=\"#999\"/><text x=\"{:.0}\" y=\"{:.1}\">0</text><text x=\"{:.0}\" y=\"{:.1}\" text-anchor=\"end\">{top:.1}</text></g>",
        y + 20.0,
        MAP_PAD + 110.0,
        y + 10.0,
        MAP_PAD + 110.0,
        y + 36.0,
        MAP_PAD + 410.0,
        y + 36.0,
    );
}

/// Horizontal bars of the ranking, best first: (name, kWh/yr).
pub fn ranking_bars(bars: &[(String, f64)]) -> String {
    const ROW_H: f64 = 20.0;
    const NAME_W: f64 = 220.0;
    const BAR_W: f64 = 560.0;
    let top = bars.iter().map(|b| b.1).fold(0.0, f64::max);
    let height = ROW_H * bars.len() as f64 + 30.0;
    let mut svg = format!(
        "<svg id=\"site-ranking\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{height:.0}\" font-family=\"{FONT}\" font-size=\"12\">\n<text x=\"0\" y=\"14\">kWh per year, best {} candidates</text>\n",
        NAME_W + BAR_W + 90.0,
        bars.len()
    );
    for (i, (name, kwh)) in bars.iter().enumerate() {
        let y = 24.0 + ROW_H * i as f64;
        let w = if top > 0.0 { BAR_W * kwh / top } else { 0.0 };
        let share = if top > 0.0 { kwh / top } else { 0.0 };
        let _ = writeln!(
            svg,
            "<text x=\"{:.0}\" y=\"{:.1}\" text-anchor=\"end\">{}. {}</text><rect x=\"{NAME_W:.0}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{:.0}\" fill=\"{}\" stroke=\"#888\"/><text x=\"{:.1}\" y=\"{:.1}\">{kwh:.1}</text>",
            NAME_W - 6.0,
            y + 13.0,
            i + 1,
            escape(name),
            ROW_H - 4.0,
            sequential(share),
            NAME_W + w + 4.0,
            y + 13.0
        );
    }
    svg.push_str("</svg>");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_avoid_each_other() {
        let first = place_label(100.0, 100.0, 60.0, &[]);
        let second = place_label(100.0, 100.0, 60.0, &[first]);
        assert!(!overlaps(first, second));
        let shape = [(0.0, 0.0), (10.0, 0.0)];
        let map = network_map(
            &[shape.to_vec()],
            &[MapLane {
                shape: &shape,
                kwh_per_year: 2.0,
                label: Some("1. a_0".into()),
            }],
        );
        assert!(map.starts_with("<svg id=\"map\"") && map.contains("1. a_0"));
        assert!(!map.contains("NaN"));
    }
}
