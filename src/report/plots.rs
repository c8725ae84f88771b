//! Pictures for people: a crossing (thesis Figs. 6-1/6-3), a study (Figs. 6-12/6-13, 6-16) and
//! the charts of a run's report. SVG or PNG, drawn by the program itself with a bundled font
//! (DejaVu Sans). Each series has its own colour (Okabe–Ito), dash pattern and marker, so that
//! series stay apart when printed in grey, and its legend entry is drawn by the same code as the
//! series. In SVG each series and each legend entry is a `<g class="series">` or
//! `<g class="legend-entry">` carrying its `data-name`, its dashes as `stroke-dasharray`.

use crate::output::write_file;
use crate::report::style::{escape, tick_label, Colour, BLUE, SERIES};
use anyhow::{anyhow, bail, Result};
use bumpyield_core::CrossingSample;
use image::ImageEncoder;
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

mod svg;

impl From<Colour> for RGBColor {
    fn from(Colour(r, g, b): Colour) -> Self {
        RGBColor(r, g, b)
    }
}

/// Dash patterns in pixels (on, off, on, off...), solid first and the faint dotted one late;
/// each has an even length.
const DASHES: [&[u32]; 8] = [
    &[],
    &[10, 4],
    &[12, 3, 2, 3],
    &[18, 5],
    &[5, 3],
    &[2, 3],
    &[12, 3, 2, 3, 2, 3],
    &[18, 4, 5, 4],
];
const MARKERS: [Marker; 8] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Diamond,
    Marker::Cross,
    Marker::TriangleDown,
    Marker::Plus,
    Marker::Ring,
];
const GREY: RGBColor = RGBColor(110, 110, 110);
const MARK_GREY: RGBColor = RGBColor(150, 150, 150);
const FONT: &str = "sans-serif";
const LINE_W: u32 = 2;
const MARKER_R: i32 = 4;
/// Chart margin and the room the y tick labels and the y axis title take, in pixels.
const MARGIN: i32 = 10;
const Y_AREA: i32 = 78;
/// Legend layout: the sample line's length, row height, font size.
const SAMPLE_W: i32 = 40;
const LEGEND_ROW: i32 = 20;
const LEGEND_FONT: u32 = 13;
/// Axle contact labels: font size and row height.
const MARK_FONT: u32 = 12;
const MARK_ROW: i32 = 15;

type Plot = std::result::Result<(), String>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Registers the bundled font once.
fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Something that can be drawn on any plotters backend.
pub trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot;
}

/// The figure as an SVG document.
pub fn svg_string<F: Figure>(figure: &F) -> Result<String> {
    fonts();
    let document = svg::Document::begin(figure.size());
    {
        let area = svg::Backend::new(figure.size()).into_drawing_area();
        figure
            .draw(&area)
            .map_err(|e| anyhow!("cannot draw the figure: {e}"))?;
        area.present()
            .map_err(|e| anyhow!("cannot draw the figure: {e}"))?;
    }
    Ok(document.end())
}

/// Writes the figure to `path` (`.svg` or `.png`), atomically (see [`write_file`]); `flag`
/// names the option for errors.
pub fn save<F: Figure>(figure: &F, path: &Path, flag: &str) -> Result<()> {
    fonts();
    let bytes = match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => svg_string(figure)?.into_bytes(),
        Some("png") => png_bytes(figure)?,
        _ => bail!(
            "{flag} {}: expected a file name ending in .svg or .png",
            path.display()
        ),
    };
    write_file(path, &bytes, flag)
}

/// The figure as PNG bytes: drawn into memory, then encoded.
fn png_bytes<F: Figure>(figure: &F) -> Result<Vec<u8>> {
    let (w, h) = figure.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        figure
            .draw(&area)
            .map_err(|e| anyhow!("cannot draw the figure: {e}"))?;
        area.present()
            .map_err(|e| anyhow!("cannot draw the figure: {e}"))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ColorType::Rgb8)
        .map_err(|e| anyhow!("cannot encode the PNG: {e}"))?;
    Ok(png)
}

/// A linear or logarithmic axis over [lo, hi].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Axis {
    Linear(f64, f64),
    Log(f64, f64),
}

