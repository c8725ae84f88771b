//! `run` on SUMO traffic: the campus lot's gate in SUMO through each source (SUMO's instant-loop
//! output, live TraCI, and the recorded-crossings CSV made from them) gives the same crossings.
//! The tests that run SUMO are ignored under plain `cargo test`; `cargo xtask test` installs SUMO
//! and runs them, and they fail where SUMO is missing.

mod common;

use common::{bumpyield, here, need_sumo, pasubio_copy, records};
use std::collections::BTreeMap;
use std::path::Path;

/// The shipped campus-lot-sumo with one weekday replication and the given source.
fn weekday_copy(dir: &Path, source: &str) -> std::path::PathBuf {
    let shipped = here().join("scenarios/campus-lot-sumo");
    let folder = dir.join(source);
    std::fs::create_dir_all(&folder).expect("folder");
    for name in ["campus.net.xml", "weekday.rou.xml"] {
        std::fs::copy(shipped.join(name), folder.join(name)).expect("copy");
    }
    let text = std::fs::read_to_string(shipped.join("scenario.toml")).expect("scenario");
    let text = text
        .replace("replications = 2", "replications = 1")
        .replace("source = \"sumo-output\"", &format!("source = \"{source}\""))
        .replace("saturday = \"saturday.rou.xml\"\nsunday = \"quiet.rou.xml\"\nholiday = \"quiet.rou.xml\"\n", "");
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    folder
}

fn crossings(folder: &Path) -> Vec<BTreeMap<String, String>> {
    records(&std::fs::read_to_string(folder.join("out/crossings.csv")).expect("crossings.csv"))
}

fn f(row: &BTreeMap<String, String>, key: &str) -> f64 {
    row[key].parse().expect("number")
}

fn run(folder: &Path) {
    let r = bumpyield(folder, &["run", ".", "--out", "out"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("kWh/year"), "{}", r.stdout);
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn every_source_gives_the_same_crossings() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let (file, traci) = (
        weekday_copy(dir.path(), "sumo-output"),
        weekday_copy(dir.path(), "traci"),
    );
    let socket = weekday_copy(dir.path(), "sumo-output-socket");
    run(&file);
    run(&traci);
    run(&socket);
    let (a, b) = (crossings(&file), crossings(&traci));
    assert_eq!(
        crossings(&socket),
        a,
        "the socket source is the file source, live"
    );
    if cfg!(feature = "libsumo") {
        let libsumo = weekday_copy(dir.path(), "libsumo");
        run(&libsumo);
        let l = crossings(&libsumo);
        assert_eq!(l.len(), a.len());
        for (x, y) in a.iter().zip(&l) {
            assert_eq!(x["vehicle_id"], y["vehicle_id"]);
            assert!(
                (f(x, "time_s") - f(y, "time_s")).abs() <= 1.0
                    && (f(x, "speed_mps") - f(y, "speed_mps")).abs() < 0.05
            );
        }
    }
    assert!(a.len() > 500, "{} weekday crossings", a.len());
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (&x["site"], &x["vehicle_id"], &x["vehicle"]),
            (&y["site"], &y["vehicle_id"], &y["vehicle"])
        );
        assert!(
            (f(x, "time_s") - f(y, "time_s")).abs() <= 1.0,
            "times differ by more than a step: {x:?} {y:?}"
        );
        assert!(
            (f(x, "speed_mps") - f(y, "speed_mps")).abs() < 0.05,
            "{x:?} {y:?}"
        );
    }

    // The fourth source: the same crossings as a recorded-crossings CSV.
    let recorded = dir.path().join("recorded");
    std::fs::create_dir_all(&recorded).expect("folder");
    let mut csv = String::from("time_s,site,lane,vehicle_id,vehicle,speed_mps\n");
    for x in a.iter().filter(|x| x["day_type"] == "weekday") {
        csv.push_str(&format!(
            "{},{},{},{},{},{}\n",
            x["time_s"], x["site"], x["lane"], x["vehicle_id"], x["vehicle"], x["speed_mps"]
        ));
    }
    std::fs::write(recorded.join("crossings.csv"), csv).expect("write");
    let scenario = std::fs::read_to_string(file.join("scenario.toml")).expect("scenario");
    let start = scenario.find("[sumo]").expect("sumo table");
    let end = scenario.find("[[site]]").expect("sites");
    let mut text = scenario[..start].to_string()
        + "[[recorded]]\nfile = \"crossings.csv\"\nday_type = \"weekday\"\n\n";
    text += &scenario[end..].replace(
        "sumo = { edge = \"entry.98\", pos = 2.0 }",
        "lanes = [{ id = \"entry.98_0\" }]",
    );
    text = text.replace(
        "sumo = { edge = \"exit.48\", pos = 2.0 }",
        "lanes = [{ id = \"exit.48_0\" }]",
    );
    std::fs::write(recorded.join("scenario.toml"), text).expect("write");
    run(&recorded);
    let c = crossings(&recorded);
    assert_eq!(c.len(), a.len());
    for (x, y) in a.iter().zip(&c) {
        assert_eq!(x["vehicle_id"], y["vehicle_id"]);
        assert_eq!(
            x["energy_load_j"], y["energy_load_j"],
            "same crossings, same energy"
        );
    }
}

