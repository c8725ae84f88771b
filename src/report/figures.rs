//! The run report's own figures, drawn as plain SVG (as the scan's map is): rankings with
//! their P50–P90 whiskers, a site's year by day type, the year month by month and the
//! calendar of day types. Each `<svg>` carries the `id` the report's readers and tests find it
//! by.

use crate::report::style::{
    escape, figure, step_decimals, tick_label, tick_step, Colour, BLUE, DAY_TYPES, FONT, INK,
    SKY_BLUE,
};
use crate::scenario::calendar::Calendar;
use chrono::Datelike;
use std::fmt::Write;

const MONTHS: [&str; 12] = [
    "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
];

/// One entry of a ranking: its name, its mean yearly energy and, with replications, its P50
/// and P90.
pub struct Ranked<'a> {
    pub name: &'a str,
    pub kwh: f64,
    pub p50: Option<f64>,
    pub p90: Option<f64>,
}

/// Horizontal bars, best first: each entry's mean kWh/yr, with a whisker from its P90 to its
/// P50 where it has them. `id` names the `<svg>`.
pub fn ranking(id: &str, title: &str, rows: &[Ranked<'_>]) -> String {
    const ROW_H: f64 = 24.0;
    const BAR_W: f64 = 560.0;
    let longest = rows
        .iter()
        .map(|r| r.name.chars().count())
        .max()
        .unwrap_or(0);
    let name_w = (longest as f64 * 7.2 + 40.0).clamp(120.0, 360.0);
    let top = rows
        .iter()
        .flat_map(|r| [Some(r.kwh), r.p50, r.p90])
        .flatten()
        .fold(0.0, f64::max);
    let scale = if top > 0.0 { BAR_W / top } else { 0.0 };
    let whiskers = rows.iter().any(|r| r.p50.is_some());
    let height = 40.0 + ROW_H * rows.len() as f64 + 22.0;
    let width = name_w + BAR_W + 110.0;
    let mut svg = header(id, width, height);
    let _ = writeln!(
        svg,
        "<text x=\"0\" y=\"18\" font-size=\"15\" font-weight=\"bold\">{}</text>",
        escape(title)
    );
    for (i, r) in rows.iter().enumerate() {
        let y = 32.0 + ROW_H * i as f64;
        let w = r.kwh.max(0.0) * scale;
        let _ = writeln!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}. {}</text><rect x=\"{name_w:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{:.0}\" fill=\"{BLUE}\"><title>{} kWh/yr</title></rect>",
            name_w - 6.0,
            y + 14.0,
            i + 1,
            escape(r.name),
            ROW_H - 8.0,
            figure(r.kwh)
        );
        let mut label_x = name_w + w;
        if let (Some(p50), Some(p90)) = (r.p50, r.p90) {
            let (a, b) = (name_w + p90 * scale, name_w + p50 * scale);
            let mid = y + (ROW_H - 8.0) / 2.0;
            let _ = writeln!(
                svg,
                "<g stroke=\"{INK}\" stroke-width=\"1.5\"><line x1=\"{a:.1}\" y1=\"{mid:.1}\" x2=\"{b:.1}\" y2=\"{mid:.1}\"/><line x1=\"{a:.1}\" y1=\"{:.1}\" x2=\"{a:.1}\" y2=\"{:.1}\"/><line x1=\"{b:.1}\" y1=\"{:.1}\" x2=\"{b:.1}\" y2=\"{:.1}\"/><title>P90 {} to P50 {} kWh/yr</title></g>",
                mid - 5.0, mid + 5.0, mid - 5.0, mid + 5.0, figure(p90), figure(p50)
            );
            label_x = label_x.max(a.max(b));
        }
        let _ = writeln!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            label_x + 5.0,
            y + 14.0,
            figure(r.kwh)
        );
    }
    let note = if whiskers {
        "kWh per year. Bar: the mean of the replications; whisker: from P90 (exceeded in 90 % of them) to P50 (the median)."
    } else {
        "kWh per year (one replication: no P50 or P90)."
    };
    let _ = writeln!(
        svg,
        "<text x=\"0\" y=\"{:.1}\" fill=\"#444\">{note}</text>",
        height - 8.0
    );
    svg.push_str("</svg>");
    svg
}

/// One column of a column chart: its label under it, its height, a second line under the
/// label, a whisker (low, high) and its colour.
pub struct Column {
    pub label: String,
    pub value: f64,
    pub under: Option<String>,
    pub whisker: Option<(f64, f64)>,
    pub fill: Colour,
}

