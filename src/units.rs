//! Units at the edges: speeds in m/s (bare), km/h or mph, always labelled; value grids for sweeps.

use anyhow::{anyhow, bail, Context, Result};

pub const MPH: f64 = 0.44704;
pub const KMH: f64 = 1.0 / 3.6;

/// Splits a number from its unit suffix ("5mph" → (5, "mph")).
fn split_unit(text: &str) -> (&str, &str) {
    let text = text.trim();
    let end = text
        .char_indices()
        .find(|&(i, c)| {
            !(c.is_ascii_digit()
                || c == '.'
                || c == '-'
                || c == '+'
                || ((c == 'e' || c == 'E')
                    && i > 0
                    && text[i + 1..]
                        .starts_with(|d: char| d.is_ascii_digit() || d == '-' || d == '+')))
        })
        .map_or(text.len(), |(i, _)| i);
    (&text[..end], text[end..].trim())
}

/// Metres per second in one unit of a speed unit name; None for an unknown unit.
pub fn speed_unit(unit: &str) -> Option<f64> {
    match unit.to_ascii_lowercase().as_str() {
        "" | "m/s" | "mps" => Some(1.0),
        "kmh" | "km/h" | "kph" => Some(KMH),
        "mph" => Some(MPH),
        _ => None,
    }
}

/// Seconds in a day: a day's arrivals are seconds since midnight, from 0 to under this.
pub const DAY_S: f64 = 86_400.0;

/// The crossing speeds the model is run for (m/s): from walking pace (1.8 km/h) to 144 km/h. A
/// vehicle slower than the lower end is counted as stopped on the bump, not simulated: a
/// constant-speed crossing is no model of a queue creeping over a bump, and below it the
/// solver's energy balance degrades at the run's tolerance (class-c 1.1e-5 of the cover work
/// at 0.15 m/s, class-f 1.3e-5 at 0.3 m/s) and heavy vehicles' clutches chatter (a bus at
/// 0.2 m/s passes 5 000 mode switches), while at 0.5 m/s every library vehicle, either tyre,
/// closes to 4.3e-6 (`bumpyield crossing --vehicle class-f --tyre point --speed 0.5 --rtol 1e-6
/// --json`). No vehicle is faster than the upper end at a speed bump, and a source reporting
/// one is in error.
pub const MIN_CROSSING_SPEED_MPS: f64 = 0.5;
pub const MAX_CROSSING_SPEED_MPS: f64 = 40.0;

/// The top of the speeds the model is validated for: the thesis simulates crossings from 2 to
/// 20 mph (Figs. 6-9 to 6-13: body acceleration under 1 g "as high as 20 MPH") and tests at
/// 2 mph in the lab and the field. Faster crossings are simulated all the same, with a warning.
pub const VALIDATED_MAX_SPEED_MPS: f64 = 20.0 * MPH;

/// The unit a scenario writes its speeds in: the unit its outputs speak to people in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpeedUnit {
    Mph,
    Kmh,
    Mps,
}

impl SpeedUnit {
    /// The unit of a written speed ("7mph", "12 km/h", a bare number in m/s); None when the
    /// value is not a speed of a known unit.
    pub fn of_written(value: &toml::Value) -> Option<Self> {
        match value {
            toml::Value::String(s) => match speed_unit(split_unit(s).1)? {
                f if f == MPH => Some(Self::Mph),
                f if f == KMH => Some(Self::Kmh),
                _ => Some(Self::Mps),
            },
            toml::Value::Float(_) | toml::Value::Integer(_) => Some(Self::Mps),
            _ => None,
        }
    }

    /// Metres per second in one of this unit.
    pub fn mps(self) -> f64 {
        match self {
            Self::Mph => MPH,
            Self::Kmh => KMH,
            Self::Mps => 1.0,
        }
    }

    /// The unit as people write it.
    pub fn label(self) -> &'static str {
        match self {
            Self::Mph => "mph",
            Self::Kmh => "km/h",
            Self::Mps => "m/s",
        }
    }

    /// Width of a histogram bin of crossing speeds, in this unit.
    pub fn bin(self) -> f64 {
        match self {
            Self::Mph | Self::Kmh => 1.0,
            Self::Mps => 0.5,
        }
    }
}

/// Most points along one axis of a sweep grid.
pub const MAX_GRID_POINTS: usize = 10_000;

