//! Pictures for people: a crossing (thesis Figs. 6-1/6-3), a study (Figs. 6-12/6-13, 6-16) and
//! the charts of a run's report. SVG or PNG, drawn by the program itself with a bundled font
//! (DejaVu Sans), colours of distinct lightness plus dashes and markers so that series stay
//! apart when printed in grey.

use crate::output::write_file;
use anyhow::{anyhow, bail, Result};
use bumpyield_core::CrossingSample;
use image::ImageEncoder;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Series colours, dark to light (black, blue, vermilion, grey).
const INK: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 90, 170),
    RGBColor(213, 94, 0),
    RGBColor(125, 125, 125),
];
const FONT: &str = "sans-serif";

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
    let mut svg = String::new();
    {
        let area = SVGBackend::with_string(&mut svg, figure.size()).into_drawing_area();
        figure
            .draw(&area)
            .map_err(|e| anyhow!("cannot draw the figure: {e}"))?;
        area.present()
            .map_err(|e| anyhow!("cannot draw the figure: {e}"))?;
    }
    Ok(svg)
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

/// Bounds of the values with a margin, never empty.
fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.02).max(1e-9);
    (lo - pad, hi + pad)
}

/// One named series of (x, y) points.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// Draws line series on one panel: series k in colour k mod 4, dashed from the second on, with
/// markers when `markers` (for studies with few points).
fn line_panel<DB: DrawingBackend, X>(
    area: &DrawingArea<DB, Shift>,
    x: X,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    markers: bool,
    marks: &[(f64, String)],
) -> Plot
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let (y0, y1) = bounds(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(if x_label.is_empty() { 22 } else { 42 })
        .y_label_area_size(72)
        .build_cartesian_2d(x, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for (mark_x, label) in marks {
        let line = vec![(*mark_x, y0), (*mark_x, y1)];
        chart
            .draw_series(std::iter::once(PathElement::new(
                line,
                RGBColor(150, 150, 150).stroke_width(1),
            )))
            .map_err(err)?;
        if !label.is_empty() {
            let text = Text::new(
                label.clone(),
                (*mark_x, y1),
                (FONT, 12).into_font().color(&RGBColor(90, 90, 90)),
            );
            chart.draw_series(std::iter::once(text)).map_err(err)?;
        }
    }
    for (k, s) in series.iter().enumerate() {
        let colour = INK[k % INK.len()];
        let style = colour.stroke_width(2);
        let drawn = if k == 0 {
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), style))
                .map_err(err)?
        } else {
            chart
                .draw_series(DashedLineSeries::new(
                    s.points.iter().copied(),
                    3 + 3 * k as u32,
                    4,
                    style,
                ))
                .map_err(err)?
        };
        drawn
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
        if markers {
            let shape = k / INK.len() % 3;
            chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|&p| -> DynElement<'static, DB, (f64, f64)> {
                            match shape {
                                0 => Circle::new(p, 4, colour.filled()).into_dyn(),
                                1 => TriangleMarker::new(p, 5, colour.filled()).into_dyn(),
                                _ => Cross::new(p, 4, colour.stroke_width(2)).into_dyn(),
                            }
                        }),
                )
                .map_err(err)?;
        }
    }
    if series.len() > 1 || series.first().is_some_and(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

fn title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
) -> std::result::Result<DrawingArea<DB, Shift>, String> {
    area.fill(&WHITE).map_err(err)?;
    let (top, rest) = area.split_vertically(36);
    top.draw(&Text::new(
        text.to_string(),
        (12, 10),
        (FONT, 18).into_font().style(FontStyle::Bold),
    ))
    .map_err(err)?;
    Ok(rest)
}

/// One crossing on a shared time axis: cover stroke, cover vs generator speed (the MMR's engage
/// and release), power, body acceleration; grey lines where an axle starts or stops loading
/// the cover.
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