/// Vertical columns on a value axis from 0, each labelled with its value.
fn columns(id: &str, title: &str, y_label: &str, cols: &[Column], note: &str) -> String {
    const LEFT: f64 = 80.0;
    const TOP: f64 = 40.0;
    const PLOT_H: f64 = 240.0;
    let col_w = (760.0 / cols.len().max(1) as f64).min(110.0);
    let plot_w = col_w * cols.len() as f64;
    let peak = cols
        .iter()
        .flat_map(|c| [c.value, c.whisker.map_or(0.0, |w| w.1)])
        .fold(0.0, f64::max);
    let step = tick_step(if peak > 0.0 { peak } else { 1.0 });
    let top = (peak / step).ceil().max(1.0) * step * if peak > 0.0 { 1.08 } else { 1.0 };
    let y = |v: f64| TOP + PLOT_H * (1.0 - v / top);
    let height = TOP + PLOT_H + 62.0;
    let mut svg = header(id, LEFT + plot_w + 30.0, height);
    let _ = writeln!(
        svg,
        "<text x=\"0\" y=\"18\" font-size=\"15\" font-weight=\"bold\">{}</text>",
        escape(title)
    );
    let _ = writeln!(
        svg,
        "<text transform=\"translate(14 {:.1}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
        TOP + PLOT_H / 2.0,
        escape(y_label)
    );
    let ticks = (top / step + 1e-9).floor() as usize;
    for k in 0..=ticks {
        let tick = k as f64 * step;
        let _ = writeln!(
            svg,
            "<line x1=\"{LEFT}\" y1=\"{0:.1}\" x2=\"{1:.1}\" y2=\"{0:.1}\" stroke=\"#e4e4e4\"/><text x=\"{2:.1}\" y=\"{3:.1}\" text-anchor=\"end\" fill=\"#333\">{4}</text>",
            y(tick),
            LEFT + plot_w,
            LEFT - 6.0,
            y(tick) + 4.0,
            tick_label(tick, step_decimals(step))
        );
    }
    for (i, c) in cols.iter().enumerate() {
        let x = LEFT + col_w * i as f64;
        let mid = x + col_w / 2.0;
        let v = c.value.max(0.0);
        let _ = writeln!(
            svg,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{}\"><title>{}: {}</title></rect><text x=\"{mid:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            x + col_w * 0.15,
            y(v),
            col_w * 0.7,
            PLOT_H + TOP - y(v),
            c.fill,
            escape(&c.label),
            figure(c.value),
            TOP + PLOT_H + 16.0,
            escape(&c.label)
        );
        let value_y = match c.whisker {
            Some((lo, hi)) => {
                let _ = writeln!(
                    svg,
                    "<g stroke=\"{INK}\" stroke-width=\"1.5\"><line x1=\"{mid:.1}\" y1=\"{0:.1}\" x2=\"{mid:.1}\" y2=\"{1:.1}\"/><line x1=\"{2:.1}\" y1=\"{0:.1}\" x2=\"{3:.1}\" y2=\"{0:.1}\"/><line x1=\"{2:.1}\" y1=\"{1:.1}\" x2=\"{3:.1}\" y2=\"{1:.1}\"/><title>P90 {4} to P50 {5}</title></g>",
                    y(lo), y(hi), mid - 6.0, mid + 6.0, figure(lo), figure(hi)
                );
                y(v).min(y(hi))
            }
            None => y(v),
        };
        let _ = writeln!(
            svg,
            "<text x=\"{mid:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#333\">{}</text>",
            value_y - 5.0,
            figure(c.value)
        );
        if let Some(under) = &c.under {
            let _ = writeln!(
                svg,
                "<text x=\"{mid:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#555\" font-size=\"11\">{}</text>",
                TOP + PLOT_H + 31.0,
                escape(under)
            );
        }
    }
    let _ = writeln!(
        svg,
        "<line x1=\"{LEFT}\" y1=\"{0:.1}\" x2=\"{1:.1}\" y2=\"{0:.1}\" stroke=\"{INK}\"/><text x=\"{LEFT}\" y=\"{2:.1}\" fill=\"#444\">{3}</text>",
        TOP + PLOT_H,
        LEFT + plot_w,
        height - 6.0,
        escape(note)
    );
    svg.push_str("</svg>");
    svg
}

/// A site's year by day type: each day type's kWh per year (its kWh per day × its weighted
/// days), then the year's total with its P90–P50 whisker on that column alone.
pub fn day_types(
    id: &str,
    title: &str,
    by_day_type: &[(String, f64)],
    year: &Ranked<'_>,
) -> String {
    let mut cols: Vec<Column> = by_day_type
        .iter()
        .map(|(d, kwh)| Column {
            label: d.clone(),
            value: *kwh,
            under: None,
            whisker: None,
            fill: BLUE,
        })
        .collect();
    cols.push(Column {
        label: "year".into(),
        value: year.kwh,
        under: Some("mean".into()),
        whisker: year.p90.zip(year.p50),
        fill: SKY_BLUE,
    });
    let note = if year.p50.is_some() {
        "The year's whisker: from P90 (exceeded in 90 % of the replications) to P50 (the median)."
    } else {
        "One replication: no P50 or P90."
    };
    columns(id, title, "kWh per year", &cols, note)
}

/// The year month by month: each month's kWh (all sites) with its volume factor under it.
pub fn monthly(kwh_by_month: &[f64; 12], factors: &[f64; 12]) -> String {
    let cols: Vec<Column> = MONTHS
        .iter()
        .zip(kwh_by_month.iter().zip(factors))
        .map(|(m, (kwh, f))| Column {
            label: (*m).into(),
            value: *kwh,
            under: Some(format!("× {}", crate::output::num(*f))),
            whisker: None,
            fill: BLUE,
        })
        .collect();
    columns(
        "monthly",
        "Energy to the load per month, all sites",
        "kWh per month",
        &cols,
        "Under each month its volume factor (calendar.monthly_factors): it scales the month's vehicles and energy.",
    )
}

