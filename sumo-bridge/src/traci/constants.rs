//! The TraCI bytes this client uses, under SUMO's own names and values from `TraCIConstants.h`
//! (`$SUMO_HOME/include/libsumo/TraCIConstants.h` of SUMO 1.28.0, `traci.constants` in Python).
//! Every byte of the protocol that this crate writes or checks is named here: no other module
//! spells a command, variable, type or result as a number.

// ---- version ----

/// The TraCI API version of SUMO 1.28.0 (`getVersion`'s first value).
pub const TRACI_VERSION: i32 = 22;

// ---- control commands ----

/// command: get version.
pub const CMD_GETVERSION: u8 = 0x00;
/// command: simulation step (content: double target time, 0 = one step).
pub const CMD_SIMSTEP: u8 = 0x02;
/// command: set connection priority (execution order) of this client.
pub const CMD_SETORDER: u8 = 0x03;
/// command: close sumo.
pub const CMD_CLOSE: u8 = 0x7F;

// ---- induction loop (E1) ----

/// command: get induction loop (e1) variable.
pub const CMD_GET_INDUCTIONLOOP_VARIABLE: u8 = 0xa0;
/// response: get induction loop (e1) variable.
pub const RESPONSE_GET_INDUCTIONLOOP_VARIABLE: u8 = 0xb0;
/// command: subscribe induction loop (e1) variable.
pub const CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE: u8 = 0xd0;
/// response: subscribe induction loop (e1) variable.
pub const RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE: u8 = 0xe0;
/// command: subscribe induction loop (e1) context.
pub const CMD_SUBSCRIBE_INDUCTIONLOOP_CONTEXT: u8 = 0x80;
/// response: subscribe induction loop (e1) context.
pub const RESPONSE_SUBSCRIBE_INDUCTIONLOOP_CONTEXT: u8 = 0x90;

// ---- vehicle, vehicle type ----

/// command: get vehicle variable.
pub const CMD_GET_VEHICLE_VARIABLE: u8 = 0xa4;
/// response: get vehicle variable.
pub const RESPONSE_GET_VEHICLE_VARIABLE: u8 = 0xb4;
/// command: subscribe vehicle variable.
pub const CMD_SUBSCRIBE_VEHICLE_VARIABLE: u8 = 0xd4;
/// response: subscribe vehicle variable.
pub const RESPONSE_SUBSCRIBE_VEHICLE_VARIABLE: u8 = 0xe4;
/// command: get vehicle type variable.
pub const CMD_GET_VEHICLETYPE_VARIABLE: u8 = 0xa5;
/// response: get vehicle type variable.
pub const RESPONSE_GET_VEHICLETYPE_VARIABLE: u8 = 0xb5;

// ---- simulation ----

/// command: get simulation variable.
pub const CMD_GET_SIM_VARIABLE: u8 = 0xab;
/// response: get simulation variable.
pub const RESPONSE_GET_SIM_VARIABLE: u8 = 0xbb;
/// command: subscribe simulation variable.
pub const CMD_SUBSCRIBE_SIM_VARIABLE: u8 = 0xdb;
/// response: subscribe simulation variable.
pub const RESPONSE_SUBSCRIBE_SIM_VARIABLE: u8 = 0xeb;

/// response: subscribe bus stop variable, the last of the 0xe0.. variable subscription
/// responses (their context subscription responses are 0x90..0x9f).
pub const RESPONSE_SUBSCRIBE_BUSSTOP_VARIABLE: u8 = 0xef;

/// The response id to a GET or subscribe command: SUMO answers command `c` with `c + 0x10`
/// (`CMD_GET_INDUCTIONLOOP_VARIABLE` 0xa0 → `RESPONSE_GET_INDUCTIONLOOP_VARIABLE` 0xb0, and so
/// on for every domain).
pub const fn response_to(command: u8) -> u8 {
    command.wrapping_add(RESPONSE_GET_INDUCTIONLOOP_VARIABLE - CMD_GET_INDUCTIONLOOP_VARIABLE)
}