impl Axis {
    /// A linear axis over the values with 6 % to spare (from zero when `from_zero` and no value
    /// is negative), never empty.
    fn linear(values: impl Iterator<Item = f64>, from_zero: bool) -> Axis {
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            return Axis::Linear(0.0, 1.0);
        }
        let span = hi - lo;
        let pad = if span > 1e-9 * hi.abs().max(lo.abs()) && span > 0.0 {
            span * 0.06
        } else {
            (hi.abs() * 0.1).max(1.0)
        };
        let lo = if from_zero && lo >= 0.0 {
            0.0
        } else {
            lo - pad
        };
        Axis::Linear(lo, hi + pad)
    }

    /// A logarithmic axis over the positive values with a quarter to spare at each end.
    fn log(values: impl Iterator<Item = f64>) -> Axis {
        let (lo, hi) = values
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        if !lo.is_finite() {
            return Axis::Log(0.1, 1.0);
        }
        Axis::Log(lo / 1.25, hi * 1.25)
    }

    /// Whether a value can be drawn on the axis.
    fn holds(self, v: f64) -> bool {
        v.is_finite() && (matches!(self, Axis::Linear(..)) || v > 0.0)
    }

    /// Where a value lies along the axis, 0 at its start and 1 at its end.
    fn fraction(self, v: f64) -> f64 {
        match self {
            Axis::Linear(lo, hi) => (v - lo) / (hi - lo),
            Axis::Log(lo, hi) => (v / lo).ln() / (hi / lo).ln(),
        }
    }

    /// The decimals its tick labels need at most (ticks are 1, 2 or 5 × a power of ten).
    fn decimals(self) -> usize {
        let scale = match self {
            Axis::Linear(lo, hi) => hi - lo,
            Axis::Log(lo, _) => lo,
        };
        (4.0 - scale.log10().floor()).clamp(0.0, 12.0) as usize
    }
}

/// The width of a text in pixels, estimated from its length: DejaVu Sans averages a little
/// under 0.6 em per character, and plotters' font size `size` is an em of `size / 1.24` pixels
/// (the SVG's `font-size`).
fn text_width(text: &str, size: u32) -> i32 {
    (text.chars().count() as f64 * 0.6 * f64::from(size) / 1.24).ceil() as i32
}

/// One named series of (x, y) points.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// What series k looks like: its colour, dash pattern and marker.
#[derive(Debug, Clone, Copy)]
struct Look {
    colour: RGBColor,
    dash: &'static [u32],
    marker: Marker,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Diamond,
    Cross,
    TriangleDown,
    Plus,
    Ring,
}

/// Series k's look. Colour, dash and marker each go through their eight in turn; from the
/// ninth series on the dashes and markers are shifted a step per round, so that the first 64
/// series all look different.
fn look(k: usize) -> Look {
    let (colour, round) = (k % 8, k / 8);
    Look {
        colour: SERIES[colour].into(),
        dash: DASHES[(colour + round) % 8],
        marker: MARKERS[(colour + 2 * round) % 8],
    }
}

/// The pieces of a polyline its dash pattern draws, starting with a dash at the first point
/// as SVG's `stroke-dasharray` does.
fn dash_pieces(points: &[(i32, i32)], pattern: &[u32]) -> Vec<Vec<(i32, i32)>> {
    let mut pieces = Vec::new();
    let mut piece: Vec<(i32, i32)> = points.first().copied().into_iter().collect();
    let (mut phase, mut left) = (0usize, f64::from(pattern[0]));
    for pair in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (pair[0], pair[1]);
        let (dx, dy) = (f64::from(x1 - x0), f64::from(y1 - y0));
        let length = dx.hypot(dy);
        let mut done = 0.0;
        while length - done > left {
            done += left;
            let at = (
                (f64::from(x0) + dx * done / length).round() as i32,
                (f64::from(y0) + dy * done / length).round() as i32,
            );
            if phase % 2 == 0 {
                piece.push(at);
                pieces.push(std::mem::take(&mut piece));
            } else {
                piece = vec![at];
            }
            phase = (phase + 1) % pattern.len();
            left = f64::from(pattern[phase]);
        }
        left -= length - done;
        if phase % 2 == 0 {
            piece.push((x1, y1));
        }
    }
    if phase % 2 == 0 && piece.len() > 1 {
        pieces.push(piece);
    }
    pieces
}

/// Draws a polyline in a look's colour and dashes (pixel coordinates of `area`). In SVG it is
/// one polyline with a `stroke-dasharray`; in a bitmap its dashes are drawn one by one.
fn draw_line<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: Vec<(i32, i32)>,
    look: &Look,
) -> Plot {
    let style = look.colour.stroke_width(LINE_W);
    if look.dash.is_empty() || svg::drawing() {
        let dashes: Vec<String> = look.dash.iter().map(u32::to_string).collect();
        svg::markup(&format!(
            "<g stroke-dasharray=\"{}\">\n",
            if dashes.is_empty() {
                "none".to_string()
            } else {
                dashes.join(" ")
            }
        ));
        area.draw(&PathElement::new(points, style)).map_err(err)?;
        svg::markup("</g>\n");
        return Ok(());
    }
    for piece in dash_pieces(&points, look.dash) {
        area.draw(&PathElement::new(piece, style)).map_err(err)?;
    }
    Ok(())
}

