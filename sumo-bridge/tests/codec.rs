//! The TraCI codec against the real exchange in `fixtures/traci-capture.txt` (SUMO 1.28.0 and
//! python traci), and on malformed input.

use proptest::prelude::*;
use sumo_bridge::traci::codec::*;
use sumo_bridge::traci::constants::*;
use sumo_bridge::traci::inductionloop::loop_vehicles;
use sumo_bridge::BridgeError;

/// (section title, client-to-server?, bytes) of every message whose raw bytes are complete.
fn captured() -> Vec<(String, bool, Vec<u8>)> {
    let text = include_str!("fixtures/traci-capture.txt");
    let mut out = Vec::new();
    let mut title = String::new();
    for line in text.lines() {
        if let Some(t) = line.strip_prefix("### python: ") {
            title = t.to_string();
        }
        let client = line.starts_with("C->S");
        if (client || line.starts_with("S->C")) && !line.trim_end().ends_with("...") {
            if let Some((_, hex)) = line.split_once("raw:") {
                let bytes = hex
                    .split_whitespace()
                    .map(|b| u8::from_str_radix(b, 16).expect("hex"))
                    .collect();
                out.push((title.clone(), client, bytes));
            }
        }
    }
    out
}

fn sent(title_start: &str) -> Vec<u8> {
    captured()
        .into_iter()
        .find(|(t, client, _)| *client && t.starts_with(title_start))
        .unwrap_or_else(|| panic!("no capture for {title_start}"))
        .2
}

fn answer(title_start: &str) -> Vec<u8> {
    let bytes = captured()
        .into_iter()
        .find(|(t, client, _)| !*client && t.starts_with(title_start))
        .unwrap_or_else(|| panic!("no answer for {title_start}"))
        .2;
    bytes[4..].to_vec()
}

#[test]
fn requests_are_byte_identical_to_the_capture() {
    assert_eq!(
        message(&[(CMD_GETVERSION, Content::default())]),
        sent("traci.init")
    );
    assert_eq!(
        message(&[(CMD_SETORDER, Content::default().i32(1))]),
        sent("traci.setOrder")
    );
    let subscribe = Content::default()
        .f64(INVALID_DOUBLE_VALUE)
        .f64(INVALID_DOUBLE_VALUE)
        .string("e1det_e1_0")
        .u8(2)
        .u8(LAST_STEP_VEHICLE_ID_LIST)
        .u8(LAST_STEP_VEHICLE_DATA);
    assert_eq!(
        message(&[(CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE, subscribe)]),
        sent("traci.inductionloop.subscribe(")
    );
    assert_eq!(
        message(&[(CMD_SIMSTEP, Content::default().f64(0.0))]),
        sent("traci.simulationStep()")
    );
    let get = Content::default()
        .u8(LAST_STEP_VEHICLE_DATA)
        .string("e1det_e1_0");
    assert_eq!(
        message(&[(CMD_GET_INDUCTIONLOOP_VARIABLE, get)]),
        sent("traci.inductionloop.getVehicleData")
    );
    let mass = Content::default().u8(VAR_MASS).string("moto");
    assert_eq!(
        message(&[(CMD_GET_VEHICLETYPE_VARIABLE, mass)]),
        sent("traci.vehicletype.getMass")
    );
    assert_eq!(
        message(&[(CMD_CLOSE, Content::default())]),
        sent("traci.close")
    );
}

#[test]
fn answers_of_the_capture_decode() {
    let version = answer("traci.init");
    let mut c = Cursor::new(&version);
    check_status(&mut c, CMD_GETVERSION).expect("ok status");
    let (_, content) = c.command().expect("version command");
    let mut r = Cursor::new(content);
    assert_eq!(
        (r.i32().expect("api"), r.string().expect("name")),
        (22, "SUMO 1.28.0".to_string())
    );

    let mass = get_response(
        &answer("traci.vehicletype.getMass"),
        CMD_GET_VEHICLETYPE_VARIABLE,
        VAR_MASS,
    )
    .expect("mass");
    assert_eq!(mass, Value::Double(200.0));
    let class = get_response(
        &answer("traci.vehicletype.getVehicleClass"),
        CMD_GET_VEHICLETYPE_VARIABLE,
        VAR_VEHICLECLASS,
    )
    .expect("class");
    assert_eq!(class, Value::String("truck".into()));
    let time = get_response(
        &answer("traci.simulation.getTime"),
        CMD_GET_SIM_VARIABLE,
        VAR_TIME,
    )
    .expect("time");
    assert!(matches!(time, Value::Double(_)));

    match get_response(
        &answer("traci.vehicle.getSpeed('doesNotExist')"),
        CMD_GET_VEHICLE_VARIABLE,
        VAR_SPEED,
    ) {
        Err(BridgeError::Command {
            command: CMD_GET_VEHICLE_VARIABLE,
            message,
        }) => assert_eq!(message, "Vehicle 'doesNotExist' is not known."),
        other => panic!("expected the command's error, got {other:?}"),
    }
    check_status(&mut Cursor::new(&answer("traci.close")), CMD_CLOSE).expect("close ok");
}