/// Whether a subscription response id is one of a variable subscription (not a context one).
pub fn is_variable_subscription_response(id: u8) -> bool {
    (RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE..=RESPONSE_SUBSCRIBE_BUSSTOP_VARIABLE).contains(&id)
}

// ---- variables ----

/// list of instances' ids (get: all).
pub const TRACI_ID_LIST: u8 = 0x00;
/// last step vehicle number (get: induction loops, ...).
pub const LAST_STEP_VEHICLE_NUMBER: u8 = 0x10;
/// last step vehicle id list (get: induction loops, ...).
pub const LAST_STEP_VEHICLE_ID_LIST: u8 = 0x12;
/// last step vehicle data (get: induction loops): compound of int n, then per vehicle string
/// id, double length, double entry time, double leave time (-1 while on the loop), string type.
pub const LAST_STEP_VEHICLE_DATA: u8 = 0x17;
/// retrieve global option value (get: simulation; the object id is the option's name).
pub const VAR_OPTION: u8 = 0x32;
/// speed (get: vehicle).
pub const VAR_SPEED: u8 = 0x40;
/// length (get: vehicle types).
pub const VAR_LENGTH: u8 = 0x44;
/// vehicle class (get: vehicle types).
pub const VAR_VEHICLECLASS: u8 = 0x49;
/// type id (get: vehicles).
pub const VAR_TYPE: u8 = 0x4f;
/// lane id (get: vehicles).
pub const VAR_LANE_ID: u8 = 0x51;
/// position on lane (get: vehicles).
pub const VAR_LANEPOSITION: u8 = 0x56;
/// current time in seconds (get: simulation).
pub const VAR_TIME: u8 = 0x66;
/// delta t (get: simulation).
pub const VAR_DELTA_T: u8 = 0x7b;
/// minimum number of expected vehicles (get: simulation).
pub const VAR_MIN_EXPECTED_VEHICLES: u8 = 0x7d;
/// vehicle mass (get: vehicle types).
pub const VAR_MASS: u8 = 0xc8;

// ---- data types ----

/// unsigned byte.
pub const TYPE_UBYTE: u8 = 0x07;
/// signed byte.
pub const TYPE_BYTE: u8 = 0x08;
/// 32 bit signed integer.
pub const TYPE_INTEGER: u8 = 0x09;
/// double precision float.
pub const TYPE_DOUBLE: u8 = 0x0B;
/// 8 bit ASCII string.
pub const TYPE_STRING: u8 = 0x0C;
/// list of strings.
pub const TYPE_STRINGLIST: u8 = 0x0E;
/// compound object.
pub const TYPE_COMPOUND: u8 = 0x0F;
/// list of double precision floats.
pub const TYPE_DOUBLELIST: u8 = 0x10;
/// color (four ubytes).
pub const TYPE_COLOR: u8 = 0x11;

// ---- result types ----

/// result type: Ok.
pub const RTYPE_OK: u8 = 0x00;
/// result type: not implemented.
pub const RTYPE_NOTIMPLEMENTED: u8 = 0x01;
/// result type: error.
pub const RTYPE_ERR: u8 = 0xFF;

// ---- special values ----

/// return value for invalid queries; as a subscription's begin and end it means "from now"
/// and "forever".
pub const INVALID_DOUBLE_VALUE: f64 = -1073741824.0;