/// Draws a look's marker centred on a pixel of `area`.
fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    look: &Look,
) -> Plot {
    let (c, r) = (look.colour, MARKER_R);
    svg::markup("<g class=\"marker\">\n");
    let lines = |a: [(i32, i32); 2], b: [(i32, i32); 2]| -> Plot {
        area.draw(&PathElement::new(a.to_vec(), c.stroke_width(2)))
            .map_err(err)?;
        area.draw(&PathElement::new(b.to_vec(), c.stroke_width(2)))
            .map_err(err)
    };
    match look.marker {
        Marker::Circle => area
            .draw(&Circle::new((x, y), r, c.filled()))
            .map_err(err)?,
        Marker::Ring => area
            .draw(&Circle::new((x, y), r, c.stroke_width(2)))
            .map_err(err)?,
        Marker::Square => area
            .draw(&Rectangle::new(
                [(x - r + 1, y - r + 1), (x + r - 1, y + r - 1)],
                c.filled(),
            ))
            .map_err(err)?,
        Marker::Triangle => area
            .draw(&Polygon::new(
                vec![(x, y - r - 1), (x + r + 1, y + r), (x - r - 1, y + r)],
                c.filled(),
            ))
            .map_err(err)?,
        Marker::TriangleDown => area
            .draw(&Polygon::new(
                vec![(x, y + r + 1), (x - r - 1, y - r), (x + r + 1, y - r)],
                c.filled(),
            ))
            .map_err(err)?,
        Marker::Diamond => area
            .draw(&Polygon::new(
                vec![
                    (x, y - r - 1),
                    (x + r + 1, y),
                    (x, y + r + 1),
                    (x - r - 1, y),
                ],
                c.filled(),
            ))
            .map_err(err)?,
        Marker::Cross => lines(
            [(x - r, y - r), (x + r, y + r)],
            [(x - r, y + r), (x + r, y - r)],
        )?,
        Marker::Plus => lines(
            [(x - r - 1, y), (x + r + 1, y)],
            [(x, y - r - 1), (x, y + r + 1)],
        )?,
    }
    svg::markup("</g>\n");
    Ok(())
}

/// Axle contact labels laid out in rows above a panel: each label starts beside its line
/// (or ends beside it near the right edge) and goes one row below every earlier label whose
/// text it would touch or whose line it would cross, so that none overprints another.
#[derive(Debug, Clone, PartialEq)]
struct MarkLabels {
    /// Per label: its line's x, its text's left edge, its row (0 at the top).
    placed: Vec<(i32, i32, usize)>,
    rows: usize,
}

fn lay_out_marks(marks: &[(f64, String)], x: Axis, area_w: i32) -> MarkLabels {
    let left = MARGIN + Y_AREA;
    let width = (area_w - MARGIN - left).max(1);
    let mut placed: Vec<(i32, i32, usize)> = Vec::new();
    let mut boxes: Vec<(i32, i32)> = Vec::new();
    for (at, label) in marks.iter().filter(|m| !m.1.is_empty()) {
        let line = left + (x.fraction(*at) * f64::from(width)).round() as i32;
        let w = text_width(label, MARK_FONT);
        let start = if line + 3 + w > area_w - MARGIN {
            line - 3 - w
        } else {
            line + 3
        };
        let row = placed
            .iter()
            .zip(&boxes)
            .filter(|((other_line, _, _), (a, b))| {
                let touches = start < b + 4 && *a < start + w + 4;
                let crosses = (*a <= line && line <= *b)
                    || (start <= *other_line && *other_line <= start + w);
                touches || crosses
            })
            .map(|((_, _, r), _)| r + 1)
            .max()
            .unwrap_or(0);
        placed.push((line, start, row));
        boxes.push((start, start + w));
    }
    let rows = placed.iter().map(|p| p.2 + 1).max().unwrap_or(0);
    MarkLabels { placed, rows }
}

/// One panel of line series.
struct Panel<'a> {
    x: Axis,
    y: Axis,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [Series],
    /// The look of the first series (the next ones take the following looks).
    first_look: usize,
    /// Least horizontal distance between two markers of a series, in pixels.
    marker_gap: i32,
    /// Vertical lines at these x; labelled ones get their labels in rows above the panel.
    marks: &'a [(f64, String)],
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Plot {
    match (p.x, p.y) {
        (Axis::Linear(a, b), Axis::Linear(c, d)) => panel_on(area, p, a..b, c..d),
        (Axis::Linear(a, b), Axis::Log(c, d)) => panel_on(area, p, a..b, log_range(c, d)),
        (Axis::Log(a, b), Axis::Linear(c, d)) => panel_on(area, p, log_range(a, b), c..d),
        (Axis::Log(a, b), Axis::Log(c, d)) => panel_on(area, p, log_range(a, b), log_range(c, d)),
    }
}

/// A logarithmic range with its ticks at 1, 2 and 5 times the powers of ten when it spans
/// four decades or fewer (at the powers of ten alone when more), its light grid lines at the
/// other whole multiples.
fn log_range(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let dense = (hi / lo).log10() <= 4.0;
    let (mut ticks, mut grid) = (Vec::new(), Vec::new());
    let mut power = 10f64.powf(lo.log10().floor());
    for _ in 0..40 {
        if power > hi {
            break;
        }
        for m in 1..10 {
            let v = power * f64::from(m);
            if v < lo || v > hi {
                continue;
            }
            if m == 1 || (dense && (m == 2 || m == 5)) {
                ticks.push(v);
            } else {
                grid.push(v);
            }
        }
        power *= 10.0;
    }
    (lo..hi)
        .log_scale()
        .with_key_points(ticks)
        .with_light_points(grid)
}