/// The one speed parser: `5mph`, `8kmh`, `8km/h`, `3 m/s` or a bare number (m/s) into m/s, at
/// least 0 and finite. `what` names the flag or key for errors.
pub fn parse_speed_at_least_zero(text: &str, what: &str) -> Result<f64> {
    let (number, unit) = split_unit(text);
    let factor = speed_unit(unit).ok_or_else(|| {
        anyhow!("{what}: `{text}`: unknown unit `{unit}`, expected mph, kmh (km/h) or m/s (bare number)")
    })?;
    let value: f64 = number.parse().map_err(|_| {
        anyhow!("{what}: `{text}`: expected a number with an optional unit (5mph, 8kmh, 2.2)")
    })?;
    let speed = value * factor;
    if !(speed >= 0.0 && speed.is_finite()) {
        bail!("{what}: `{text}`: expected a speed of at least 0");
    }
    Ok(speed)
}

/// A crossing speed: as [`parse_speed_at_least_zero`], within the model's range.
pub fn parse_speed(text: &str, what: &str) -> Result<f64> {
    let speed = parse_speed_at_least_zero(text, what)?;
    check_crossing_speed(speed, what)?;
    Ok(speed)
}

/// A crossing speed must lie in [MIN_CROSSING_SPEED_MPS, MAX_CROSSING_SPEED_MPS].
pub fn check_crossing_speed(speed_mps: f64, what: &str) -> Result<()> {
    if !(MIN_CROSSING_SPEED_MPS..=MAX_CROSSING_SPEED_MPS).contains(&speed_mps) {
        bail!(
            "{what}: {speed_mps} m/s is outside the crossing speeds the model runs for, {MIN_CROSSING_SPEED_MPS} to {MAX_CROSSING_SPEED_MPS} m/s"
        );
    }
    Ok(())
}

/// A speed in a scenario file: a string with its unit ("7mph", "12kmh", "3 m/s") or a bare
/// number in m/s, at least 0.
pub fn speed_value(key: &str, value: &toml::Value) -> Result<f64> {
    let what = format!("key `{key}`");
    match value {
        toml::Value::String(s) => parse_speed_at_least_zero(s, &what),
        toml::Value::Float(_) | toml::Value::Integer(_) => {
            parse_speed_at_least_zero(&value.to_string(), &what)
        }
        other => bail!(
            "{what}: expected a speed such as \"7mph\" or a number in m/s, got {}",
            other.type_str()
        ),
    }
}

/// A set of values: `A..B:STEP` (linear, inclusive), `A..B:linN` or `A..B:logN` (N points),
/// or a list `a,b,c`. `unit` converts a suffix such as `mph` (given on B, on A or on the list's
/// last item) into a factor; plain numbers use factor 1.
pub fn parse_values(text: &str, unit: &dyn Fn(&str) -> Option<f64>) -> Result<Vec<f64>> {
    let bad_unit = |u: &str| anyhow!("`{text}`: unknown unit `{u}`");
    if let Some((range, spec)) = text.split_once("..") {
        let (b_part, spec) = spec.split_once(':').ok_or_else(|| {
            anyhow!(
                "`{text}`: a range needs a spacing, as in 1..20mph:1, 5..500:log20 or 0..1:lin11"
            )
        })?;
        let (a_num, a_unit) = split_unit(range);
        let (b_num, b_unit) = split_unit(b_part);
        let unit_name = if b_unit.is_empty() { a_unit } else { b_unit };
        let factor = unit(unit_name).ok_or_else(|| bad_unit(unit_name))?;
        let a: f64 = a_num
            .parse()
            .with_context(|| format!("`{text}`: range start `{a_num}` is not a number"))?;
        let b: f64 = b_num
            .parse()
            .with_context(|| format!("`{text}`: range end `{b_num}` is not a number"))?;
        if !(a.is_finite() && b.is_finite()) {
            bail!("`{text}`: expected a range of finite numbers");
        }
        if b < a {
            bail!("`{text}`: the range end {b} is below its start {a}");
        }
        let values = range_values(text, a, b, spec.trim())?;
        return Ok(values.into_iter().map(|v| v * factor).collect());
    }
    let items: Vec<&str> = text.split(',').map(str::trim).collect();
    let (_, list_unit) = split_unit(items.last().copied().unwrap_or(""));
    if items.len() > MAX_GRID_POINTS {
        bail!(
            "`{text}`: {} values, at most {MAX_GRID_POINTS}",
            items.len()
        );
    }
    items
        .iter()
        .map(|item| {
            let (num, u) = split_unit(item);
            let u = if u.is_empty() { list_unit } else { u };
            let factor = unit(u).ok_or_else(|| bad_unit(u))?;
            let v: f64 = num
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| anyhow!("`{text}`: `{item}` is not a finite number"))?;
            Ok(v * factor)
        })
        .collect()
}

