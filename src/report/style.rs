//! The drawing style every figure, map and table of the reports shares, each defined once: the
//! colours (Okabe & Ito's, for colour-blind readers), the font, XML escaping, axis ticks and how
//! numbers read.

use std::fmt;

/// A colour (red, green, blue); it prints as `#rrggbb`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Colour(pub u8, pub u8, pub u8);

impl fmt::Display for Colour {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// Okabe & Ito's eight colours, and the grey that goes with them.
pub const BLACK: Colour = Colour(0, 0, 0);
pub const ORANGE: Colour = Colour(230, 159, 0);
pub const SKY_BLUE: Colour = Colour(86, 180, 233);
pub const BLUISH_GREEN: Colour = Colour(0, 158, 115);
pub const YELLOW: Colour = Colour(240, 228, 66);
pub const BLUE: Colour = Colour(0, 114, 178);
pub const VERMILION: Colour = Colour(213, 94, 0);
pub const REDDISH_PURPLE: Colour = Colour(204, 121, 167);
pub const GREY: Colour = Colour(153, 153, 153);

/// The series of a chart, dark to light so that the first series differ most.
pub const SERIES: [Colour; 8] = [
    BLACK,
    BLUE,
    VERMILION,
    BLUISH_GREEN,
    ORANGE,
    SKY_BLUE,
    REDDISH_PURPLE,
    YELLOW,
];
/// Day types: weekday, saturday, sunday, holiday (the built-in day types, from light to dark),
/// then a scenario's own day types in the order of their names.
pub const DAY_TYPES: [Colour; 8] = [
    SKY_BLUE,
    ORANGE,
    VERMILION,
    BLACK,
    BLUISH_GREEN,
    REDDISH_PURPLE,
    YELLOW,
    GREY,
];
/// A sequential scale, low to high (ColorBrewer YlOrRd, 5 classes).
pub const SEQUENTIAL: [Colour; 5] = [
    Colour(255, 255, 178),
    Colour(254, 204, 92),
    Colour(253, 141, 60),
    Colour(240, 59, 32),
    Colour(189, 0, 38),
];
/// Text, axes and whiskers.
pub const INK: &str = "#111";
/// The font of the plain-SVG figures and maps.
pub const FONT: &str = "DejaVu Sans, Verdana, sans-serif";

/// The colour of `share` (0 to 1) on [`SEQUENTIAL`], mixed between its classes.
pub fn sequential(share: f64) -> Colour {
    let t = share.clamp(0.0, 1.0) * (SEQUENTIAL.len() - 1) as f64;
    let i = (t.floor() as usize).min(SEQUENTIAL.len() - 2);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (SEQUENTIAL[i], SEQUENTIAL[i + 1]);
    Colour(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Text escaped for XML (SVG, XHTML) content and attributes.
pub fn escape(text: &str) -> String {
    quick_xml::escape::escape(text).into_owned()
}

/// A tick spacing of 1, 2 or 5 × 10ⁿ giving about five ticks up to `top`.
pub fn tick_step(top: f64) -> f64 {
    let raw = (top / 5.0).max(1e-12);
    let magnitude = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude)
}

/// The decimals the ticks of spacing `step` need (`0.5` → 1, `2000` → 0).
pub fn step_decimals(step: f64) -> usize {
    (-step.log10().floor()).max(0.0) as usize
}

/// A tick label: no trailing zeros, no `-0`, thousands grouped (`12 000`, `0.25`,
/// `-1 500.5`); `decimals` is the most the axis needs.
pub fn tick_label(value: f64, decimals: usize) -> String {
    grouped(&trimmed(&format!("{value:.decimals$}")))
}

/// A figure's number as people read it: three significant digits, no trailing zeros
/// (`12 300`, `4.56`, `0.36`), thousands grouped; `-` when not finite.
pub fn figure(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let a = x.abs();
    let text = if a >= 100.0 || a == 0.0 {
        format!("{x:.0}")
    } else if a >= 10.0 {
        format!("{x:.1}")
    } else if a >= 1.0 {
        format!("{x:.2}")
    } else {
        let decimals = (2.0 - a.log10().floor()).min(9.0) as usize;
        format!("{x:.decimals$}")
    };
    grouped(&trimmed(&text))
}

/// A share (0 to 1) as a percentage to 0.1 %: `12.5 %`.
pub fn percent(share: f64) -> String {
    format!("{:.1} %", 100.0 * share)
}

/// `x` to `decimals` decimals, `-` where there is none (one replication has no P50 or P90).
pub fn fixed_or_dash(x: Option<f64>, decimals: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.decimals$}"))
}

/// `0.360` → `0.36`, `2.0` → `2`, `-0.00` → `0`.
fn trimmed(text: &str) -> String {
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text
    };
    if text == "-0" { "0" } else { text }.to_string()
}

/// `12300.5` → `12 300.5`: the whole part in groups of three from four digits on (so that a
/// column or an axis of numbers lines up), with a space that every renderer draws.
fn grouped(text: &str) -> String {
    let (sign, rest) = text.strip_prefix('-').map_or(("", text), |r| ("-", r));
    let (whole, fraction) = rest
        .split_once('.')
        .map_or((rest, None), |(w, f)| (w, Some(f)));
    let mut out = sign.to_string();
    for (i, digit) in whole.chars().enumerate() {
        if i > 0 && (whole.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(digit);
    }
    if let Some(f) = fraction {
        out.push('.');
        out.push_str(f);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_without_noise_and_group_their_thousands() {
        assert_eq!(figure(85510.18999999999), "85 510");
        assert_eq!(figure(1234.6), "1 235");
        assert_eq!(figure(12.345), "12.3");
        assert_eq!(figure(0.003), "0.003");
        assert_eq!(figure(0.36), "0.36");
        assert_eq!(figure(-0.0), "0");
        assert_eq!(figure(f64::NAN), "-");
        assert_eq!(tick_label(5.0, step_decimals(5.0)), "5");
        assert_eq!(tick_label(0.5, step_decimals(0.5)), "0.5");
        assert_eq!(tick_label(12_000.0, step_decimals(2000.0)), "12 000");
        assert_eq!(tick_label(-1500.5, 2), "-1 500.5");
        assert_eq!(tick_label(-0.0001, 2), "0");
        assert_eq!(tick_step(10_000.0), 2000.0);
        assert_eq!(tick_step(0.9), 0.2);
        assert_eq!(percent(0.125), "12.5 %");
        assert_eq!(fixed_or_dash(Some(14.56), 1), "14.6");
        assert_eq!(fixed_or_dash(None, 1), "-");
    }

    #[test]
    fn text_escapes_for_xml_and_colours_print_as_hex() {
        assert_eq!(escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
        assert_eq!(BLUE.to_string(), "#0072b2");
        assert_eq!(DAY_TYPES[7].to_string(), "#999999");
        assert_eq!(sequential(0.0).to_string(), "#ffffb2");
        assert_eq!(sequential(1.0).to_string(), "#bd0026");
    }
}