fn panel_on<DB, X, Y>(area: &DrawingArea<DB, Shift>, p: &Panel, x: X, y: Y) -> Plot
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let labels = lay_out_marks(p.marks, p.x, area.dim_in_pixel().0 as i32);
    let band = labels.rows as i32 * MARK_ROW;
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .margin_top(MARGIN + band)
        .x_label_area_size(if p.x_label.is_empty() { 22 } else { 42 })
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    let (x_decimals, y_decimals) = (p.x.decimals(), p.y.decimals());
    let x_tick = |v: &f64| tick_label(*v, x_decimals);
    let y_tick = |v: &f64| tick_label(*v, y_decimals);
    chart
        .configure_mesh()
        .x_desc(p.x_label)
        .y_desc(p.y_label)
        .x_label_formatter(&x_tick)
        .y_label_formatter(&y_tick)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .max_light_lines(1)
        .draw()
        .map_err(err)?;
    let base = area.get_base_pixel();
    let pixel = |q: (f64, f64)| {
        let (px, py) = chart.backend_coord(&q);
        (px - base.0, py - base.1)
    };
    let (y_lo, y_hi) = match p.y {
        Axis::Linear(a, b) | Axis::Log(a, b) => (a, b),
    };
    for (at, _) in p.marks {
        let line = vec![pixel((*at, y_lo)), pixel((*at, y_hi))];
        area.draw(&PathElement::new(line, MARK_GREY.stroke_width(1)))
            .map_err(err)?;
    }
    let labelled = p.marks.iter().filter(|m| !m.1.is_empty());
    for ((at, label), (_, start, row)) in labelled.zip(&labels.placed) {
        let top = MARGIN + *row as i32 * MARK_ROW;
        let line_x = pixel((*at, y_hi)).0;
        area.draw(&PathElement::new(
            vec![(line_x, top), (line_x, MARGIN + band)],
            MARK_GREY.stroke_width(1),
        ))
        .map_err(err)?;
        let style = (FONT, MARK_FONT)
            .into_font()
            .color(&GREY)
            .pos(Pos::new(HPos::Left, VPos::Top));
        area.draw(&Text::new(label.clone(), (*start, top), style))
            .map_err(err)?;
    }
    for (k, s) in p.series.iter().enumerate() {
        let look = look(p.first_look + k);
        svg::markup(&series_group(&s.name));
        for run in s.points.split(|&(px, py)| !p.x.holds(px) || !p.y.holds(py)) {
            let mut points: Vec<(i32, i32)> = run.iter().map(|&q| pixel(q)).collect();
            points.dedup();
            if points.len() == 1 {
                points.push(points[0]);
            }
            if !points.is_empty() {
                draw_line(area, points, &look)?;
            }
        }
        if !s.name.is_empty() {
            let mut last: Option<i32> = None;
            for &q in s.points.iter().filter(|q| p.x.holds(q.0) && p.y.holds(q.1)) {
                let at = pixel(q);
                if last.is_none_or(|x| (at.0 - x).abs() >= p.marker_gap) {
                    draw_marker(area, at, &look)?;
                    last = Some(at.0);
                }
            }
        }
        svg::markup("</g>\n");
    }
    Ok(())
}

/// What a reader should know about a panel's series that the lines cannot show: a series that
/// lies exactly on an earlier one, points a logarithmic axis cannot draw.
fn panel_notes(what: &str, series: &[Series], y: Axis) -> Vec<String> {
    let mut notes = Vec::new();
    for (j, s) in series.iter().enumerate() {
        let same = series[..j].iter().find(|earlier| {
            earlier.points.len() == s.points.len()
                && earlier.points.iter().zip(&s.points).all(|(a, b)| {
                    a.0 == b.0 && (a.1 - b.1).abs() <= 1e-9 * a.1.abs().max(b.1.abs())
                })
        });
        if let Some(earlier) = same {
            notes.push(format!("{what}: {} lies on {}", s.name, earlier.name));
        }
    }
    let hidden = series
        .iter()
        .flat_map(|s| &s.points)
        .filter(|q| !y.holds(q.1))
        .count();
    if hidden > 0 {
        notes.push(format!(
            "{what}: {} at zero or below, not drawn on the logarithmic axis",
            crate::output::count(hidden as u64, "point")
        ));
    }
    notes
}

/// The legend column's width for these names (none when no series is named).
fn legend_width(names: impl Iterator<Item = impl AsRef<str>>) -> i32 {
    names
        .map(|n| text_width(n.as_ref(), LEGEND_FONT))
        .filter(|w| *w > 0)
        .max()
        .map_or(0, |w| (w + SAMPLE_W + 34).max(150))
}