/// kWh per month of all sites: each day of the year its day type's kWh per day (all sites)
/// times its month's volume factor.
pub fn kwh_by_month(calendar: &Calendar, kwh_per_day: &dyn Fn(&str) -> f64) -> [f64; 12] {
    let mut months = [0.0; 12];
    for (date, day_type) in calendar.days() {
        let m = date.month0() as usize;
        months[m] += calendar.monthly_factors[m] * kwh_per_day(day_type);
    }
    months
}

/// The calendar strip: a row per month, a cell per day coloured by its day type, the day types'
/// legend with their counts.
pub fn calendar_strip(calendar: &Calendar) -> String {
    const CELL_W: f64 = 24.0;
    const CELL_H: f64 = 16.0;
    const LEFT: f64 = 40.0;
    const TOP: f64 = 42.0;
    let weights = calendar.weights();
    let builtin = crate::scenario::calendar::BUILT_IN_DAY_TYPES;
    let own: Vec<&String> = weights
        .keys()
        .filter(|k| !builtin.contains(&k.as_str()))
        .collect();
    let colour_of = |day_type: &str| {
        let i = builtin
            .iter()
            .position(|b| *b == day_type)
            .or_else(|| own.iter().position(|k| *k == day_type).map(|i| i + 4))
            .unwrap_or(0);
        DAY_TYPES[i % DAY_TYPES.len()]
    };
    let height = TOP + 12.0 * CELL_H + 20.0 + 22.0 * weights.len().div_ceil(4) as f64;
    let mut svg = header("calendar", LEFT + 31.0 * CELL_W + 20.0, height);
    let _ = writeln!(
        svg,
        "<text x=\"0\" y=\"18\" font-size=\"15\" font-weight=\"bold\">The calendar {}: day types</text>",
        calendar.year
    );
    for day in [1u32, 5, 10, 15, 20, 25, 31] {
        let _ = writeln!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#555\" font-size=\"10\">{day}</text>",
            LEFT + CELL_W * (f64::from(day) - 0.5),
            TOP - 4.0
        );
    }
    for (m, name) in MONTHS.iter().enumerate() {
        let _ = writeln!(
            svg,
            "<text x=\"0\" y=\"{:.1}\">{name}</text>",
            TOP + CELL_H * m as f64 + 12.0
        );
    }
    for (date, day_type) in calendar.days() {
        let x = LEFT + CELL_W * f64::from(date.day0());
        let y = TOP + CELL_H * f64::from(date.month0());
        let _ = writeln!(
            svg,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{}\" stroke=\"white\"><title>{date}: {}</title></rect>",
            CELL_W - 1.0,
            CELL_H - 1.0,
            colour_of(day_type),
            escape(day_type)
        );
    }
    for (i, (day_type, w)) in weights.iter().enumerate() {
        let x = LEFT + 190.0 * (i % 4) as f64;
        let y = TOP + 12.0 * CELL_H + 14.0 + 22.0 * (i / 4) as f64;
        let _ = writeln!(
            svg,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"14\" height=\"14\" fill=\"{}\"/><text x=\"{:.1}\" y=\"{:.1}\">{} ({} days)</text>",
            colour_of(day_type),
            x + 20.0,
            y + 12.0,
            escape(day_type),
            w.days
        );
    }
    svg.push_str("</svg>");
    svg
}

/// The opening tag of a figure named `id`, white behind it.
fn header(id: &str, width: f64, height: f64) -> String {
    format!(
        "<svg id=\"{}\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"{FONT}\" font-size=\"12\" fill=\"{INK}\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
        escape(id)
    )
}

/// A figure drawn elsewhere (an `<svg ...>` document) given the `id` it is found by.
pub fn with_id(svg: &str, id: &str) -> String {
    match svg.find("<svg") {
        Some(at) => format!("{}<svg id=\"{}\"{}", &svg[..at], escape(id), &svg[at + 4..]),
        None => svg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whiskers_sit_on_the_year_alone() {
        let year = Ranked {
            name: "entry",
            kwh: 10.0,
            p50: Some(10.2),
            p90: Some(9.5),
        };
        let svg = day_types(
            "day-types-entry",
            "entry",
            &[("weekday".into(), 8.0), ("saturday".into(), 2.0)],
            &year,
        );
        assert!(svg.starts_with("<svg id=\"day-types-entry\""));
        assert_eq!(svg.matches("<title>P90").count(), 1, "one whisker: {svg}");
        let ranked = ranking("site-ranking", "sites", &[year]);
        assert!(ranked.contains("P90 9.5 to P50 10.2 kWh/yr"), "{ranked}");
        assert!(with_id("<?xml?><svg a=\"1\">", "hourly").contains("<svg id=\"hourly\" a=\"1\">"));
    }
}
