//! Trips from SUMO's `--tripinfo-output`, with the emissions device's totals
//! (`--device.emissions.probability 1`): SUMO 1.28.0 writes each arrived vehicle's
//! `<tripinfo>` with an `<emissions>` child whose `fuel_abs` and `CO2_abs` are in mg (CO2/fuel
//! is 3.08 for its default petrol car, as burning petrol gives).

use crate::error::Result;
use crate::xml::{for_each_element, xml_error};
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::Path;

/// One vehicle's trip, from departure to arrival.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trip {
    /// Seconds from departure to arrival.
    pub duration_s: f64,
    /// Seconds lost against driving the route at the desired speed (SUMO's `timeLoss`).
    pub time_loss_s: f64,
    /// Fuel burnt over the trip (mg; `fuel_abs`), when the emissions device ran.
    pub fuel_mg: Option<f64>,
    /// CO2 emitted over the trip (mg; `CO2_abs`), when the emissions device ran.
    pub co2_mg: Option<f64>,
}

/// The arrived vehicles' trips, by vehicle id.
pub fn read_tripinfo<R: BufRead>(source: R, file: &Path) -> Result<BTreeMap<String, Trip>> {
    let mut trips = BTreeMap::new();
    let mut last: Option<String> = None;
    for_each_element(source, file, &["tripinfo", "emissions"], &mut |e| {
        let number = |key: &str| {
            e.number(key, file)?
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    xml_error(file, e.line, format!("<{}> without a finite {key}", e.name))
                })
        };
        if e.name == "tripinfo" {
            let id = e.require("id", file)?.to_string();
            let trip = Trip {
                duration_s: number("duration")?,
                time_loss_s: number("timeLoss")?,
                fuel_mg: None,
                co2_mg: None,
            };
            trips.insert(id.clone(), trip);
            last = Some(id);
            return Ok(());
        }
        let trip = last
            .take()
            .and_then(|id| trips.get_mut(&id))
            .ok_or_else(|| xml_error(file, e.line, "<emissions> outside a <tripinfo>"))?;
        trip.fuel_mg = Some(number("fuel_abs")?);
        trip.co2_mg = Some(number("CO2_abs")?);
        Ok(())
    })?;
    Ok(trips)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_carry_their_emissions_and_bad_numbers_name_the_line() {
        let text = r#"<tripinfos>
    <tripinfo id="a" depart="0.00" arrival="94.00" duration="94.00" timeLoss="12.30" vType="sedan">
        <emissions CO_abs="1016.46" CO2_abs="202105.78" fuel_abs="65520.03" electricity_abs="0.00"/>
    </tripinfo>
    <tripinfo id="b" duration="70.00" timeLoss="11.86"/>
</tripinfos>"#;
        let trips = read_tripinfo(text.as_bytes(), Path::new("t.xml")).expect("reads");
        assert_eq!(trips["a"].duration_s, 94.0);
        assert_eq!(trips["a"].fuel_mg, Some(65520.03));
        assert_eq!(trips["a"].co2_mg, Some(202105.78));
        assert_eq!(trips["b"].time_loss_s, 11.86);
        assert_eq!(trips["b"].fuel_mg, None);
        let bad = "<tripinfos>\n<tripinfo id=\"a\" duration=\"x\" timeLoss=\"1\"/>\n</tripinfos>";
        let e = read_tripinfo(bad.as_bytes(), Path::new("t.xml")).expect_err("bad duration");
        assert!(
            format!("{e}").contains("t.xml") && format!("{e}").contains('2'),
            "{e}"
        );
    }
}