/// The SVG group of a series, named for tests and tooltips.
fn series_group(name: &str) -> String {
    format!(
        "<g class=\"series\" data-name=\"{0}\"><title>{0}</title>\n",
        escape(name)
    )
}

/// Draws a legend at `top` of the legend column: one entry per named series, drawn by the same
/// code as the series (line, dashes, marker when `markers`), series k in look `first + k`.
/// Returns the bottom of what it drew.
fn draw_legend<DB: DrawingBackend>(
    column: &DrawingArea<DB, Shift>,
    top: i32,
    series: &[Series],
    first: usize,
    markers: bool,
) -> std::result::Result<i32, String> {
    let named: Vec<(usize, &Series)> = series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.name.is_empty())
        .collect();
    if named.is_empty() {
        return Ok(top);
    }
    let width = column.dim_in_pixel().0 as i32;
    let bottom = top + LEGEND_ROW * named.len() as i32 + 8;
    column
        .draw(&Rectangle::new(
            [(4, top), (width - MARGIN, bottom)],
            RGBColor(160, 160, 160).stroke_width(1),
        ))
        .map_err(err)?;
    for (row, (k, s)) in named.iter().enumerate() {
        let look = look(first + *k);
        let y = top + 4 + LEGEND_ROW * row as i32 + LEGEND_ROW / 2;
        svg::markup(&format!(
            "<g class=\"legend-entry\" data-name=\"{}\">\n",
            escape(&s.name)
        ));
        draw_line(column, vec![(12, y), (12 + SAMPLE_W, y)], &look)?;
        if markers {
            draw_marker(column, (12 + SAMPLE_W / 2, y), &look)?;
        }
        let style = (FONT, LEGEND_FONT)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        column
            .draw(&Text::new(s.name.clone(), (20 + SAMPLE_W, y), style))
            .map_err(err)?;
        svg::markup("</g>\n");
    }
    Ok(bottom)
}

/// Draws notes under `top` in the legend column, wrapped to its width; returns their bottom.
fn draw_notes<DB: DrawingBackend>(
    column: &DrawingArea<DB, Shift>,
    top: i32,
    notes: &[String],
) -> std::result::Result<i32, String> {
    let width = column.dim_in_pixel().0 as i32 - MARGIN - 8;
    let mut y = top + 8;
    for note in notes {
        let mut line = String::new();
        let mut lines = Vec::new();
        for word in note.split(' ') {
            let longer = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if text_width(&longer, MARK_FONT) > width && !line.is_empty() {
                lines.push(std::mem::replace(&mut line, word.to_string()));
            } else {
                line = longer;
            }
        }
        lines.push(line);
        for text in lines {
            let style = (FONT, MARK_FONT)
                .into_font()
                .color(&GREY)
                .pos(Pos::new(HPos::Left, VPos::Top));
            column.draw(&Text::new(text, (8, y), style)).map_err(err)?;
            y += MARK_ROW;
        }
        y += 4;
    }
    Ok(y)
}

/// Fills the figure white and writes its title: the first line bold, the next ones (the
/// fixed inputs) plain. Returns the area below.
fn title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
) -> std::result::Result<DrawingArea<DB, Shift>, String> {
    area.fill(&WHITE).map_err(err)?;
    let lines: Vec<&str> = text.lines().collect();
    let height = 36 + 20 * lines.len().saturating_sub(1) as i32;
    let (top, rest) = area.split_vertically(height);
    for (i, line) in lines.iter().enumerate() {
        let font = if i == 0 {
            // Not `.style(Bold)`, which keeps the regular face for bitmaps.
            FontDesc::new(FONT.into(), 18.0, FontStyle::Bold)
        } else {
            (FONT, 15).into_font()
        };
        top.draw(&Text::new(line.to_string(), (12, 10 + 22 * i as i32), font))
            .map_err(err)?;
    }
    Ok(rest)
}

/// One crossing on a shared time axis: cover stroke, cover vs generator speed (the MMR's engage
/// and release), power, body acceleration; grey lines where an axle starts or stops loading
/// the cover, labelled above the first panel.
pub struct CrossingFigure<'a> {
    pub title: String,
    pub samples: &'a [CrossingSample],
    pub axles: usize,
}

impl CrossingFigure<'_> {
    fn contacts(&self) -> Vec<(f64, String)> {
        let mut marks = Vec::new();
        let mut before = 0u8;
        for s in self.samples {
            let changed = before ^ s.axles_on_cover;
            for i in (0..self.axles).filter(|i| changed & (1 << i) != 0) {
                let on = s.axles_on_cover & (1 << i) != 0;
                marks.push((
                    s.t_s,
                    format!("axle {} {}", i + 1, if on { "on" } else { "off" }),
                ));
            }
            before = s.axles_on_cover;
        }
        marks
    }

    fn series(&self, name: &str, f: impl Fn(&CrossingSample) -> f64) -> Series {
        Series {
            name: name.to_string(),
            points: self.samples.iter().map(|s| (s.t_s, f(s))).collect(),
        }
    }
}