#[test]
fn sumo_sites_that_do_not_fit_the_network_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = weekday_copy(dir.path(), "sumo-output");
    let text = std::fs::read_to_string(folder.join("scenario.toml")).expect("scenario");
    for (from, to, expected) in [
        (
            "edge = \"entry.98\", pos = 2.0",
            "edge = \"entry.99\", pos = 2.0",
            "no edge `entry.99` in the network",
        ),
        (
            "edge = \"entry.98\", pos = 2.0",
            "edge = \"entry.98\", pos = 9.0",
            "position 9 m is past lane `entry.98_0`, which is 4 m long",
        ),
    ] {
        std::fs::write(folder.join("scenario.toml"), text.replace(from, to)).expect("write");
        let r = bumpyield(&folder, &["run", ".", "--out", "out"]);
        assert_eq!(r.code, 2);
        assert!(
            r.stderr.contains(expected) && r.stderr.contains("site[0].sumo"),
            "{}",
            r.stderr
        );
    }
}

#[cfg(not(feature = "libsumo"))]
#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn libsumo_source_needs_the_feature() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = weekday_copy(dir.path(), "libsumo");
    let r = bumpyield(&folder, &["run", ".", "--out", "out"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--features libsumo"), "{}", r.stderr);
}

#[test]
fn missing_sumo_says_how_to_install_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = weekday_copy(dir.path(), "sumo-output");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out"])
        .current_dir(&folder)
        .env_remove("SUMO_HOME")
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr.contains("pip install eclipse-sumo==1.28.0") && stderr.contains("SUMO_HOME"),
        "{stderr}"
    );
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn street_grid_compare_ranks_the_placements() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = here().join("scenarios/street-grid");
    let r = bumpyield(
        dir.path(),
        &[
            "compare",
            &scenario.to_string_lossy(),
            "--by",
            "site",
            "--out",
            "out",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let mut reader = csv::Reader::from_path(dir.path().join("out/compare-sites.csv"))
        .expect("compare-sites.csv");
    let rows: Vec<(String, f64)> = reader
        .records()
        .map(|r| {
            let r = r.expect("row");
            (r[1].to_string(), r[2].parse().expect("kWh"))
        })
        .collect();
    assert_eq!(rows.len(), 4, "{rows:?}");
    assert!(
        rows.windows(2).all(|w| w[0].1 >= w[1].1),
        "ranked best first: {rows:?}"
    );
    assert!(
        rows.iter().all(|(_, kwh)| *kwh > 1.0),
        "every candidate makes energy: {rows:?}"
    );
    assert!(r.stdout.contains("border-south"), "{}", r.stdout);

    // The bumps slow SUMO's traffic: crossings near the bump edge's 8 mph, not the street's 50 km/h;
    // vTypes map by id, by guiShape (passenger/van → class-e) and by vClass (delivery → pickup).
    let r = bumpyield(
        dir.path(),
        &[
            "run",
            &scenario.to_string_lossy(),
            "--out",
            "run",
            "--report",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let run_dir = dir.path().join("run");
    // The report ranks the four placements and maps them on the network, each labelled;
    // speeds in the scenario's mph (its bumps' speed).
    let page = std::fs::read_to_string(run_dir.join("report.html")).expect("report.html");
    for id in [
        "site-ranking",
        "map",
        "monthly",
        "speeds",
        "hourly",
        "comfort",
    ] {
        assert!(page.contains(&format!("<svg id=\"{id}\"")), "no {id}");
    }
    let map = &page[page.find("<svg id=\"map\"").expect("map")..];
    let map = &map[..map.find("</svg>").expect("closed")];
    for (site, _) in &rows {
        assert!(
            map.contains(&format!(">{site} (")),
            "{site} not labelled on the map"
        );
    }
    assert!(map.matches("<polyline").count() > 4, "the network is drawn");
    assert!(page.contains("speed at the bump (mph)"));
    let rows = records(&std::fs::read_to_string(run_dir.join("crossings.csv")).expect("crossings"));
    let mut speeds: Vec<f64> = rows.iter().map(|r| f(r, "speed_mps")).collect();
    speeds.sort_by(f64::total_cmp);
    assert!(
        speeds[speeds.len() / 2] < 8.0 * 0.44704,
        "median {}",
        speeds[speeds.len() / 2]
    );
    for model in ["class-e", "pickup", "bus", "class-c"] {
        assert!(rows.iter().any(|r| r["vehicle"] == model), "no {model}");
    }
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn ctrl_c_ends_sumo_and_keeps_what_was_computed() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = weekday_copy(dir.path(), "traci");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out"])
        .current_dir(&folder)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    // Wait until SUMO runs for this scenario (its network path is unique to this test).
    let net = std::fs::canonicalize(folder.join("campus.net.xml")).expect("net");
    let sumo_running = || {
        std::process::Command::new("pgrep")
            .args(["-f", &net.to_string_lossy()])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false)
    };
    let start = std::time::Instant::now();
    while !sumo_running() && start.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(sumo_running(), "SUMO never started");
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let out = child.wait_with_output().expect("bumpyield ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(
        !stderr.contains("site-days"),
        "no batch after the interrupt: {stderr}"
    );
    std::thread::sleep(std::time::Duration::from_millis(200));
    assert!(!sumo_running(), "SUMO is still running after the interrupt");
    assert!(
        !folder.join("out").exists() && folder.join("out.partial/errors.txt").is_file(),
        "no output set from an interrupted run, what it did in out.partial"
    );
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_failing_sumo_run_keeps_the_other_days() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = weekday_copy(dir.path(), "sumo-output");
    // Saturday's routes name an edge the network does not have: SUMO stops with an error.
    std::fs::write(
        folder.join("broken.rou.xml"),
        "<routes>\n<route id=\"r\" edges=\"nowhere\"/>\n<vehicle id=\"v\" route=\"r\" depart=\"0\"/>\n</routes>\n",
    )
    .expect("write");
    let text = std::fs::read_to_string(folder.join("scenario.toml")).expect("scenario");
    let text = text.replace(
        "weekday = \"weekday.rou.xml\"\n",
        "weekday = \"weekday.rou.xml\"\nsaturday = \"broken.rou.xml\"\n",
    );
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    let r = bumpyield(&folder, &["run", ".", "--out", "out"]);
    assert_eq!(r.code, 1, "a day failed while the others ran: {}", r.stderr);
    assert!(
        r.stderr.contains("saturday") && r.stderr.contains("nowhere"),
        "SUMO's own words: {}",
        r.stderr
    );
    let partial = folder.join("out.partial");
    let kept = records(&std::fs::read_to_string(partial.join("crossings.csv")).expect("kept"));
    assert!(
        kept.len() > 500 && kept.iter().all(|c| c["day_type"] == "weekday"),
        "{}",
        kept.len()
    );
    let errors = std::fs::read_to_string(partial.join("errors.txt")).expect("errors.txt");
    assert!(errors.contains("broken.rou.xml"), "{errors}");
}

/// The weekday copy set to join a SUMO on `port` as client 2 instead of spawning one.
fn joining_copy(dir: &Path, port: u16) -> std::path::PathBuf {
    let folder = weekday_copy(dir, "traci");
    let joined = dir.join("joined");
    std::fs::rename(&folder, &joined).expect("rename");
    let text = std::fs::read_to_string(joined.join("scenario.toml")).expect("scenario");
    let text = text.replace(
        "net = \"campus.net.xml\"\n",
        &format!("net = \"campus.net.xml\"\njoin = {{ address = \"127.0.0.1:{port}\", order = 2, day_type = \"weekday\" }}\n"),
    );
    std::fs::write(joined.join("scenario.toml"), text).expect("write");
    joined
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_joined_sumo_gives_the_crossings_of_a_spawned_one() {
    need_sumo();
    use sumo_bridge::traci::{free_port, TraciClient};
    use sumo_bridge::CrossingSource;
    let dir = tempfile::tempdir().expect("temp dir");
    let port = free_port().expect("port");
    let joined = joining_copy(dir.path(), port);
    // Someone else's SUMO, started as `sumo prepare` says, with a controller of its own as
    // client 1 (here one that only steps).
    let prepared = bumpyield(
        &joined,
        &["sumo", "prepare", ".", "--out", "prepared", "--json"],
    );
    assert_eq!(prepared.code, 0, "{}", prepared.stderr);
    let json: serde_json::Value = serde_json::from_str(&prepared.stdout).expect("json");
    let args: Vec<String> =
        serde_json::from_value(json["sumo_args"]["weekday"].clone()).expect("weekday's arguments");
    let home = std::env::var_os("SUMO_HOME").expect("SUMO_HOME");
    let mut sumo = std::process::Command::new(Path::new(&home).join("bin/sumo"))
        .args(&args)
        .args(["--remote-port", &port.to_string(), "--num-clients", "2"])
        .current_dir(&joined)
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("sumo starts");
    let controller = std::thread::spawn(move || {
        TraciClient {
            addr: ([127, 0, 0, 1], port).into(),
            order: 1,
            detectors: Vec::new(),
            end_s: 86_400.0,
            timeouts: Default::default(),
            cancel: Default::default(),
        }
        .crossings()
    });
    run(&joined);
    controller
        .join()
        .expect("controller")
        .expect("controller stepped the day");
    assert!(sumo.wait().expect("sumo ends").success());

    let spawned = weekday_copy(dir.path(), "traci");
    run(&spawned);
    let (a, b) = (crossings(&spawned), crossings(&joined));
    assert!(a.len() > 500, "{} weekday crossings", a.len());
    assert_eq!(a, b, "the same SUMO day, joined or spawned");
}

#[test]
fn joining_a_sumo_is_checked_before_any_sumo_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let joined = joining_copy(dir.path(), 8813);
    let scenario = joined.join("scenario.toml");
    let text = std::fs::read_to_string(&scenario).expect("scenario");
    for (from, to, expected) in [
        (
            "replications = 1",
            "replications = 3",
            "key `sumo.join`: a joined SUMO is one run of its day type: set calendar.replications = 1 (it is 3)",
        ),
        (
            "day_type = \"weekday\" }",
            "day_type = \"sunday\" }",
            "key `sumo.join.day_type`: `sunday` has no route file: expected a day type of `sumo.routes` or `sumo.day_types`",
        ),
        (
            "127.0.0.1:8813",
            "localhost",
            "key `sumo.join.address`: expected host:port such as \"127.0.0.1:8813\", got `localhost`",
        ),
    ] {
        std::fs::write(&scenario, text.replace(from, to)).expect("write");
        let r = bumpyield(&joined, &["run", "."]);
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert!(r.stderr.contains(expected), "{}", r.stderr);
    }
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn joining_a_sumo_without_the_detectors_says_what_it_needs() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let port = sumo_bridge::traci::free_port().expect("port");
    let joined = joining_copy(dir.path(), port);
    let text = std::fs::read_to_string(joined.join("scenario.toml")).expect("scenario");
    std::fs::write(
        joined.join("scenario.toml"),
        text.replace("order = 2", "order = 1"),
    )
    .expect("write");
    let home = std::env::var_os("SUMO_HOME").expect("SUMO_HOME");
    let mut sumo = std::process::Command::new(Path::new(&home).join("bin/sumo"))
        .args([
            "-n",
            "campus.net.xml",
            "-r",
            "weekday.rou.xml",
            "--end",
            "600",
        ])
        .args(["--remote-port", &port.to_string(), "--no-step-log"])
        .current_dir(&joined)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("sumo starts");
    let r = bumpyield(&joined, &["run", "."]);
    let _ = sumo.kill();
    let _ = sumo.wait();
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains(&format!("key `sumo.join`: the SUMO at 127.0.0.1:{port} for weekday (it must run with --remote-port, --num-clients and the detectors of `bumpyield sumo prepare`)")),
        "{}",
        r.stderr
    );
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_day_type_pointed_at_an_empty_demand_is_a_warning() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = weekday_copy(dir.path(), "sumo-output");
    std::fs::write(folder.join("empty.rou.xml"), "<routes>\n</routes>\n").expect("write");
    let text = std::fs::read_to_string(folder.join("scenario.toml")).expect("scenario");
    let text = text.replace(
        "weekday = \"weekday.rou.xml\"\n",
        "weekday = \"weekday.rou.xml\"\nsaturday = \"empty.rou.xml\"\n",
    );
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    let r = bumpyield(&folder, &["run", ".", "--out", "out"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let said = "has no vehicles on saturday from its source, SUMO (key `sumo.routes.saturday`)";
    assert!(r.stderr.contains(said), "{}", r.stderr);
    let summary = std::fs::read_to_string(folder.join("out/summary.json")).expect("summary");
    assert!(summary.contains(said), "{summary}");
    let strict = bumpyield(&folder, &["run", ".", "--out", "out", "--strict"]);
    assert_eq!(strict.code, 1, "{}", strict.stderr);
}

/// Every file below `dir`, with its bytes.
fn tree(dir: &Path) -> BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(dir).expect("folder") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            out.extend(tree(&path));
        } else {
            let bytes = std::fs::read(&path).expect("read");
            out.insert(path, bytes);
        }
    }
    out
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn pasubio_as_published_gives_the_crossings_of_sumos_own_loops() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    let before = tree(&folder);
    let out = dir.path().join("out");
    let r = bumpyield(
        &folder,
        &["run", ".", "--out", &out.to_string_lossy(), "--quiet"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(tree(&folder), before, "nothing written beside the scenario");
    let ours = records(&std::fs::read_to_string(out.join("crossings.csv")).expect("crossings"));

    // A plain SUMO run of the same configuration and seed, with SUMO's own instant loops at
    // the sites' detectors (lane and position), in a copy of the SUMO files.
    let plain = dir.path().join("plain");
    std::fs::create_dir_all(&plain).expect("folder");
    for (from, _) in tree(&folder.join("sumo")) {
        std::fs::copy(&from, plain.join(from.file_name().expect("name"))).expect("copy");
    }
    let stations = [
        ("via-pasubio-north", "2.19_0.127_8_1__l0"),
        ("station-2.20-2.19", "2.20_2.19_4_1__l0"),
        ("station-0.127-2.20", "0.127_2.20_2_1__l1"),
        ("station-0.127-2.33", "0.127_2.33_2_1__l0"),
    ];
    let detectors = std::fs::read_to_string(plain.join("pasubio_detectors.add.xml")).expect("dets");
    let mut loops = String::from("<additional>\n");
    for (site, id) in stations {
        let line = detectors
            .lines()
            .find(|l| l.contains(&format!("id=\"{id}\"")) && !l.trim_start().starts_with("<!--"))
            .expect("the city's detector");
        let attr = |name: &str| {
            let start = line.find(&format!("{name}=\"")).expect(name) + name.len() + 2;
            line[start..].split('"').next().expect("value").to_string()
        };
        loops.push_str(&format!(
            "<instantInductionLoop id=\"{site}\" lane=\"{}\" pos=\"{}\" file=\"instant.xml\"/>\n",
            attr("lane"),
            attr("pos")
        ));
    }
    loops.push_str("</additional>\n");
    std::fs::write(plain.join("loops.add.xml"), loops).expect("write");
    let config = std::fs::read_to_string(plain.join("run.sumocfg")).expect("config");
    let additional = config
        .split("additional-files value=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .expect("the config's additional files")
        .to_string();
    let home = std::env::var_os("SUMO_HOME").expect("SUMO_HOME");
    let status = std::process::Command::new(Path::new(&home).join("bin/sumo"))
        .args(["-c", "run.sumocfg", "--seed", "42", "--no-warnings"])
        .args(["-a", &format!("{additional},loops.add.xml")])
        .current_dir(&plain)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .expect("sumo runs");
    assert!(status.success());
    let instant = std::fs::read_to_string(plain.join("instant.xml")).expect("instant output");
    let mut theirs: Vec<(String, String, f64, f64)> = instant
        .lines()
        .filter(|l| l.contains("state=\"enter\""))
        .map(|l| {
            let attr = |name: &str| {
                let start = l.find(&format!(" {name}=\"")).expect(name) + name.len() + 3;
                l[start..].split('"').next().expect("value").to_string()
            };
            (
                attr("id"),
                attr("vehID"),
                attr("time").parse().expect("time"),
                attr("speed").parse().expect("speed"),
            )
        })
        .collect();
    theirs.sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
    let mut mine: Vec<(String, String, f64, f64)> = ours
        .iter()
        .map(|c| {
            (
                c["site"].clone(),
                c["vehicle_id"].clone(),
                // When SUMO's vehicle reached the loop (it may then wait for the harvester).
                f(c, "time_s") - f(c, "waited_s"),
                f(c, "speed_mps"),
            )
        })
        .collect();
    mine.sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
    assert!(
        theirs.len() > 1000,
        "{} crossings at the city's stations",
        theirs.len()
    );
    assert_eq!(mine.len(), theirs.len(), "vehicle for vehicle");
    for (m, t) in mine.iter().zip(&theirs) {
        assert_eq!((&m.0, &m.1), (&t.0, &t.1));
        // One step of the configuration (1 s), speeds as SUMO prints them (two decimals).
        assert!((m.2 - t.2).abs() <= 1.0 + 1e-9, "{m:?} vs {t:?}");
        assert!((m.3 - t.3).abs() <= 0.01 + 1e-9, "{m:?} vs {t:?}");
    }
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_bump_at_a_fractional_position_is_written_in() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let shipped = here().join("scenarios/street-grid");
    let folder = dir.path().join("grid");
    std::fs::create_dir_all(&folder).expect("folder");
    for (from, _) in tree(&shipped) {
        std::fs::copy(&from, folder.join(from.file_name().expect("name"))).expect("copy");
    }
    let text = std::fs::read_to_string(folder.join("scenario.toml")).expect("scenario");
    // netconvert names split edges by whole metres: a bump starting at 72.5 m was lost.
    let text = text.replacen("pos = 75.0", "pos = 74.5", 1);
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    let r = bumpyield(
        &folder,
        &["sumo", "prepare", ".", "--out", "prepared", "--json"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let net = std::fs::read_to_string(folder.join("prepared/bumps.net.xml")).expect("net");
    assert!(
        net.contains("B1C1.bump@72.5"),
        "the bump edge is in the network"
    );
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn sumo_options_in_the_scenario_override_the_configuration() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    let scenario = folder.join("scenario.toml");
    let text = std::fs::read_to_string(&scenario).expect("scenario");
    let text = text.replace(
        "day_types = [\"weekday\"]\n",
        "day_types = [\"weekday\"]\noptions = { \"step-length\" = \"0.5\", begin = \"1800\" }\n",
    );
    std::fs::write(&scenario, text).expect("write");
    let out = dir.path().join("out");
    let r = bumpyield(
        &folder,
        &["run", ".", "--out", &out.to_string_lossy(), "--quiet"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary");
    assert!(
        summary.contains("\"--step-length=0.5\"") && summary.contains("\"--begin=1800\""),
        "{summary}"
    );
    assert!(
        summary.contains("\"sumo/run.sumocfg\""),
        "the config is hashed: {summary}"
    );
    let rows = records(&std::fs::read_to_string(out.join("crossings.csv")).expect("crossings"));
    assert!(rows.len() > 300, "{}", rows.len());
    assert!(
        rows.iter()
            .all(|c| f(c, "time_s") - f(c, "waited_s") >= 1800.0),
        "SUMO began at 1800 s"
    );
}

/// Each crossing as (site, vehicle) → (arrival at the loop, speed), for comparing sources.
fn arrivals(out: &Path) -> BTreeMap<(String, String), (f64, f64)> {
    records(&std::fs::read_to_string(out.join("crossings.csv")).expect("crossings"))
        .iter()
        .map(|c| {
            (
                (c["site"].clone(), c["vehicle_id"].clone()),
                (f(c, "time_s") - f(c, "waited_s"), f(c, "speed_mps")),
            )
        })
        .collect()
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn every_source_gives_the_same_crossings_on_pasubio() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let mut sources = vec!["sumo-output", "sumo-output-socket", "traci"];
    if cfg!(feature = "libsumo") {
        sources.push("libsumo");
    }
    let mut runs = Vec::new();
    for source in sources {
        let folder = pasubio_copy(&dir.path().join(source));
        let scenario = folder.join("scenario.toml");
        let text = std::fs::read_to_string(&scenario).expect("scenario");
        let text = text.replace(
            "day_types = [\"weekday\"]\n",
            &format!("day_types = [\"weekday\"]\nsource = \"{source}\"\n"),
        );
        std::fs::write(&scenario, text).expect("write");
        let out = dir.path().join(source).join("out");
        let r = bumpyield(
            &folder,
            &["run", ".", "--out", &out.to_string_lossy(), "--quiet"],
        );
        assert_eq!(r.code, 0, "{source}: {}", r.stderr);
        runs.push((source, arrivals(&out)));
    }
    let (_, reference) = &runs[0];
    assert!(reference.len() > 1000, "{}", reference.len());
    for (source, got) in &runs[1..] {
        let keys: Vec<_> = got.keys().collect();
        let expected: Vec<_> = reference.keys().collect();
        assert_eq!(
            keys, expected,
            "{source}: the same vehicles at the same sites"
        );
        for (key, (t, v)) in got {
            let (t0, v0) = reference[key];
            assert!(
                (t - t0).abs() <= 1.0 + 1e-9 && (v - v0).abs() <= 0.01 + 1e-9,
                "{source}: {key:?} at {t} s, {v} m/s against {t0} s, {v0} m/s"
            );
        }
    }
}

/// The lane-drop fixture (tests/fixtures/lane-drop) in `dir`, with `source`.
fn lane_drop(dir: &Path, source: &str) -> std::path::PathBuf {
    let folder = dir.join(source);
    std::fs::create_dir_all(&folder).expect("folder");
    for (from, _) in tree(&here().join("tests/fixtures/lane-drop")) {
        std::fs::copy(&from, folder.join(from.file_name().expect("name"))).expect("copy");
    }
    let scenario = folder.join("scenario.toml");
    let text = std::fs::read_to_string(&scenario).expect("scenario");
    let text = text.replace(
        "source = \"sumo-output\"",
        &format!("source = \"{source}\""),
    );
    std::fs::write(&scenario, text).expect("write");
    folder
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_lane_change_on_a_site_is_one_crossing_on_the_lane_the_front_reached_it() {
    // Lane A_0 ends after the sites: its vehicles change lane along A, some in the very step
    // in which their front passes a site (the file source counted those twice, the stepped
    // ones put some on the lane they changed to).
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let mut runs = Vec::new();
    for source in ["sumo-output", "traci"] {
        let folder = lane_drop(dir.path(), source);
        run(&folder);
        let rows = crossings(&folder);
        let mut by_pass: BTreeMap<(String, String), (String, f64)> = BTreeMap::new();
        for c in &rows {
            let arrival = f(c, "time_s") - f(c, "waited_s");
            let earlier = by_pass.insert(
                (c["site"].clone(), c["vehicle_id"].clone()),
                (c["lane"].clone(), arrival),
            );
            assert!(
                earlier.is_none(),
                "{source}: {} counted twice at {}",
                c["vehicle_id"],
                c["site"]
            );
        }
        runs.push((source, by_pass));
    }
    let (file, stepped) = (&runs[0].1, &runs[1].1);
    assert!(file.len() > 3000, "{} crossings", file.len());
    assert_eq!(
        file.keys().collect::<Vec<_>>(),
        stepped.keys().collect::<Vec<_>>(),
        "the same vehicles at the same sites"
    );
    for (pass, (lane, t)) in file {
        let (lane2, t2) = &stepped[pass];
        assert_eq!(
            lane, lane2,
            "{pass:?}: the lane its front reached the site on"
        );
        assert!((t - t2).abs() < 0.01, "{pass:?}: {t} s against {t2} s");
    }
}
