//! The year of a scenario: which day type each date is, and how much each counts.

use anyhow::{anyhow, bail, Result};
use chrono::{Datelike, NaiveDate, Weekday};
use std::collections::BTreeMap;

/// The built-in day types; scenarios may add their own by naming dates.
pub const BUILT_IN_DAY_TYPES: &[&str] = &["weekday", "saturday", "sunday", "holiday"];

/// A year with its day types and monthly volume factors.
#[derive(Debug, Clone, PartialEq)]
pub struct Calendar {
    pub year: i32,
    /// Dates given a day type of their own (holidays included).
    pub special: BTreeMap<NaiveDate, String>,
    /// Traffic volume factor per month, January first.
    pub monthly_factors: [f64; 12],
}

impl Calendar {
    /// A calendar of `year`; `holidays` become day type `holiday`, `dates` any named type.
    pub fn new(
        year: i32,
        holidays: &[String],
        dates: &BTreeMap<String, String>,
        monthly_factors: [f64; 12],
    ) -> Result<Self> {
        let mut special = BTreeMap::new();
        let mut add = |text: &str, day_type: &str, key: &str| -> Result<()> {
            let date = NaiveDate::parse_from_str(text, "%Y-%m-%d").map_err(|_| {
                anyhow!("key `{key}`: `{text}` is not a date (expected YYYY-MM-DD)")
            })?;
            if date.year() != year {
                bail!("key `{key}`: {text} is not in the calendar year {year}");
            }
            special.insert(date, day_type.to_string());
            Ok(())
        };
        for h in holidays {
            add(h, "holiday", "calendar.holidays")?;
        }
        for (date, day_type) in dates {
            let key = format!("calendar.dates.\"{date}\"");
            if day_type.trim().is_empty() {
                bail!("key `{key}`: expected the name of a day type, e.g. \"graduation\"");
            }
            add(date, day_type, &key)?;
        }
        if let Some((i, f)) = monthly_factors
            .iter()
            .enumerate()
            .find(|(_, f)| !(f.is_finite() && **f >= 0.0))
        {
            bail!("key `calendar.monthly_factors`: month {} has factor {f}, expected a number of at least 0", i + 1);
        }
        Ok(Self {
            year,
            special,
            monthly_factors,
        })
    }

    /// Every date of the year with its day type.
    pub fn days(&self) -> impl Iterator<Item = (NaiveDate, &str)> + '_ {
        let first = NaiveDate::from_ymd_opt(self.year, 1, 1);
        first
            .into_iter()
            .flat_map(|d| d.iter_days())
            .take_while(move |d| d.year() == self.year)
            .map(move |d| (d, self.day_type(d)))
    }

    /// The day type of a date.
    pub fn day_type(&self, date: NaiveDate) -> &str {
        if let Some(t) = self.special.get(&date) {
            return t;
        }
        match date.weekday() {
            Weekday::Sat => "saturday",
            Weekday::Sun => "sunday",
            _ => "weekday",
        }
    }

    /// Weight of each day type in the year: the number of its days, each scaled by its month's
    /// volume factor.
    pub fn weights(&self) -> BTreeMap<String, DayTypeWeight> {
        let mut out: BTreeMap<String, DayTypeWeight> = BTreeMap::new();
        for (date, day_type) in self.days() {
            let w = out.entry(day_type.to_string()).or_default();
            w.days += 1;
            w.weighted_days += self.monthly_factors[date.month0() as usize];
        }
        out
    }
}

/// How much a day type counts in the year.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DayTypeWeight {
    pub days: u32,
    /// Σ monthly factor over its days: the multiplier of a day's energy and vehicles.
    pub weighted_days: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(year: i32) -> Calendar {
        Calendar::new(year, &[], &BTreeMap::new(), [1.0; 12]).unwrap()
    }

    #[test]
    fn year_2027_has_261_weekdays() {
        let w = plain(2027).weights();
        assert_eq!(w["weekday"].days, 261);
        assert_eq!(w["saturday"].days, 52);
        assert_eq!(w["sunday"].days, 52);
        assert_eq!(plain(2028).days().count(), 366);
    }

    #[test]
    fn holidays_and_named_dates_take_their_days_from_the_weekdays() {
        let dates = BTreeMap::from([("2027-06-12".to_string(), "graduation".to_string())]);
        let cal = Calendar::new(
            2027,
            &["2027-01-01".into(), "2027-12-25".into()],
            &dates,
            [1.0; 12],
        )
        .unwrap();
        let w = cal.weights();
        // 2027-01-01 is a Friday, 2027-12-25 a Saturday, 2027-06-12 a Saturday.
        assert_eq!(w["weekday"].days, 260);
        assert_eq!(w["saturday"].days, 50);
        assert_eq!(w["holiday"].days, 2);
        assert_eq!(w["graduation"].days, 1);
        assert_eq!(w.values().map(|d| d.days).sum::<u32>(), 365);
    }

    #[test]
    fn monthly_factors_weight_the_days() {
        let mut factors = [1.0; 12];
        factors[0] = 0.5; // January: 21 weekdays in 2027
        let cal = Calendar::new(2027, &[], &BTreeMap::new(), factors).unwrap();
        assert!((cal.weights()["weekday"].weighted_days - (261.0 - 0.5 * 21.0)).abs() < 1e-12);
    }

    #[test]
    fn bad_dates_name_their_key() {
        let err =
            Calendar::new(2027, &["2027-02-30".into()], &BTreeMap::new(), [1.0; 12]).unwrap_err();
        assert!(err.to_string().contains("calendar.holidays"), "{err}");
        let err =
            Calendar::new(2027, &["2026-12-25".into()], &BTreeMap::new(), [1.0; 12]).unwrap_err();
        assert!(
            err.to_string().contains("not in the calendar year"),
            "{err}"
        );
    }
}