/// A panel of the crossing figure: its series, the look of the first, its y and x axis titles
/// and its vertical marks.
type CrossingPanel<'a> = (&'a [Series], usize, &'a str, &'a str, &'a [(f64, String)]);

impl Figure for CrossingFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 1200)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot {
        let area = title(area, &self.title)?;
        let time = Axis::Linear(0.0, self.samples.last().map_or(1.0, |s| s.t_s));
        let marks = self.contacts();
        let unlabelled: Vec<(f64, String)> =
            marks.iter().map(|(t, _)| (*t, String::new())).collect();
        let stroke = [self.series("", |s| 1000.0 * s.stroke_m)];
        let speeds = [
            self.series("cover v", |s| s.cover_speed_mps),
            self.series("generator u", |s| s.generator_speed_mps),
        ];
        let power = [
            self.series("generated", |s| s.power_gen_w),
            self.series("to the load", |s| s.power_load_w),
        ];
        let accel = [self.series("", |s| s.body_accel_g)];
        // Each named quantity has a look of its own across the figure.
        let panels: [CrossingPanel; 4] = [
            (&stroke, 0, "cover stroke (mm)", "", &marks),
            (&speeds, 0, "speed at the rack (m/s)", "", &unlabelled),
            (
                &power,
                2,
                "power generated, to the load (W)",
                "",
                &unlabelled,
            ),
            (&accel, 0, "body acceleration (g)", "time (s)", &unlabelled),
        ];
        let (w, h) = area.dim_in_pixel();
        let legend_w = legend_width(panels.iter().flat_map(|p| p.0).map(|s| &s.name));
        let (plots, column) = area.split_horizontally(w as i32 - legend_w);
        let band = lay_out_marks(&marks, time, w as i32 - legend_w).rows as i32 * MARK_ROW;
        let panel_h = (h as i32 - band) / 4;
        let mut rest = (plots, column);
        for (i, (series, first_look, y_label, x_label, marks)) in panels.into_iter().enumerate() {
            let height = panel_h + if i == 0 { band } else { 0 };
            let (plot, plots_below) = rest.0.split_vertically(height);
            let (slot, column_below) = rest.1.split_vertically(height);
            let y = Axis::linear(
                series.iter().flat_map(|s| s.points.iter().map(|q| q.1)),
                false,
            );
            draw_panel(
                &plot,
                &Panel {
                    x: time,
                    y,
                    x_label,
                    y_label,
                    series,
                    first_look,
                    marker_gap: 70,
                    marks,
                },
            )?;
            let top = if i == 0 { band } else { 0 } + MARGIN;
            let bottom = draw_legend(&slot, top, series, first_look, true)?;
            draw_notes(&slot, bottom, &panel_notes(y_label, series, y))?;
            rest = (plots_below, column_below);
        }
        Ok(())
    }
}

/// A study: energy to the load and peak generated power against one swept variable, one
/// labelled series per combination of the others. The title's lines after the first name
/// the inputs held fixed.
pub struct StudyFigure {
    pub title: String,
    pub x_label: String,
    pub log_x: bool,
    /// Both panels' values on logarithmic axes (for studies mixing a motorcycle and a truck).
    pub log_y: bool,
    pub series: Vec<(String, Vec<StudyPoint>)>,
}

/// One point of a study: the swept value, energy to the load (J), peak generated power (W).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyPoint {
    pub x: f64,
    pub energy_j: f64,
    pub peak_w: f64,
}

impl StudyFigure {
    fn pick(&self, f: fn(&StudyPoint) -> f64) -> Vec<Series> {
        self.series
            .iter()
            .map(|(n, pts)| Series {
                name: n.clone(),
                points: pts.iter().map(|p| (p.x, f(p))).collect(),
            })
            .collect()
    }

    fn y_axis(&self, series: &[Series]) -> Axis {
        let values = series.iter().flat_map(|s| s.points.iter().map(|q| q.1));
        if self.log_y {
            Axis::log(values)
        } else {
            Axis::linear(values, true)
        }
    }
}

