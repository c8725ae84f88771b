//! The simulation domain: the step length, and the clock and the count of vehicles still to
//! come, subscribed so that every step's answer carries them.

use super::client::Connection;
use super::codec::Subscription;
use super::constants::*;
use crate::error::Result;

/// The simulation step length (s).
pub fn delta_t(conn: &mut Connection) -> Result<f64> {
    conn.get(CMD_GET_SIM_VARIABLE, VAR_DELTA_T, "")?.as_f64()
}

/// The value of one of SUMO's options, as SUMO prints it (`simulation.getOption`).
pub fn option(conn: &mut Connection, name: &str) -> Result<String> {
    Ok(conn
        .get(CMD_GET_SIM_VARIABLE, VAR_OPTION, name)?
        .as_str()?
        .to_string())
}

/// Subscribes to the time and the minimum number of expected vehicles.
pub fn subscribe_clock(conn: &mut Connection) -> Result<()> {
    conn.subscribe(
        CMD_SUBSCRIBE_SIM_VARIABLE,
        "",
        &[VAR_TIME, VAR_MIN_EXPECTED_VEHICLES],
    )
}

/// The clock of a step's answer: (time, minimum expected vehicles), where the answer carries
/// them (`None` for any other subscription).
pub fn clock(s: &Subscription) -> Result<Option<(Option<f64>, Option<i32>)>> {
    if s.response != RESPONSE_SUBSCRIBE_SIM_VARIABLE {
        return Ok(None);
    }
    let (mut time, mut expected) = (None, None);
    for (var, value) in &s.values {
        match *var {
            VAR_TIME => time = Some(value.as_f64()?),
            VAR_MIN_EXPECTED_VEHICLES => expected = Some(value.as_i32()?),
            _ => {}
        }
    }
    Ok(Some((time, expected)))
}
