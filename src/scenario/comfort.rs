//! `[scenario] comfort = { metric = "vdv" | "mtvv" | "peak_g", threshold = … }`: the figure a
//! crossing's comfort is judged by and the threshold over which it counts as uncomfortable
//! (`share_over_comfort`), and the ISO 2631-1 Annex C comfort bands the report sorts crossings
//! into.

use crate::batch::CrossingRow;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// The figure a crossing is judged by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ComfortMetric {
    /// ISO 2631-1 vibration dose value at the driver's seat (m/s^1.75).
    Vdv,
    /// ISO 2631-1 maximum transient vibration value at the driver's seat (m/s²).
    Mtvv,
    /// Peak body (heave) acceleration at the centre of gravity (g).
    PeakG,
}

impl ComfortMetric {
    pub fn name(self) -> &'static str {
        match self {
            Self::Vdv => "vdv",
            Self::Mtvv => "mtvv",
            Self::PeakG => "peak_g",
        }
    }

    pub fn unit(self) -> &'static str {
        match self {
            Self::Vdv => "m/s^1.75",
            Self::Mtvv => "m/s²",
            Self::PeakG => "g",
        }
    }

    /// What the figure is, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Vdv => "vibration dose value (VDV) at the driver's seat, Wk-weighted per ISO 2631-1,",
            Self::Mtvv => "maximum transient vibration value (MTVV, the largest 1 s RMS) at the driver's seat, Wk-weighted per ISO 2631-1,",
            Self::PeakG => "peak body acceleration at the centre of gravity",
        }
    }

    /// The crossing's value of this figure.
    pub fn of(self, row: &CrossingRow) -> f64 {
        match self {
            Self::Vdv => row.vdv_ms175,
            Self::Mtvv => row.mtvv_ms2,
            Self::PeakG => row.peak_body_accel_g,
        }
    }
}

/// `[scenario] comfort`, resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comfort {
    pub metric: ComfortMetric,
    /// In the metric's unit.
    pub threshold: f64,
}

/// The comfort of a scenario that says nothing: the peak body acceleration over 0.5 g, as
/// before ISO 2631-1 figures were computed (so older scenarios keep their shares).
pub const DEFAULT_COMFORT: Comfort = Comfort {
    metric: ComfortMetric::PeakG,
    threshold: 0.5,
};

/// The largest threshold accepted per metric: far above any crossing (a 10 g peak, or an
/// ISO 2631-1 figure 25 times Annex C's "extremely uncomfortable" 2 m/s²), so a larger one is a
/// typo or a wrong unit.
fn max_threshold(metric: ComfortMetric) -> f64 {
    match metric {
        ComfortMetric::PeakG => 10.0,
        ComfortMetric::Mtvv | ComfortMetric::Vdv => 50.0,
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawComfort {
    metric: ComfortMetric,
    threshold: f64,
}

impl Comfort {
    /// Whether the crossing is over the threshold.
    pub fn exceeded_by(&self, row: &CrossingRow) -> bool {
        self.metric.of(row) > self.threshold
    }

    /// The threshold in words, for table headers: "0.5 g", "MTVV 0.8 m/s²".
    pub fn threshold_label(&self) -> String {
        match self.metric {
            ComfortMetric::PeakG => format!("{} g", self.threshold),
            ComfortMetric::Mtvv => format!("MTVV {} {}", self.threshold, self.metric.unit()),
            ComfortMetric::Vdv => format!("VDV {} {}", self.threshold, self.metric.unit()),
        }
    }

    /// `comfort = {…}` as TOML writes it (for `defaults_applied`).
    fn as_toml(&self) -> String {
        format!(
            "{{ metric = \"{}\", threshold = {} }}",
            self.metric.name(),
            self.threshold
        )
    }
}

/// `[scenario] comfort`, or the older `comfort_threshold_g = X` (the same as
/// `comfort = { metric = "peak_g", threshold = X }`), or the default (recorded).
pub(super) fn resolve_comfort(
    raw: Option<&RawComfort>,
    threshold_g: Option<f64>,
    default: &mut dyn FnMut(&str, String),
) -> Result<Comfort> {
    let comfort = match (raw, threshold_g) {
        (Some(_), Some(_)) => bail!(
            "key `scenario.comfort_threshold_g`: give either `scenario.comfort` or \
             `scenario.comfort_threshold_g` (the older form of comfort = {{ metric = \"peak_g\", threshold = … }}), not both"
        ),
        (None, Some(threshold)) => {
            if !(threshold > 0.0 && threshold <= max_threshold(ComfortMetric::PeakG)) {
                bail!(
                    "key `scenario.comfort_threshold_g`: expected an acceleration above 0 g, at \
                     most {} g, got {threshold}",
                    max_threshold(ComfortMetric::PeakG)
                );
            }
            Comfort {
                metric: ComfortMetric::PeakG,
                threshold,
            }
        }
        (Some(raw), None) => Comfort {
            metric: raw.metric,
            threshold: raw.threshold,
        },
        (None, None) => {
            default("scenario.comfort", DEFAULT_COMFORT.as_toml());
            DEFAULT_COMFORT
        }
    };
    let (t, most) = (comfort.threshold, max_threshold(comfort.metric));
    if !(t > 0.0 && t <= most) {
        bail!(
            "key `scenario.comfort.threshold`: expected a threshold above 0 {unit}, at most {most} {unit} (metric `{}`), got {t}",
            comfort.metric.name(),
            unit = comfort.metric.unit()
        );
    }
    Ok(comfort)
}

/// ISO 2631-1:1997 Annex C (C.2.3): the likely reactions to a weighted acceleration (m/s²) in
/// public transport, each band by its lower limit. The standard's bands overlap (0.315–0.63,
/// 0.5–1, 0.8–1.6, 1.25–2.5, above 2): a crossing counts in the highest band it reaches.
pub const COMFORT_BANDS: [(f64, &str); 6] = [
    (0.0, "not uncomfortable (less than 0.315 m/s²)"),
    (0.315, "a little uncomfortable (0.315 to 0.63 m/s²)"),
    (0.5, "fairly uncomfortable (0.5 to 1 m/s²)"),
    (0.8, "uncomfortable (0.8 to 1.6 m/s²)"),
    (1.25, "very uncomfortable (1.25 to 2.5 m/s²)"),
    (2.0, "extremely uncomfortable (greater than 2 m/s²)"),
];

/// The Annex C band (index into [`COMFORT_BANDS`]) of a weighted acceleration (m/s²).
pub fn comfort_band(a_w: f64) -> usize {
    COMFORT_BANDS
        .iter()
        .rposition(|&(lower, _)| a_w >= lower)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crossing_counts_in_the_highest_band_it_reaches() {
        assert_eq!(comfort_band(0.0), 0);
        assert_eq!(comfort_band(0.3), 0);
        assert_eq!(comfort_band(0.315), 1);
        assert_eq!(comfort_band(0.6), 2);
        assert_eq!(comfort_band(0.9), 3);
        assert_eq!(comfort_band(1.5), 4);
        assert_eq!(comfort_band(2.0), 5);
        assert_eq!(comfort_band(30.0), 5);
    }
}