impl Figure for StudyFigure {
    fn size(&self) -> (u32, u32) {
        (1100, 820)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot {
        let area = title(area, &self.title)?;
        let xs = self.series.iter().flat_map(|(_, p)| p.iter().map(|q| q.x));
        let x = if self.log_x {
            Axis::log(xs)
        } else {
            Axis::linear(xs, false)
        };
        let energy = self.pick(|p| p.energy_j);
        let power = self.pick(|p| p.peak_w);
        let (w, _) = area.dim_in_pixel();
        let legend_w = legend_width(self.series.iter().map(|s| &s.0));
        let (plots, column) = area.split_horizontally(w as i32 - legend_w);
        let plots = plots.split_evenly((2, 1));
        let slots = column.split_evenly((2, 1));
        let panels = [
            (&energy, "energy to the load per crossing (J)", ""),
            (&power, "peak generated power (W)", self.x_label.as_str()),
        ];
        let mut below_legend = draw_legend(&slots[0], MARGIN, &energy, 0, true)?;
        for (i, (series, y_label, x_label)) in panels.into_iter().enumerate() {
            let y = self.y_axis(series);
            draw_panel(
                &plots[i],
                &Panel {
                    x,
                    y,
                    x_label,
                    y_label,
                    series,
                    first_look: 0,
                    marker_gap: 6,
                    marks: &[],
                },
            )?;
            let what = if i == 0 { "energy" } else { "peak power" };
            // Notes for the lower panel start at its top, unless the legend reaches further.
            let offset = slots[i].get_base_pixel().1 - slots[0].get_base_pixel().1;
            let top = (below_legend - offset).max(MARGIN);
            let bottom = draw_notes(&slots[i], top, &panel_notes(what, series, y))?;
            below_legend = bottom + offset;
        }
        Ok(())
    }
}

/// The y axis of a bar or column chart: from zero to the tallest value with room to spare.
fn bar_axis_top(values: impl Iterator<Item = f64>, room: f64) -> f64 {
    let top = values.filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    if top > 0.0 {
        top * room
    } else {
        1.0
    }
}

/// A bar chart of named values (one series), e.g. kWh per day type.
pub struct BarFigure {
    pub title: String,
    pub y_label: String,
    pub bars: Vec<(String, f64)>,
    /// Horizontal reference lines with labels (e.g. P50 and P90).
    pub marks: Vec<(String, f64)>,
}

impl Figure for BarFigure {
    fn size(&self) -> (u32, u32) {
        (720, 380)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot {
        let area = title(area, &self.title)?;
        let n = self.bars.len().max(1);
        let top = bar_axis_top(
            self.bars
                .iter()
                .map(|b| b.1)
                .chain(self.marks.iter().map(|m| m.1)),
            1.15,
        );
        let marks: Vec<Series> = self
            .marks
            .iter()
            .map(|(name, v)| Series {
                name: name.clone(),
                points: vec![(-0.5, *v), (n as f64 - 0.5, *v)],
            })
            .collect();
        let (w, _) = area.dim_in_pixel();
        let legend_w = legend_width(marks.iter().map(|s| &s.name));
        let (plot, column) = area.split_horizontally(w as i32 - legend_w);
        let mut chart = ChartBuilder::on(&plot)
            .margin(MARGIN)
            .x_label_area_size(40)
            .y_label_area_size(Y_AREA)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0.0..top)
            .map_err(err)?;
        let names: Vec<String> = self.bars.iter().map(|b| b.0.clone()).collect();
        let label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        let decimals = Axis::Linear(0.0, top).decimals();
        let y_tick = |v: &f64| tick_label(*v, decimals);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&label)
            .y_label_formatter(&y_tick)
            .y_desc(self.y_label.as_str())
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .max_light_lines(1)
            .draw()
            .map_err(err)?;
        chart
            .draw_series(self.bars.iter().enumerate().map(|(i, (_, v))| {
                let x = i as f64;
                Rectangle::new(
                    [(x - 0.35, 0.0), (x + 0.35, *v)],
                    RGBColor::from(BLUE).filled(),
                )
            }))
            .map_err(err)?;
        let base = plot.get_base_pixel();
        for (k, s) in marks.iter().enumerate() {
            // The reference lines take the looks from vermilion on, apart from the blue bars.
            let look = look(k + 2);
            let points = s
                .points
                .iter()
                .map(|q| {
                    let (x, y) = chart.backend_coord(q);
                    (x - base.0, y - base.1)
                })
                .collect();
            svg::markup(&series_group(&s.name));
            draw_line(&plot, points, &look)?;
            svg::markup("</g>\n");
        }
        draw_legend(&column, MARGIN, &marks, 2, false)?;
        Ok(())
    }
}

/// Columns over a continuous axis (a histogram or an hourly profile): (left, right, height).
pub struct ColumnFigure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub columns: Vec<(f64, f64, f64)>,
}