fn range_values(text: &str, a: f64, b: f64, spec: &str) -> Result<Vec<f64>> {
    let count = |n: &str| -> Result<usize> {
        let n: usize = n
            .parse()
            .with_context(|| format!("`{text}`: `{spec}` needs a whole number of points"))?;
        if !(2..=MAX_GRID_POINTS).contains(&n) {
            bail!("`{text}`: `{spec}`: expected 2 to {MAX_GRID_POINTS} points");
        }
        Ok(n)
    };
    if let Some(n) = spec.strip_prefix("log") {
        let n = count(n)?;
        if a <= 0.0 {
            bail!("`{text}`: a log spacing needs a start above 0");
        }
        let (la, lb) = (a.ln(), b.ln());
        return Ok((0..n)
            .map(|i| (la + (lb - la) * i as f64 / (n - 1) as f64).exp())
            .collect());
    }
    if let Some(n) = spec.strip_prefix("lin") {
        let n = count(n)?;
        return Ok((0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
            .collect());
    }
    let step: f64 = spec
        .parse()
        .with_context(|| format!("`{text}`: spacing `{spec}` is not a step, linN or logN"))?;
    if step.is_nan() || step <= 0.0 {
        bail!("`{text}`: the step must be above 0");
    }
    let n = ((b - a) / step + 1e-9).floor() + 1.0;
    if n.is_nan() || n > MAX_GRID_POINTS as f64 {
        bail!("`{text}`: {n} points, at most {MAX_GRID_POINTS}");
    }
    let n = n as usize;
    Ok((0..n).map(|i| a + step * i as f64).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_carry_their_units() {
        let speed = |t| parse_speed(t, "--speed");
        assert!((speed("5mph").unwrap() - 2.2352).abs() < 1e-12);
        assert!((speed("36kmh").unwrap() - 10.0).abs() < 1e-12);
        assert!((speed("36 km/h").unwrap() - 10.0).abs() < 1e-12);
        assert!((speed("2.2").unwrap() - 2.2).abs() < 1e-12);
        assert!(speed("5 furlongs").is_err());
        assert!(speed("-3").is_err());
        assert!(speed("0mph").is_err());
        assert!(
            speed("1e-9").is_err(),
            "a crawl is outside the crossing range"
        );
        assert!(speed("200kmh").is_err());
        assert_eq!(parse_speed_at_least_zero("0mph", "sd").unwrap(), 0.0);
        let toml_speed = |v: toml::Value| speed_value("k", &v).unwrap();
        assert_eq!(toml_speed(toml::Value::Integer(3)), 3.0);
        assert!((toml_speed(toml::Value::String("7mph".into())) - 7.0 * MPH).abs() < 1e-12);
        let unit = |v: toml::Value| SpeedUnit::of_written(&v);
        assert_eq!(
            unit(toml::Value::String("7 mph".into())),
            Some(SpeedUnit::Mph)
        );
        assert_eq!(
            unit(toml::Value::String("30km/h".into())),
            Some(SpeedUnit::Kmh)
        );
        assert_eq!(unit(toml::Value::Float(2.5)), Some(SpeedUnit::Mps));
        assert_eq!(unit(toml::Value::String("7 knots".into())), None);
        assert!((VALIDATED_MAX_SPEED_MPS - 8.9408).abs() < 1e-12);
    }

    #[test]
    fn grids_parse_ranges_logs_and_lists() {
        let v = parse_values("1..20mph:1", &speed_unit).unwrap();
        assert_eq!(v.len(), 20);
        assert!((v[19] - 20.0 * MPH).abs() < 1e-12);
        let plain = |u: &str| u.is_empty().then_some(1.0);
        let v = parse_values("5..500:log3", &plain).unwrap();
        assert!((v[1] - 50.0).abs() < 1e-9 && (v[2] - 500.0).abs() < 1e-9);
        assert_eq!(
            parse_values("0..1:lin5", &plain).unwrap(),
            vec![0.0, 0.25, 0.5, 0.75, 1.0]
        );
        let v = parse_values("2,5,10mph", &speed_unit).unwrap();
        assert!((v[0] - 2.0 * MPH).abs() < 1e-12);
        assert!(parse_values("5..1:1", &plain).is_err());
        assert!(parse_values("1..5", &plain).is_err());
    }

    #[test]
    fn grid_sizes_are_bounded() {
        let plain = |u: &str| u.is_empty().then_some(1.0);
        assert!(parse_values("1..2:log18446744073709551615", &plain).is_err());
        assert!(parse_values("1..2:lin20000", &plain).is_err());
        assert!(parse_values("0..1e300:1", &plain).is_err());
        assert!(parse_values("0..1e400:lin3", &plain).is_err());
        assert!(parse_values("1..2:lin10000", &plain).is_ok());
    }
}
