//! The bridge against a real SUMO 1.28.0 on the shipped campus-lot-sumo network: every source
//! gives the same crossings (counts, times within one step, speeds), SUMO writes only into the
//! run's folder, taken TraCI ports are retried, and a cancelled run ends its SUMO at once.
//!
//! These tests need SUMO, so they are ignored by a plain `cargo test`: `cargo xtask test` runs
//! them (`--include-ignored`). Run without SUMO_HOME, they fail rather than pass unseen.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use sumo_bridge::detectors::detectors;
use sumo_bridge::net::read_network;
use sumo_bridge::sumo::{sumo_binary, InstantOutputSource, LiveOutputSource, SumoJob};
use sumo_bridge::traci::TraciSource;
use sumo_bridge::vtypes::read_vtypes;
use sumo_bridge::{BridgeError, Cancel, Crossing, CrossingSource};

fn scenario_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/campus-lot-sumo")
}

/// Fails the test when SUMO is not installed: an ignored test that is run must not pass
/// without having run.
fn require_sumo() {
    if let Err(e) = sumo_binary() {
        panic!("this test needs SUMO 1.28.0: {e}");
    }
}

fn job(hours: u32) -> SumoJob {
    SumoJob {
        dir: scenario_dir(),
        net: "campus.net.xml".into(),
        routes: vec!["weekday.rou.xml".into()],
        additional: Vec::new(),
        options: ["--seed", "7", "--begin", "0", "--end"]
            .iter()
            .map(OsString::from)
            .chain([OsString::from((hours * 3600).to_string())])
            .collect(),
        hung_after: sumo_bridge::watchdog::HUNG_AFTER,
    }
}