/// The capture's first step answer (81 bytes), from its annotation: a variable subscription
/// of the loop (no vehicle yet) and a context subscription.
fn first_step_answer() -> Vec<u8> {
    let id = Content::default().string("e1det_e1_0").0;
    let mut b = vec![
        0x07, 0x02, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0x28, 0xe0,
    ];
    b.extend(&id);
    b.extend([
        0x02, 0x12, 0x00, 0x0e, 0, 0, 0, 0, 0x17, 0x00, 0x0f, 0, 0, 0, 1, 0x09, 0, 0, 0, 0,
    ]);
    b.extend([0, 0, 0, 0, 0x1a, 0x90]);
    b.extend(&id);
    b.extend([0xa4, 0x02, 0, 0, 0, 0]);
    b
}

#[test]
fn step_answers_and_vehicle_data_decode() {
    let body = first_step_answer();
    assert_eq!(body.len() + 4, 81);
    let subs = step_response(&body).expect("step answer");
    assert_eq!(subs.len(), 1, "the context subscription is skipped");
    assert_eq!(subs[0].object, "e1det_e1_0");
    assert_eq!(loop_vehicles(&subs[0].values[1].1).expect("data"), vec![]);

    // getVehicleData of the capture (88 bytes), rebuilt from its annotation.
    let data = Content::default()
        .u8(LAST_STEP_VEHICLE_DATA)
        .string("e1det_e1_0")
        .u8(TYPE_COMPOUND)
        .i32(6)
        .u8(TYPE_INTEGER)
        .i32(1)
        .u8(TYPE_STRING)
        .string("ftruck.0")
        .u8(TYPE_DOUBLE)
        .f64(12.0)
        .u8(TYPE_DOUBLE)
        .f64(5.31004000048347)
        .u8(TYPE_DOUBLE)
        .f64(-1.0)
        .u8(TYPE_STRING)
        .string("truck");
    let mut body = vec![
        0x07,
        CMD_GET_INDUCTIONLOOP_VARIABLE,
        RTYPE_OK,
        0,
        0,
        0,
        0,
        (data.0.len() + 2) as u8,
        RESPONSE_GET_INDUCTIONLOOP_VARIABLE,
    ];
    body.extend(&data.0);
    assert_eq!(body.len() + 4, 88);
    let value = get_response(
        &body,
        CMD_GET_INDUCTIONLOOP_VARIABLE,
        LAST_STEP_VEHICLE_DATA,
    )
    .expect("vehicle data");
    let v = loop_vehicles(&value).expect("one vehicle");
    assert_eq!(v.len(), 1);
    assert_eq!(
        (
            v[0].id.as_str(),
            v[0].length_m,
            v[0].leave_s,
            v[0].vtype.as_str()
        ),
        ("ftruck.0", 12.0, -1.0, "truck")
    );
    assert!((v[0].entry_s - 5.31004000048347).abs() < 1e-15);
}

#[test]
fn long_commands_use_the_extended_length() {
    let long_id = "x".repeat(300);
    let bytes = message(&[(
        CMD_GET_VEHICLE_VARIABLE,
        Content::default().u8(VAR_SPEED).string(&long_id),
    )]);
    assert_eq!(bytes[4], 0);
    let mut c = Cursor::new(&bytes[4..]);
    let (id, content) = c.command().expect("command");
    assert_eq!((id, content.len()), (CMD_GET_VEHICLE_VARIABLE, 1 + 4 + 300));
}

#[test]
fn status_results_are_told_apart() {
    let status = |result: u8| vec![0x07, CMD_CLOSE, result, 0, 0, 0, 0];
    check_status(&mut Cursor::new(&status(RTYPE_OK)), CMD_CLOSE).expect("ok");
    match check_status(&mut Cursor::new(&status(RTYPE_NOTIMPLEMENTED)), CMD_CLOSE) {
        Err(BridgeError::Command { command, message }) => {
            assert_eq!(
                (command, message.as_str()),
                (CMD_CLOSE, "not implemented: ")
            )
        }
        other => panic!("expected a command error, got {other:?}"),
    }
    assert!(matches!(
        check_status(&mut Cursor::new(&status(RTYPE_ERR)), CMD_CLOSE),
        Err(BridgeError::Command { .. })
    ));
    // A result byte no SUMO sends: not SUMO speaking.
    match check_status(&mut Cursor::new(&status(0x42)), CMD_CLOSE) {
        Err(BridgeError::Protocol { found, .. }) => assert_eq!(found, "result 0x42"),
        other => panic!("expected a protocol error, got {other:?}"),
    }
    // The status of another command.
    let err = check_status(&mut Cursor::new(&status(RTYPE_OK)), CMD_SIMSTEP).expect_err("echo");
    assert_eq!(
        err.to_string(),
        "TraCI protocol error: expected the status of CMD_SIMSTEP (0x02), found a status of CMD_CLOSE (0x7f)"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = step_response(&bytes);
        let _ = get_response(&bytes, CMD_GET_VEHICLE_VARIABLE, VAR_SPEED);
        let _ = Cursor::new(&bytes).value();
    }

    #[test]
    fn corrupted_step_answers_are_errors_not_panics(index in 0usize..77, byte in any::<u8>(), cut in 0usize..77) {
        let mut body = first_step_answer();
        body[index] = byte;
        let _ = step_response(&body);
        let _ = step_response(&body[..cut]);
        if let Ok(subs) = step_response(&body) {
            for s in subs {
                for (_, v) in s.values {
                    let _ = loop_vehicles(&v);
                }
            }
        }
    }
}
