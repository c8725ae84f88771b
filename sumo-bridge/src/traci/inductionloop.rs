//! The induction loop (E1) domain: subscribing to a loop's LAST_STEP_VEHICLE_DATA and decoding it.

use super::client::Connection;
use super::codec::{protocol, Value};
use super::constants::*;
use crate::error::Result;

/// One vehicle of an induction loop's `LAST_STEP_VEHICLE_DATA`.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopVehicle {
    /// SUMO's vehicle id.
    pub id: String,
    /// Vehicle length (m).
    pub length_m: f64,
    /// When its front reached the loop (s of simulation time; one step later than the
    /// output files' clock but for a lane change onto the loop,
    /// [`crate::stepping::collect_crossings`] shifts it).
    pub entry_s: f64,
    /// When its rear left the loop (s); −1 while the vehicle is still on the loop.
    pub leave_s: f64,
    /// Its vType id.
    pub vtype: String,
}

/// Subscribes to the loop's `LAST_STEP_VEHICLE_DATA`, from now on: every step's answer then
/// carries it.
pub fn subscribe_vehicle_data(conn: &mut Connection, loop_id: &str) -> Result<()> {
    conn.subscribe(
        CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
        loop_id,
        &[LAST_STEP_VEHICLE_DATA],
    )
}

/// Decodes `LAST_STEP_VEHICLE_DATA`: a compound of 1 + 5n items: int n, then per vehicle id,
/// length, entry time, leave time, type.
pub fn loop_vehicles(value: &Value) -> Result<Vec<LoopVehicle>> {
    let Value::Compound(items) = value else {
        return Err(protocol(
            "vehicle data as a compound (TYPE_COMPOUND)",
            format!("{value:?}"),
        ));
    };
    let n = items
        .first()
        .ok_or_else(|| protocol("vehicle data starting with a count", "an empty compound"))?
        .as_i32()?;
    let n =
        usize::try_from(n).map_err(|_| protocol("a vehicle count of 0 or more", n.to_string()))?;
    if n.checked_mul(5).and_then(|m| m.checked_add(1)) != Some(items.len()) {
        return Err(protocol(
            format!("1 + 5 × {n} items of vehicle data for {n} vehicles"),
            format!("{} items", items.len()),
        ));
    }
    items[1..]
        .chunks(5)
        .map(|v| {
            Ok(LoopVehicle {
                id: v[0].as_str()?.to_string(),
                length_m: v[1].as_f64()?,
                entry_s: v[2].as_f64()?,
                leave_s: v[3].as_f64()?,
                vtype: v[4].as_str()?.to_string(),
            })
        })
        .collect()
}