fn placements() -> Vec<sumo_bridge::net::SitePlacement> {
    let net = read_network(&scenario_dir().join("campus.net.xml")).expect("network");
    vec![
        net.place("entry", Some("entry.98"), &[], 2.0)
            .expect("entry site"),
        net.place("exit", Some("exit.48"), &[], 2.0)
            .expect("exit site"),
    ]
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn traci_output_file_and_socket_sources_agree_on_a_morning() {
    require_sumo();
    let work = tempfile::tempdir().expect("temp dir");
    let dets = detectors(&placements());
    let vtypes = read_vtypes(&[&scenario_dir().join("weekday.rou.xml")]).expect("vtypes");
    let (a, b, l) = (
        work.path().join("a"),
        work.path().join("b"),
        work.path().join("l"),
    );
    for d in [&a, &b, &l] {
        std::fs::create_dir_all(d).expect("dir");
    }
    let mut live_source = LiveOutputSource {
        job: job(10),
        detectors: dets.clone(),
        vtypes: vtypes.clone(),
        work: l,
        cancel: Cancel::new(),
    };
    let mut file_source = InstantOutputSource {
        job: job(10),
        detectors: dets.clone(),
        vtypes,
        work: a,
        cancel: Cancel::new(),
    };
    let mut traci_source = TraciSource {
        job: job(10),
        detectors: dets,
        work: b,
        end_s: 36_000.0,
        timeouts: Default::default(),
        cancel: Cancel::new(),
    };
    let from_file: Vec<Crossing> = file_source.crossings().expect("sumo-output source");
    let from_traci: Vec<Crossing> = traci_source.crossings().expect("traci source");
    let from_socket: Vec<Crossing> = live_source.crossings().expect("live sumo-output source");
    assert_eq!(from_socket, from_file, "the streamed output is the file's");
    assert!(
        from_file.len() > 100,
        "{} crossings by 10:00",
        from_file.len()
    );
    assert_eq!(from_file.len(), from_traci.len());
    for (f, t) in from_file.iter().zip(&from_traci) {
        assert_eq!(
            (&f.site, &f.vehicle_id, &f.vtype),
            (&t.site, &t.vehicle_id, &t.vtype)
        );
        assert!((f.time_s - t.time_s).abs() <= 1.0, "{f:?} vs {t:?}");
        assert!((f.speed_mps - t.speed_mps).abs() < 0.3, "{f:?} vs {t:?}");
        assert_eq!(
            (f.vclass.as_str(), f.mass_kg),
            (t.vclass.as_str(), t.mass_kg)
        );
    }
    // The bump edge's limit of 3.6 m/s: crossings mostly at 5-9 mph, slower when queueing.
    let mut speeds: Vec<f64> = from_file.iter().map(|c| c.speed_mps).collect();
    speeds.sort_by(f64::total_cmp);
    let median = speeds[speeds.len() / 2];
    assert!(
        speeds.iter().all(|&s| s > 1.0 && s < 4.7) && (2.5..3.6).contains(&median),
        "speeds {speeds:?}"
    );
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn sumo_failures_carry_its_message() {
    require_sumo();
    let work = tempfile::tempdir().expect("temp dir");
    let mut bad = job(1);
    bad.net = "missing.net.xml".into();
    let mut source = InstantOutputSource {
        job: bad,
        detectors: detectors(&placements()),
        vtypes: Default::default(),
        work: work.path().into(),
        cancel: Cancel::new(),
    };
    let err = source.crossings().expect_err("no network").to_string();
    assert!(
        err.contains("sumo failed") && err.contains("missing.net.xml"),
        "{err}"
    );
}

#[cfg(feature = "libsumo")]
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn libsumo_gives_the_crossings_of_the_output_file() {
    require_sumo();
    let work = tempfile::tempdir().expect("temp dir");
    let dets = detectors(&placements());
    let vtypes = read_vtypes(&[&scenario_dir().join("weekday.rou.xml")]).expect("vtypes");
    let (a, b) = (work.path().join("a"), work.path().join("b"));
    for d in [&a, &b] {
        std::fs::create_dir_all(d).expect("dir");
    }
    let from_file = InstantOutputSource {
        job: job(10),
        detectors: dets.clone(),
        vtypes,
        work: a,
        cancel: Cancel::new(),
    }
    .crossings()
    .expect("file");
    let mut source = sumo_bridge::libsumo::LibsumoSource {
        job: job(10),
        detectors: dets,
        work: b,
        end_s: 36_000.0,
        cancel: Cancel::new(),
    };
    let from_lib = source.crossings().expect("libsumo source");
    assert_eq!(from_file.len(), from_lib.len());
    for (f, l) in from_file.iter().zip(&from_lib) {
        assert_eq!(
            (&f.site, &f.vehicle_id, &f.vtype),
            (&l.site, &l.vehicle_id, &l.vtype)
        );
        assert!(
            (f.time_s - l.time_s).abs() <= 1.0 && (f.speed_mps - l.speed_mps).abs() < 0.3,
            "{f:?} vs {l:?}"
        );
    }
    // A bad configuration is an error from libsumo, not a crash.
    let mut bad = job(1);
    bad.net = "missing.net.xml".into();
    let err = sumo_bridge::libsumo::LibsumoSource {
        job: bad,
        detectors: vec![],
        work: work.path().into(),
        cancel: Cancel::new(),
        end_s: 10.0,
    }
    .crossings()
    .expect_err("no network");
    assert!(err.to_string().contains("libsumo"), "{err}");
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn joins_a_running_sumo_as_one_of_two_clients() {
    use sumo_bridge::traci::constants::{
        CMD_SUBSCRIBE_SIM_VARIABLE, RESPONSE_SUBSCRIBE_SIM_VARIABLE, VAR_MIN_EXPECTED_VEHICLES,
        VAR_TIME,
    };
    use sumo_bridge::traci::{free_port, Connection, Timeouts, TraciClient};
    require_sumo();
    let work = tempfile::tempdir().expect("temp dir");
    let dets = detectors(&placements());
    let e1 = work.path().join("e1.xml");
    std::fs::write(&e1, sumo_bridge::detectors::e1_file(&dets)).expect("write");
    let port = free_port().expect("port");
    let extra: Vec<OsString> = [
        "-a",
        &e1.to_string_lossy(),
        "--remote-port",
        &port.to_string(),
        "--num-clients",
        "2",
    ]
    .iter()
    .map(OsString::from)
    .collect();
    let mut sumo =
        sumo_bridge::sumo::SumoProcess::start(&job(10), work.path(), &[], &extra, &Cancel::new())
            .expect("sumo");
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    // Another client (say, a traffic-light controller) that only steps.
    let other = std::thread::spawn(move || {
        let mut conn =
            Connection::connect(addr, Timeouts::default(), &Cancel::new(), &mut || Ok(()))
                .expect("connect");
        conn.set_order(1).expect("order");
        conn.subscribe(
            CMD_SUBSCRIBE_SIM_VARIABLE,
            "",
            &[VAR_TIME, VAR_MIN_EXPECTED_VEHICLES],
        )
        .expect("subscribe");
        loop {
            let subs = conn.step().expect("step");
            let mut done = false;
            for s in subs
                .iter()
                .filter(|s| s.response == RESPONSE_SUBSCRIBE_SIM_VARIABLE)
            {
                for (var, value) in &s.values {
                    if *var == VAR_MIN_EXPECTED_VEHICLES && value.as_i32().unwrap_or(0) <= 0 {
                        done = true;
                    }
                    if *var == VAR_TIME && value.as_f64().unwrap_or(0.0) >= 36_000.0 {
                        done = true;
                    }
                }
            }
            if done {
                break;
            }
        }
        conn.close().expect("close");
    });
    let mut client = TraciClient {
        addr,
        order: 2,
        detectors: dets.clone(),
        end_s: 36_000.0,
        timeouts: Timeouts::default(),
        cancel: Cancel::new(),
    };
    let joined = client.crossings().expect("second client");
    other.join().expect("other client");
    sumo.wait().expect("sumo ends");
    let file = work.path().join("file");
    std::fs::create_dir_all(&file).expect("dir");
    let vtypes = read_vtypes(&[&scenario_dir().join("weekday.rou.xml")]).expect("vtypes");
    let from_file = InstantOutputSource {
        job: job(10),
        detectors: dets,
        vtypes,
        work: file,
        cancel: Cancel::new(),
    }
    .crossings()
    .expect("file");
    assert_eq!(joined.len(), from_file.len());
    assert!(joined
        .iter()
        .zip(&from_file)
        .all(|(a, b)| a.vehicle_id == b.vehicle_id && (a.time_s - b.time_s).abs() <= 1.0));
}

/// A route file that switches on vehicle devices: their outputs land in the run's folder, and
/// one that names a device output anywhere is refused before SUMO runs.
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_scenario_cannot_make_sumo_write_outside_the_run_folder() {
    require_sumo();
    let scenario = tempfile::tempdir().expect("scenario dir");
    let work = tempfile::tempdir().expect("run dir");
    std::fs::copy(
        scenario_dir().join("campus.net.xml"),
        scenario.path().join("campus.net.xml"),
    )
    .expect("net");
    let vehicle = |id: &str, extra: &str| {
        format!(
            "    <vehicle id=\"{id}\" route=\"in\" depart=\"0\">\n        <param key=\"has.ssm.device\" value=\"true\"/>\n        <param key=\"device.ssm.measures\" value=\"TTC\"/>{extra}\n    </vehicle>\n"
        )
    };
    let routes = |vehicles: String| {
        format!("<routes>\n    <route id=\"in\" edges=\"entry entry.98 entry.102\"/>\n{vehicles}</routes>\n")
    };
    std::fs::write(
        scenario.path().join("devices.rou.xml"),
        routes(vehicle("d", "")),
    )
    .expect("routes");
    let mut devices = job(1);
    devices.dir = scenario.path().into();
    devices.routes = vec!["devices.rou.xml".into()];
    InstantOutputSource {
        job: devices.clone(),
        detectors: detectors(&placements()),
        vtypes: Default::default(),
        work: work.path().into(),
        cancel: Cancel::new(),
    }
    .crossings()
    .expect("a run with an SSM device");
    assert!(
        work.path().join("outputs/ssm_d.xml").is_file(),
        "the device's output is in the run's outputs"
    );
    let mut scenario_files: Vec<String> = std::fs::read_dir(scenario.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    scenario_files.sort();
    assert_eq!(scenario_files, ["campus.net.xml", "devices.rou.xml"]);

    let outside = tempfile::tempdir().expect("outside");
    let target = outside.path().join("ssm.xml");
    let param = format!(
        "\n        <param key=\"device.ssm.file\" value=\"{}\"/>",
        target.display()
    );
    std::fs::write(
        scenario.path().join("devices.rou.xml"),
        routes(vehicle("e", &param)),
    )
    .expect("routes");
    let err = InstantOutputSource {
        job: devices,
        detectors: detectors(&placements()),
        vtypes: Default::default(),
        work: work.path().into(),
        cancel: Cancel::new(),
    }
    .crossings()
    .expect_err("refused");
    assert!(
        matches!(&err, BridgeError::ScenarioOutput { line: 6, .. }),
        "{err:?}"
    );
    assert!(!target.exists(), "nothing written outside");
}

/// A TraCI source on a port that another process holds: SUMO cannot listen there, and the
/// source starts it again on the next port.
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_taken_traci_port_is_retried_on_another() {
    require_sumo();
    let held = std::net::TcpListener::bind("127.0.0.1:0").expect("hold a port");
    let taken = held.local_addr().expect("addr").port();
    let work = tempfile::tempdir().expect("temp dir");
    let mut ports = vec![taken];
    let mut choose = || match ports.pop() {
        Some(p) => Ok(p),
        None => sumo_bridge::traci::free_port(),
    };
    let (crossings, port) = TraciSource {
        job: job(8),
        detectors: detectors(&placements()),
        work: work.path().into(),
        end_s: 8.0 * 3600.0,
        timeouts: Default::default(),
        cancel: Cancel::new(),
    }
    .crossings_on_ports(&mut choose)
    .expect("a run on the second port");
    assert_eq!(port.attempts, 2, "{port:?}");
    assert_ne!(port.port, taken);
    assert!(!crossings.is_empty());
    drop(held);
}

/// A server on the chosen port that answers getVersion as SUMO 1.28.0 would, but is not this
/// run's SUMO: it is not trusted, and SUMO is started again on another port.
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_foreign_server_answering_as_sumo_is_not_taken_for_this_runs_sumo() {
    use std::io::{Read, Write};
    use sumo_bridge::traci::codec::Content;
    use sumo_bridge::traci::constants::*;
    require_sumo();
    // Listening on all interfaces, as SUMO would: SUMO cannot bind the port.
    let foreign = std::net::TcpListener::bind("0.0.0.0:0").expect("bind");
    let taken = foreign.local_addr().expect("addr").port();
    let answered = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let count = answered.clone();
    std::thread::spawn(move || {
        for mut stream in foreign.incoming().flatten() {
            let status = |id: u8| vec![0x07, id, RTYPE_OK, 0, 0, 0, 0];
            let mut version = status(CMD_GETVERSION);
            let content = Content::default()
                .i32(TRACI_VERSION)
                .string("SUMO 1.28.0")
                .0;
            version.push((content.len() + 2) as u8);
            version.push(CMD_GETVERSION);
            version.extend(content);
            let mut option = status(CMD_GET_SIM_VARIABLE);
            let content = Content::default()
                .u8(VAR_OPTION)
                .string("output-prefix")
                .u8(TYPE_STRING)
                .string("/somebody/else/")
                .0;
            option.push((content.len() + 2) as u8);
            option.push(RESPONSE_GET_SIM_VARIABLE);
            option.extend(content);
            for answer in [version, option] {
                let mut length = [0u8; 4];
                if stream.read_exact(&mut length).is_err() {
                    break;
                }
                let mut body = vec![0u8; (i32::from_be_bytes(length) - 4).max(0) as usize];
                let _ = stream.read_exact(&mut body);
                let mut out = ((answer.len() + 4) as i32).to_be_bytes().to_vec();
                out.extend(answer);
                let _ = stream.write_all(&out);
                count.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            }
        }
    });
    let work = tempfile::tempdir().expect("temp dir");
    let mut ports = vec![taken];
    let mut choose = || match ports.pop() {
        Some(p) => Ok(p),
        None => sumo_bridge::traci::free_port(),
    };
    let (_, port) = TraciSource {
        job: job(1),
        detectors: detectors(&placements()),
        work: work.path().into(),
        end_s: 600.0,
        timeouts: Default::default(),
        cancel: Cancel::new(),
    }
    .crossings_on_ports(&mut choose)
    .expect("a run on the second port");
    assert_eq!(port.attempts, 2, "{port:?}");
    assert_ne!(port.port, taken);
    eprintln!(
        "the foreign server answered {} commands before it was left",
        answered.load(std::sync::atomic::Ordering::SeqCst)
    );
}

/// Every port taken: the source gives up after a bounded number of attempts.
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn ports_that_are_always_taken_end_in_a_clear_error() {
    require_sumo();
    let held = std::net::TcpListener::bind("127.0.0.1:0").expect("hold a port");
    let taken = held.local_addr().expect("addr").port();
    let work = tempfile::tempdir().expect("temp dir");
    let err = TraciSource {
        job: job(1),
        detectors: detectors(&placements()),
        work: work.path().into(),
        end_s: 600.0,
        timeouts: Default::default(),
        cancel: Cancel::new(),
    }
    .crossings_on_ports(&mut || Ok(taken))
    .expect_err("no port");
    match err {
        BridgeError::PortsTaken {
            attempts,
            last_port,
        } => assert_eq!(
            (attempts, last_port),
            (sumo_bridge::traci::PORT_ATTEMPTS, taken)
        ),
        other => panic!("expected PortsTaken, got {other:?}"),
    }
}

/// The processes running in `folder` (Linux: /proc/PID/cwd): a run's SUMO runs in its folder.
fn processes_in(folder: &Path) -> Vec<u32> {
    let folder = std::fs::canonicalize(folder).expect("folder");
    std::fs::read_dir("/proc")
        .map(|entries| {
            entries
                .flatten()
                .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
                .filter(|pid| {
                    std::fs::read_link(format!("/proc/{pid}/cwd")).is_ok_and(|cwd| cwd == folder)
                })
                .collect()
        })
        .unwrap_or_default()
}

/// A SUMO waiting for a TraCI client (it ignores SIGTERM then) is killed and reaped as soon as
/// its run is cancelled.
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn cancelling_kills_a_waiting_sumo_at_once() {
    require_sumo();
    let work = tempfile::tempdir().expect("temp dir");
    let port = sumo_bridge::traci::free_port().expect("port");
    let cancel = Cancel::new();
    let mut sumo = sumo_bridge::sumo::SumoProcess::start(
        &job(1),
        work.path(),
        &[],
        &["--remote-port".into(), port.to_string().into()],
        &cancel,
    )
    .expect("sumo");
    let pid = sumo.id();
    let canceller = cancel.clone();
    std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(300));
        canceller.cancel();
    });
    let start = std::time::Instant::now();
    let err = sumo.wait().expect_err("cancelled");
    assert!(matches!(err, BridgeError::Cancelled), "{err:?}");
    assert!(start.elapsed() < std::time::Duration::from_secs(2));
    drop(sumo);
    assert!(
        !Path::new(&format!("/proc/{pid}")).exists(),
        "SUMO {pid} is still there"
    );
}

/// A TraCI run cancelled mid-day stops within moments, and leaves no SUMO behind; so does one
/// that fails mid-run.
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_cancelled_or_failed_traci_run_leaves_no_sumo_behind() {
    require_sumo();
    let work = tempfile::tempdir().expect("temp dir");
    let cancel = Cancel::new();
    let mut source = TraciSource {
        job: job(24),
        detectors: detectors(&placements()),
        work: work.path().into(),
        end_s: 86_400.0,
        timeouts: Default::default(),
        cancel: cancel.clone(),
    };
    let folder = work.path().to_path_buf();
    let watcher = std::thread::spawn(move || {
        // Cancel once SUMO runs in the folder.
        let start = std::time::Instant::now();
        while processes_in(&folder).is_empty() && start.elapsed().as_secs() < 20 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
        cancel.cancel();
        std::time::Instant::now()
    });
    let result = source.crossings();
    let stopped = std::time::Instant::now();
    let cancelled_at = watcher.join().expect("watcher");
    assert!(matches!(result, Err(BridgeError::Cancelled)), "{result:?}");
    assert!(
        stopped.duration_since(cancelled_at) < std::time::Duration::from_millis(500),
        "stopped {:?} after the cancellation",
        stopped.duration_since(cancelled_at)
    );
    assert_eq!(processes_in(work.path()), Vec::<u32>::new());

    // A command that SUMO refuses mid-run: the error comes back, and dropping the connection
    // (as every source does on its way out) ends the SUMO it owns.
    let failing = tempfile::tempdir().expect("temp dir");
    let mut spawned = sumo_bridge::traci::start_sumo(
        &job(1),
        failing.path(),
        &[],
        &[],
        Default::default(),
        &Cancel::new(),
        &mut sumo_bridge::traci::free_port,
    )
    .expect("sumo");
    let err = sumo_bridge::traci::inductionloop::subscribe_vehicle_data(
        &mut spawned.conn,
        "no_such_loop",
    )
    .expect_err("an unknown loop");
    assert!(
        matches!(&err, BridgeError::Command { message, .. } if message.contains("no_such_loop")),
        "{err:?}"
    );
    assert_eq!(processes_in(failing.path()).len(), 1, "SUMO runs on");
    drop(spawned);
    assert_eq!(processes_in(failing.path()), Vec::<u32>::new());
}