impl Figure for ColumnFigure {
    fn size(&self) -> (u32, u32) {
        (720, 380)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot {
        let area = title(area, &self.title)?;
        let x0 = self
            .columns
            .iter()
            .map(|c| c.0)
            .fold(f64::INFINITY, f64::min);
        let x1 = self
            .columns
            .iter()
            .map(|c| c.1)
            .fold(f64::NEG_INFINITY, f64::max);
        let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
        let top = bar_axis_top(self.columns.iter().map(|c| c.2), 1.1);
        let mut chart = ChartBuilder::on(&area)
            .margin(MARGIN)
            .x_label_area_size(42)
            .y_label_area_size(Y_AREA)
            .build_cartesian_2d(x0..x1, 0.0..top)
            .map_err(err)?;
        let (x_decimals, y_decimals) = (
            Axis::Linear(x0, x1).decimals(),
            Axis::Linear(0.0, top).decimals(),
        );
        let x_tick = |v: &f64| tick_label(*v, x_decimals);
        let y_tick = |v: &f64| tick_label(*v, y_decimals);
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .x_label_formatter(&x_tick)
            .y_label_formatter(&y_tick)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .max_light_lines(1)
            .draw()
            .map_err(err)?;
        chart
            .draw_series(self.columns.iter().map(|&(a, b, h)| {
                let gap = (b - a) * 0.06;
                Rectangle::new(
                    [(a + gap, 0.0), (b - gap, h)],
                    RGBColor::from(BLUE).filled(),
                )
            }))
            .map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_no_spurious_decimals_nor_minus_zero() {
        let cases = [
            (12000.0, 0, "12 000"),
            (12000.0, 4, "12 000"),
            (1500.5, 3, "1 500.5"),
            (-1500.5, 3, "-1 500.5"),
            (0.5, 5, "0.5"),
            (0.30000000000000004, 5, "0.3"),
            (-0.0, 3, "0"),
            (-0.00001, 3, "0"),
            (2.0, 4, "2"),
            (999.0, 1, "999"),
            (1_234_567.0, 0, "1 234 567"),
            (-20.0, 2, "-20"),
        ];
        for (value, decimals, expected) in cases {
            assert_eq!(
                tick_label(value, decimals),
                expected,
                "{value} with {decimals}"
            );
        }
    }

    #[test]
    fn axes_ask_for_the_decimals_their_ticks_need() {
        // 0..12 000 J: whole numbers; 0..0.4 g: ticks of 0.05 need two of the four decimals.
        assert_eq!(Axis::Linear(0.0, 12_000.0).decimals(), 0);
        assert_eq!(tick_label(0.05, Axis::Linear(-0.4, 0.3).decimals()), "0.05");
        assert_eq!(
            tick_label(0.002, Axis::Log(0.0015, 10.0).decimals()),
            "0.002"
        );
    }

    #[test]
    fn sixty_four_series_all_look_different() {
        let looks: Vec<(RGBColor, &[u32], Marker)> = (0..64)
            .map(look)
            .map(|l| (l.colour, l.dash, l.marker))
            .collect();
        for (i, a) in looks.iter().enumerate() {
            assert!(
                looks[..i].iter().all(|b| b != a),
                "series {i} repeats an earlier look"
            );
        }
        // The first eight differ in each of colour, dash and marker.
        for i in 0..8 {
            for j in 0..i {
                let (a, b) = (look(i), look(j));
                assert!(a.colour != b.colour && a.dash != b.dash && a.marker != b.marker);
            }
        }
    }

    #[test]
    fn dashes_follow_the_pattern_along_the_line() {
        // 0..40 px with 10 on, 4 off: dashes at 0-10, 14-24 (over the corner) and 28-38.
        let pieces = dash_pieces(&[(0, 0), (20, 0), (40, 0)], &[10, 4]);
        let spans: Vec<(i32, i32)> = pieces.iter().map(|p| (p[0].0, p[p.len() - 1].0)).collect();
        assert_eq!(spans, vec![(0, 10), (14, 24), (28, 38)]);
    }

    #[test]
    fn a_series_lying_on_another_and_points_a_log_axis_cannot_draw_are_told() {
        let series = |name: &str, ys: [f64; 3]| Series {
            name: name.to_string(),
            points: [2.0, 5.0, 8.0].into_iter().zip(ys).collect(),
        };
        let peak = [
            series("mmr=true", [380.0, 930.0, 1400.0]),
            series("mmr=false", [380.0, 930.0, 1400.0]),
            series("heavy", [0.0, 20.0, 1400.0]),
        ];
        let y = Axis::log(peak.iter().flat_map(|s| s.points.iter().map(|q| q.1)));
        assert_eq!(
            panel_notes("peak power", &peak, y),
            [
                "peak power: mmr=false lies on mmr=true",
                "peak power: 1 point at zero or below, not drawn on the logarithmic axis"
            ]
        );
        let linear = Axis::linear(peak.iter().flat_map(|s| s.points.iter().map(|q| q.1)), true);
        assert_eq!(
            panel_notes("peak power", &peak[1..], linear),
            Vec::<String>::new()
        );
    }

    #[test]
    fn close_axle_labels_go_to_rows_of_their_own() {
        // Four contacts within 60 px, as a truck's wheel hops on and off the cover.
        let marks: Vec<(f64, String)> = [
            (0.20, "axle 1 on"),
            (0.21, "axle 1 off"),
            (0.22, "axle 1 on"),
            (0.30, "axle 1 off"),
            (2.0, "axle 2 on"),
        ]
        .iter()
        .map(|(t, l)| (*t, l.to_string()))
        .collect();
        let laid = lay_out_marks(&marks, Axis::Linear(0.0, 4.0), 1000);
        let rows: Vec<usize> = laid.placed.iter().map(|p| p.2).collect();
        assert_eq!(rows, vec![0, 1, 2, 3, 0]);
        assert_eq!(laid.rows, 4);
    }
}
