//! The TraCI client against a fake server on loopback: a SUMO that speaks another API version is
//! refused with a clear message, and a server that hangs up mid-run is an error, not a hang.

use std::io::{Read, Write};
use std::net::TcpListener;
use sumo_bridge::traci::{codec::*, constants::*, Connection, TraciClient};
use sumo_bridge::{BridgeError, Cancel};

/// Answers the first request of one connection with `answer` (a message body), then hangs up.
fn serve_once(answer: Vec<u8>) -> std::net::SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = listener.local_addr().expect("addr");
    std::thread::spawn(move || {
        if let Ok((mut stream, _)) = listener.accept() {
            let mut length = [0u8; 4];
            if stream.read_exact(&mut length).is_ok() {
                let mut body = vec![0u8; (i32::from_be_bytes(length) - 4).max(0) as usize];
                let _ = stream.read_exact(&mut body);
                let mut out = ((answer.len() + 4) as i32).to_be_bytes().to_vec();
                out.extend(answer);
                let _ = stream.write_all(&out);
            }
        }
    });
    addr
}

fn version_answer(api: i32, name: &str) -> Vec<u8> {
    let mut body = vec![0x07, CMD_GETVERSION, RTYPE_OK, 0, 0, 0, 0];
    let content = Content::default().i32(api).string(name).0;
    body.push((content.len() + 2) as u8);
    body.push(CMD_GETVERSION);
    body.extend(content);
    body
}

fn connect(addr: std::net::SocketAddr) -> Connection {
    Connection::connect(
        addr,
        std::time::Duration::from_secs(5),
        &Cancel::new(),
        &mut || Ok(()),
    )
    .expect("connect")
}

#[test]
fn another_api_version_is_refused() {
    // setOrder is answered OK by a status; then getVersion reports API 21.
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = listener.local_addr().expect("addr");
    std::thread::spawn(move || {
        let (mut stream, _) = listener.accept().expect("accept");
        for answer in [
            vec![0x07, CMD_SETORDER, RTYPE_OK, 0, 0, 0, 0],
            version_answer(21, "SUMO 1.20.0"),
        ] {
            let mut length = [0u8; 4];
            stream.read_exact(&mut length).expect("request");
            let mut body = vec![0u8; i32::from_be_bytes(length) as usize - 4];
            stream.read_exact(&mut body).expect("request body");
            let mut out = ((answer.len() + 4) as i32).to_be_bytes().to_vec();
            out.extend(answer);
            stream.write_all(&out).expect("answer");
        }
    });
    let mut client = TraciClient {
        addr,
        order: 1,
        detectors: vec![],
        end_s: 10.0,
        cancel: Cancel::new(),
    };
    match sumo_bridge::CrossingSource::crossings(&mut client) {
        Err(BridgeError::ApiVersion {
            found: 21,
            expected: 22,
            sumo,
        }) => assert_eq!(sumo, "SUMO 1.20.0"),
        other => panic!("expected an API version error, got {other:?}"),
    }
}

#[test]
fn version_is_read_and_a_hang_up_is_an_error() {
    let mut conn = connect(serve_once(version_answer(22, "SUMO 1.28.0")));
    assert_eq!(
        conn.version().expect("version"),
        (22, "SUMO 1.28.0".to_string())
    );
    // The server has hung up: the next exchange fails instead of waiting forever.
    let err = conn.step().expect_err("no server");
    assert!(matches!(err, BridgeError::Connection { .. }), "{err:?}");
}

#[test]
fn a_garbled_answer_is_a_protocol_error() {
    let mut conn = connect(serve_once(vec![0x07, CMD_GETVERSION, RTYPE_OK, 0, 0, 0, 9]));
    let err = conn.version().expect_err("garbled");
    assert!(matches!(err, BridgeError::Protocol { .. }), "{err:?}");
}