/// SUMO's name of a command or response id this client knows, for messages.
pub fn command_name(id: u8) -> Option<&'static str> {
    Some(match id {
        CMD_GETVERSION => "CMD_GETVERSION",
        CMD_SIMSTEP => "CMD_SIMSTEP",
        CMD_SETORDER => "CMD_SETORDER",
        CMD_CLOSE => "CMD_CLOSE",
        CMD_GET_INDUCTIONLOOP_VARIABLE => "CMD_GET_INDUCTIONLOOP_VARIABLE",
        RESPONSE_GET_INDUCTIONLOOP_VARIABLE => "RESPONSE_GET_INDUCTIONLOOP_VARIABLE",
        CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE => "CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE",
        RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE => "RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE",
        CMD_SUBSCRIBE_INDUCTIONLOOP_CONTEXT => "CMD_SUBSCRIBE_INDUCTIONLOOP_CONTEXT",
        RESPONSE_SUBSCRIBE_INDUCTIONLOOP_CONTEXT => "RESPONSE_SUBSCRIBE_INDUCTIONLOOP_CONTEXT",
        CMD_GET_VEHICLE_VARIABLE => "CMD_GET_VEHICLE_VARIABLE",
        RESPONSE_GET_VEHICLE_VARIABLE => "RESPONSE_GET_VEHICLE_VARIABLE",
        CMD_SUBSCRIBE_VEHICLE_VARIABLE => "CMD_SUBSCRIBE_VEHICLE_VARIABLE",
        RESPONSE_SUBSCRIBE_VEHICLE_VARIABLE => "RESPONSE_SUBSCRIBE_VEHICLE_VARIABLE",
        CMD_GET_VEHICLETYPE_VARIABLE => "CMD_GET_VEHICLETYPE_VARIABLE",
        RESPONSE_GET_VEHICLETYPE_VARIABLE => "RESPONSE_GET_VEHICLETYPE_VARIABLE",
        CMD_GET_SIM_VARIABLE => "CMD_GET_SIM_VARIABLE",
        RESPONSE_GET_SIM_VARIABLE => "RESPONSE_GET_SIM_VARIABLE",
        CMD_SUBSCRIBE_SIM_VARIABLE => "CMD_SUBSCRIBE_SIM_VARIABLE",
        RESPONSE_SUBSCRIBE_SIM_VARIABLE => "RESPONSE_SUBSCRIBE_SIM_VARIABLE",
        _ => return None,
    })
}

/// `CMD_NAME (0xNN)`, or just `0xNN` for an id this client does not know.
pub fn describe_command(id: u8) -> String {
    match command_name(id) {
        Some(name) => format!("{name} (0x{id:02x})"),
        None => format!("0x{id:02x}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn response_ids_follow_sumos_offsets() {
        for (get, response) in [
            (
                CMD_GET_INDUCTIONLOOP_VARIABLE,
                RESPONSE_GET_INDUCTIONLOOP_VARIABLE,
            ),
            (CMD_GET_VEHICLE_VARIABLE, RESPONSE_GET_VEHICLE_VARIABLE),
            (
                CMD_GET_VEHICLETYPE_VARIABLE,
                RESPONSE_GET_VEHICLETYPE_VARIABLE,
            ),
            (CMD_GET_SIM_VARIABLE, RESPONSE_GET_SIM_VARIABLE),
            (
                CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
                RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
            ),
            (
                CMD_SUBSCRIBE_VEHICLE_VARIABLE,
                RESPONSE_SUBSCRIBE_VEHICLE_VARIABLE,
            ),
            (CMD_SUBSCRIBE_SIM_VARIABLE, RESPONSE_SUBSCRIBE_SIM_VARIABLE),
            (
                CMD_SUBSCRIBE_INDUCTIONLOOP_CONTEXT,
                RESPONSE_SUBSCRIBE_INDUCTIONLOOP_CONTEXT,
            ),
        ] {
            assert_eq!(response_to(get), response, "{}", describe_command(get));
        }
        assert!(is_variable_subscription_response(
            RESPONSE_SUBSCRIBE_SIM_VARIABLE
        ));
        assert!(!is_variable_subscription_response(
            RESPONSE_SUBSCRIBE_INDUCTIONLOOP_CONTEXT
        ));
        assert_eq!(describe_command(0xa4), "CMD_GET_VEHICLE_VARIABLE (0xa4)");
        assert_eq!(describe_command(0x42), "0x42");
    }
}
