//! The vehicle and vehicle type domains: a vehicle's speed, a type's class, mass and length.

use super::client::Connection;
use super::constants::*;
use crate::error::Result;

/// The vehicle's speed (m/s).
pub fn speed(conn: &mut Connection, vehicle: &str) -> Result<f64> {
    conn.get(CMD_GET_VEHICLE_VARIABLE, VAR_SPEED, vehicle)?
        .as_f64()
}

/// A vehicle type's (vClass, mass kg, length m) as SUMO has it.
pub fn vehicle_type(conn: &mut Connection, vtype: &str) -> Result<(String, f64, f64)> {
    let vclass = conn
        .get(CMD_GET_VEHICLETYPE_VARIABLE, VAR_VEHICLECLASS, vtype)?
        .as_str()?
        .to_string();
    let mass = conn
        .get(CMD_GET_VEHICLETYPE_VARIABLE, VAR_MASS, vtype)?
        .as_f64()?;
    let length = conn
        .get(CMD_GET_VEHICLETYPE_VARIABLE, VAR_LENGTH, vtype)?
        .as_f64()?;
    Ok((vclass, mass, length))
}
