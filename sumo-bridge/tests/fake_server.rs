//! The TraCI client against a fake server on loopback: a SUMO that speaks another API version is
//! refused with a clear message, a server that hangs up mid-run or never answers is an error
//! after a bounded wait, not a hang, and a cancellation ends any wait.

use std::io::{Read, Write};
use std::net::TcpListener;
use std::time::{Duration, Instant};
use sumo_bridge::traci::{codec::*, constants::*, Connection, Timeouts, TraciClient};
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
    Connection::connect(addr, short(5000), &Cancel::new(), &mut || Ok(())).expect("connect")
}

/// Timeouts of `ms` milliseconds.
fn short(ms: u64) -> Timeouts {
    Timeouts {
        startup: Duration::from_millis(ms),
        answer: Duration::from_millis(ms),
    }
}

/// A server that accepts connections, reads what comes and never answers; it answers
/// getVersion first when `version_first`.
fn silent_server(version_first: bool) -> std::net::SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = listener.local_addr().expect("addr");
    std::thread::spawn(move || {
        for mut stream in listener.incoming().flatten() {
            std::thread::spawn(move || {
                let mut first = version_first;
                let mut buf = [0u8; 256];
                while let Ok(n) = stream.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    if std::mem::take(&mut first) {
                        let answer = version_answer(22, "SUMO 1.28.0");
                        let mut out = ((answer.len() + 4) as i32).to_be_bytes().to_vec();
                        out.extend(answer);
                        let _ = stream.write_all(&out);
                    }
                }
            });
        }
    });
    addr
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
        timeouts: short(5000),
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

#[test]
fn a_server_that_never_answers_is_a_timeout_after_the_wait() {
    let addr = silent_server(false);
    let mut conn =
        Connection::connect(addr, short(300), &Cancel::new(), &mut || Ok(())).expect("connect");
    let start = Instant::now();
    let err = conn.version().expect_err("no answer");
    let took = start.elapsed();
    match &err {
        BridgeError::Timeout {
            waited,
            waiting_for,
            ..
        } => {
            assert_eq!(*waited, Duration::from_millis(300));
            assert_eq!(waiting_for, "the answer to CMD_GETVERSION (0x00)");
        }
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert!(
        took >= Duration::from_millis(300) && took < Duration::from_secs(2),
        "gave up after {took:?}"
    );
    assert!(err.to_string().contains("within 0.3 s"), "{err}");
}

#[test]
fn later_answers_wait_the_answer_timeout_not_the_startup_one() {
    let addr = silent_server(true);
    let timeouts = Timeouts {
        startup: Duration::from_secs(60),
        answer: Duration::from_millis(200),
    };
    let mut conn =
        Connection::connect(addr, timeouts, &Cancel::new(), &mut || Ok(())).expect("connect");
    conn.version().expect("the first answer");
    let start = Instant::now();
    match conn.step() {
        Err(BridgeError::Timeout { waited, .. }) => {
            assert_eq!(waited, Duration::from_millis(200))
        }
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert!(start.elapsed() < Duration::from_secs(2));
}

#[test]
fn a_joined_server_that_never_answers_fails_the_source_in_bounded_time() {
    let mut client = TraciClient {
        addr: silent_server(false),
        order: 1,
        detectors: vec![],
        end_s: 10.0,
        timeouts: short(300),
        cancel: Cancel::new(),
    };
    let start = Instant::now();
    let result = sumo_bridge::CrossingSource::crossings(&mut client);
    assert!(
        matches!(result, Err(BridgeError::Timeout { .. })),
        "{result:?}"
    );
    assert!(start.elapsed() < Duration::from_secs(3));
}

#[test]
fn no_server_at_all_is_a_timeout_after_the_startup_wait() {
    // A port that was free a moment ago: nobody listens there.
    let addr = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port");
    let start = Instant::now();
    match Connection::connect(addr, short(300), &Cancel::new(), &mut || Ok(())) {
        Err(BridgeError::Timeout { waiting_for, .. }) => {
            assert!(
                waiting_for.starts_with("it to accept the connection; the last attempt: "),
                "{waiting_for}"
            )
        }
        Err(other) => panic!("expected a timeout, got {other:?}"),
        Ok(_) => panic!("connected to nobody"),
    }
    assert!(start.elapsed() < Duration::from_secs(3));
}

#[test]
fn cancelling_ends_a_wait_for_an_answer_at_once() {
    let addr = silent_server(false);
    let cancel = Cancel::new();
    let timeouts = Timeouts {
        startup: Duration::from_secs(600),
        answer: Duration::from_secs(600),
    };
    let mut conn = Connection::connect(addr, timeouts, &cancel, &mut || Ok(())).expect("connect");
    let canceller = cancel.clone();
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(100));
        canceller.cancel();
    });
    let start = Instant::now();
    let err = conn.version().expect_err("cancelled");
    assert!(matches!(err, BridgeError::Cancelled), "{err:?}");
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "{:?}",
        start.elapsed()
    );
}