impl Figure for CrossingFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 1100)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot {
        let area = title(area, &self.title)?;
        let t1 = self.samples.last().map_or(1.0, |s| s.t_s);
        let marks = self.contacts();
        let unlabelled: Vec<(f64, String)> =
            marks.iter().map(|(t, _)| (*t, String::new())).collect();
        let panels = area.split_evenly((4, 1));
        let stroke = [self.series("", |s| 1000.0 * s.stroke_m)];
        line_panel(
            &panels[0],
            0.0..t1,
            "",
            "cover stroke (mm)",
            &stroke,
            false,
            &marks,
        )?;
        let speeds = [
            self.series("cover v", |s| s.cover_speed_mps),
            self.series("generator u", |s| s.generator_speed_mps),
        ];
        line_panel(
            &panels[1],
            0.0..t1,
            "",
            "speed at the rack (m/s)",
            &speeds,
            false,
            &unlabelled,
        )?;
        let power = [
            self.series("generated", |s| s.power_gen_w),
            self.series("to the load", |s| s.power_load_w),
        ];
        line_panel(
            &panels[2],
            0.0..t1,
            "",
            "power (W)",
            &power,
            false,
            &unlabelled,
        )?;
        let accel = [self.series("", |s| s.body_accel_g)];
        line_panel(
            &panels[3],
            0.0..t1,
            "time (s)",
            "body acceleration (g)",
            &accel,
            false,
            &unlabelled,
        )
    }
}

/// A study: energy to the load and peak generated power against one swept variable, one
/// labelled series per combination of the others.
pub struct StudyFigure {
    pub title: String,
    pub x_label: String,
    pub log_x: bool,
    pub series: Vec<(String, Vec<StudyPoint>)>,
}

/// One point of a study: the swept value, energy to the load (J), peak generated power (W).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyPoint {
    pub x: f64,
    pub energy_j: f64,
    pub peak_w: f64,
}

impl Figure for StudyFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 800)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot {
        let area = title(area, &self.title)?;
        let panels = area.split_evenly((2, 1));
        let pick = |f: fn(&StudyPoint) -> (f64, f64)| -> Vec<Series> {
            self.series
                .iter()
                .map(|(n, pts)| Series {
                    name: n.clone(),
                    points: pts.iter().map(f).collect(),
                })
                .collect()
        };
        let energy = pick(|p| (p.x, p.energy_j));
        let power = pick(|p| (p.x, p.peak_w));
        let (x0, x1) = bounds(self.series.iter().flat_map(|(_, p)| p.iter().map(|q| q.x)));
        if self.log_x {
            let (lo, hi) = self
                .series
                .iter()
                .flat_map(|(_, p)| p.iter().map(|q| q.x))
                .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
            let range = (lo * 0.9..hi * 1.1).log_scale();
            line_panel(
                &panels[0],
                range.clone(),
                "",
                "energy to the load per crossing (J)",
                &energy,
                true,
                &[],
            )?;
            line_panel(
                &panels[1],
                range,
                &self.x_label,
                "peak generated power (W)",
                &power,
                true,
                &[],
            )
        } else {
            line_panel(
                &panels[0],
                x0..x1,
                "",
                "energy to the load per crossing (J)",
                &energy,
                true,
                &[],
            )?;
            line_panel(
                &panels[1],
                x0..x1,
                &self.x_label,
                "peak generated power (W)",
                &power,
                true,
                &[],
            )
        }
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
        let top = self
            .bars
            .iter()
            .map(|b| b.1)
            .chain(self.marks.iter().map(|m| m.1))
            .fold(0.0f64, f64::max);
        let top = if top > 0.0 { top * 1.15 } else { 1.0 };
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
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
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&label)
            .y_desc(self.y_label.as_str())
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(self.bars.iter().enumerate().map(|(i, (_, v))| {
                let x = i as f64;
                Rectangle::new([(x - 0.35, 0.0), (x + 0.35, *v)], INK[1].filled())
            }))
            .map_err(err)?;
        for (k, (name, v)) in self.marks.iter().enumerate() {
            let style = INK[(k + 2) % INK.len()].stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(-0.5, *v), (n as f64 - 0.5, *v)],
                    6,
                    4,
                    style,
                ))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
        }
        if !self.marks.is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font((FONT, 13))
                .draw()
                .map_err(err)?;
        }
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
        let top = self.columns.iter().map(|c| c.2).fold(0.0f64, f64::max);
        let top = if top > 0.0 { top * 1.1 } else { 1.0 };
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .x_label_area_size(42)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(self.columns.iter().map(|&(a, b, h)| {
                let gap = (b - a) * 0.06;
                Rectangle::new([(a + gap, 0.0), (b - gap, h)], INK[1].filled())
            }))
            .map_err(err)?;
        Ok(())
    }
}
