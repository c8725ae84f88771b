//! A SUMO user's configuration, checked at load (no SUMO needed): what is missing or cannot be
//! simulated is said before SUMO runs, naming the file and what to add. The tests that run
//! SUMO (a configuration runs as it does in SUMO) are ignored under plain `cargo test`; `cargo
//! xtask test` runs them.

mod common;

use common::{bumpyield, here, pasubio_copy};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `bumpyield run` without SUMO: the scenario must be refused at load, exit 2.
fn refused(folder: &Path) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out"])
        .current_dir(folder)
        .env_remove("SUMO_HOME")
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(!folder.join("out").exists());
    stderr
}

fn edit(file: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(file).expect("read");
    assert!(text.contains(from), "{from}");
    std::fs::write(file, text.replacen(from, to, 1)).expect("write");
}

#[test]
fn a_config_whose_route_file_is_missing_names_the_config_and_the_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    std::fs::remove_file(folder.join("sumo/pasubio.rou.xml")).expect("remove");
    let stderr = refused(&folder);
    assert!(
        stderr.contains("sumo/run.sumocfg names the route file")
            && stderr.contains("pasubio.rou.xml"),
        "{stderr}"
    );
}

#[test]
fn a_vtype_that_nothing_resolves_is_refused_naming_it_and_the_key_to_add() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    // A vType of a vClass with no model and no guiShape of the library's table.
    edit(
        &folder.join("sumo/pasubio_vtypes.add.xml"),
        "<routes>",
        "<routes>\n    <vType id=\"cargo-bike\" vClass=\"custom1\"/>",
    );
    let stderr = refused(&folder);
    assert!(
        stderr.contains("SUMO vType `cargo-bike` (vClass `custom1`, guiShape `none`) has no vehicle model: map it in [sumo.vtypes]"),
        "{stderr}"
    );
}

#[test]
fn a_config_needs_the_day_types_its_demand_stands_for() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    edit(
        &folder.join("scenario.toml"),
        "day_types = [\"weekday\"]\n",
        "",
    );
    let stderr = refused(&folder);
    assert!(stderr.contains("key `sumo.day_types`"), "{stderr}");
}

#[test]
fn a_site_at_an_unknown_detector_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    edit(
        &folder.join("scenario.toml"),
        "detector = \"2.19_0.127_8_1__l0\"",
        "detector = \"2.19_0.127_8_1__l9\"",
    );
    let stderr = refused(&folder);
    assert!(
        stderr.contains("key `site[0].sumo`: no induction loop `2.19_0.127_8_1__l9`"),
        "{stderr}"
    );
}

#[test]
fn sumo_options_that_name_files_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    edit(
        &folder.join("scenario.toml"),
        "day_types = [\"weekday\"]\n",
        "day_types = [\"weekday\"]\noptions = { \"tripinfo-output\" = \"/tmp/x.xml\" }\n",
    );
    let stderr = refused(&folder);
    assert!(
        stderr.contains("key `sumo.options.tripinfo-output`"),
        "{stderr}"
    );
}

#[test]
fn sumo_prepare_writes_the_detectors_of_a_configs_sites() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    // No SUMO needed without bumps: the network is the scenario's.
    let r = bumpyield(
        &folder,
        &["sumo", "prepare", ".", "--out", "prepared", "--json"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let loops = std::fs::read_to_string(folder.join("prepared/bumpyield.e1.xml")).expect("loops");
    assert!(
        loops.contains("lane=\"46_0\"") && loops.contains("pos=\"105\""),
        "{loops}"
    );
    let json: serde_json::Value = serde_json::from_str(&r.stdout).expect("json");
    let args = json["sumo_args"]["weekday"].to_string();
    assert!(
        args.contains("pasubio_vtypes.add.xml") && args.contains("--tripinfo-output=tripinfos.xml"),
        "{args}"
    );
    let config = std::fs::read_to_string(folder.join("prepared/weekday.sumocfg")).expect("sumocfg");
    assert!(
        config.contains("<net-file value=") && config.contains("bumpyield.e1.xml"),
        "{config}"
    );
    let loops = std::fs::read_to_string(folder.join("prepared/bumpyield.e1.xml")).expect("loops");
    assert!(
        loops.contains("file=\"bumpyield-e1-output.xml\""),
        "a real file, not NUL: {loops}"
    );
}

#[test]
fn sites_from_makes_a_site_of_every_loop_of_the_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    let scenario = folder.join("scenario.toml");
    let text = std::fs::read_to_string(&scenario).expect("scenario");
    let head = text
        .split("[[site]]")
        .next()
        .expect("before the sites")
        .to_string();
    std::fs::write(
        &scenario,
        head.replace(
            "day_types = [\"weekday\"]\n",
            "day_types = [\"weekday\"]\nsites_from = \"sumo/pasubio_detectors.add.xml\"\n",
        ),
    )
    .expect("write");
    let r = bumpyield(&folder, &["sumo", "prepare", ".", "--out", "prepared"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let detectors =
        std::fs::read_to_string(folder.join("sumo/pasubio_detectors.add.xml")).expect("dets");
    // The file's loops outside its comments (one comment spans several lines).
    let mut active = 0;
    for (i, text) in detectors.split("<!--").enumerate() {
        let live = if i == 0 {
            text
        } else {
            text.split_once("-->").map_or("", |(_, after)| after)
        };
        active += live.matches("<e1Detector").count();
    }
    let loops = std::fs::read_to_string(folder.join("prepared/bumpyield.e1.xml")).expect("loops");
    assert!(active > 20, "{active}");
    assert_eq!(loops.matches("<inductionLoop").count(), active);
    assert!(
        loops.contains("id=\"bump_2.19_0.127_8_1__l0_46_0\""),
        "{loops}"
    );
}

#[test]
fn a_site_at_a_point_goes_on_the_nearest_car_lane() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    // The first point of lane 46_0 (the count station 2.19_0.127_8_1's lane), 0.3 m aside.
    let net = std::fs::read_to_string(folder.join("sumo/pasubio_buslanes.net.xml")).expect("net");
    let lane = net
        .lines()
        .find(|l| l.contains("<lane id=\"46_0\""))
        .expect("lane 46_0");
    let shape = lane
        .split("shape=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .expect("shape");
    let (x, y) = shape
        .split_whitespace()
        .next()
        .and_then(|p| p.split_once(','))
        .expect("point");
    let (x, y): (f64, f64) = (x.parse().expect("x"), y.parse().expect("y"));
    edit(
        &folder.join("scenario.toml"),
        "sumo = { detector = \"2.19_0.127_8_1__l0\" }",
        &format!("sumo = {{ x = {}, y = {} }}", x + 0.3, y),
    );
    let r = bumpyield(&folder, &["sumo", "prepare", ".", "--out", "prepared"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let loops = std::fs::read_to_string(folder.join("prepared/bumpyield.e1.xml")).expect("loops");
    assert!(loops.contains("lane=\"46_0\""), "{loops}");
    // A point and a lane at once is refused.
    edit(
        &folder.join("scenario.toml"),
        &format!("x = {}, y = {} }}", x + 0.3, y),
        &format!("x = {}, y = {}, edge = \"46\" }}", x + 0.3, y),
    );
    let stderr = refused(&folder);
    assert!(
        stderr.contains("a point gives the lane and the position"),
        "{stderr}"
    );
}

/// Every file under `dir` with its bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(dir).expect("folder") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            out.extend(tree(&path));
        } else {
            out.insert(path.clone(), std::fs::read(&path).expect("read"));
        }
    }
    out
}

/// The shipped street-grid as a SUMO user's configuration in `dir/name`: `run.sumocfg` runs its
/// network and weekday demand from 7 to 8 am with `output` in its `<output>` section; with
/// `additional`, that text is `outputs.add.xml`, loaded. Its first site, bumps and a baseline.
fn grid_config(dir: &Path, name: &str, output: &str, additional: Option<&str>) -> PathBuf {
    let shipped = here().join("scenarios/street-grid");
    let folder = dir.join(name);
    std::fs::create_dir_all(folder.join("results")).expect("folder");
    // The folder a configuration's output names must exist, for SUMO as here.
    std::fs::write(
        folder.join("results/README"),
        "outputs of a plain SUMO run\n",
    )
    .expect("write");
    for file in ["grid.net.xml", "weekday.rou.xml"] {
        std::fs::copy(shipped.join(file), folder.join(file)).expect("copy");
    }
    let additional_files = match additional {
        Some(text) => {
            std::fs::write(folder.join("outputs.add.xml"), text).expect("write");
            "\n        <additional-files value=\"outputs.add.xml\"/>"
        }
        None => "",
    };
    std::fs::write(
        folder.join("run.sumocfg"),
        format!(
            "<configuration>\n    <input>\n        <net-file value=\"grid.net.xml\"/>\n        \
             <route-files value=\"weekday.rou.xml\"/>{additional_files}\n    </input>\n    \
             <output>{output}</output>\n    <time><begin value=\"25200\"/><end value=\"28800\"/></time>\n</configuration>\n"
        ),
    )
    .expect("write");
    let text = std::fs::read_to_string(shipped.join("scenario.toml")).expect("scenario");
    let sumo = text.find("\n[sumo]\n").expect("[sumo]") + 1;
    let vtypes = text.find("[sumo.vtypes]").expect("[sumo.vtypes]");
    let second_site = text
        .match_indices("[[site]]")
        .nth(1)
        .expect("a second site")
        .0;
    let economics = text.find("[economics]").expect("[economics]");
    let scenario = format!(
        "{}[sumo]\nconfig = \"run.sumocfg\"\nday_types = [\"weekday\"]\nbumps = {{ length_m = 4.0, speed = \"8mph\" }}\nbaseline = true\n\n{}{}",
        &text[..sumo],
        &text[vtypes..second_site],
        &text[economics..]
    );
    std::fs::write(folder.join("scenario.toml"), scenario).expect("write");
    folder
}

/// `bumpyield run` into `dir/out-<name>`: its crossings, and its worth (the trips against the
/// baseline).
fn run_grid(folder: &Path, dir: &Path) -> (String, String) {
    let name = folder.file_name().expect("name").to_string_lossy();
    let out = dir.join(format!("out-{name}"));
    let r = bumpyield(
        folder,
        &["run", ".", "--out", &out.to_string_lossy(), "--quiet"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let read = |file: &str| std::fs::read_to_string(out.join(file)).expect(file);
    (read("crossings.csv"), read("worth.csv"))
}

#[test]
#[ignore = "needs SUMO: run cargo xtask test"]
fn a_configuration_with_outputs_runs_and_its_output_options_do_not_change_the_readings() {
    let home = std::env::var_os("SUMO_HOME").expect("this test needs SUMO: set SUMO_HOME");
    assert!(
        Path::new(&home).join("bin/sumo").is_file(),
        "no SUMO in SUMO_HOME"
    );
    let dir = tempfile::tempdir().expect("temp dir");
    let plain = grid_config(dir.path(), "plain", "", None);
    // Outputs in the configuration and in an additional file, relative to it and in a folder
    // of it, one named as bumpyield's own detector output and one as its trips; no decimals.
    let busy = grid_config(
        dir.path(),
        "busy",
        "\n        <precision value=\"0\"/>\n        <tripinfo-output value=\"results/trips.xml\"/>\n        <summary-output value=\"results/bumpyield-instant.xml\"/>\n    ",
        Some(
            "<additional>\n    <edgeData id=\"edges\" file=\"bumpyield-tripinfo.xml\" period=\"300\"/>\n    \
             <e1Detector id=\"count\" lane=\"B1C1_0\" pos=\"20\" period=\"300\" file=\"results/count.xml\"/>\n</additional>\n",
        ),
    );
    let before = tree(&busy);
    let (crossings, worth) = run_grid(&busy, dir.path());
    assert_eq!(tree(&busy), before, "nothing written beside the scenario");
    assert!(crossings.lines().count() > 5, "{crossings}");
    assert_eq!(
        (crossings, worth),
        run_grid(&plain, dir.path()),
        "the same crossings and trips as without the configuration's outputs"
    );
    // SUMO, run as the user runs it, takes the same configuration.
    let status = std::process::Command::new(Path::new(&home).join("bin/sumo"))
        .args(["-c", "run.sumocfg", "--no-step-log", "--no-warnings"])
        .current_dir(&busy)
        .status()
        .expect("sumo runs");
    assert!(status.success());
    assert!(busy.join("results/count.xml").is_file());
}

#[test]
fn a_configuration_that_makes_sumo_exit_without_simulating_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = pasubio_copy(dir.path());
    edit(
        &folder.join("sumo/run.sumocfg"),
        "<report>",
        "<report>\n        <save-configuration value=\"saved.sumocfg\"/>",
    );
    let stderr = refused(&folder);
    assert!(
        stderr.contains(
            "run.sumocfg, line 16: <save-configuration> makes SUMO exit without simulating"
        ),
        "{stderr}"
    );
}

/// A shipped SUMO scenario copied into `dir/name` with `extra` (sites) after its own.
fn shipped_with(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let shipped = here().join("scenarios").join(name);
    let folder = dir.join(name);
    std::fs::create_dir_all(&folder).expect("folder");
    for entry in std::fs::read_dir(&shipped).expect("scenario") {
        let path = entry.expect("entry").path();
        std::fs::copy(&path, folder.join(path.file_name().expect("name"))).expect("copy");
    }
    let text = std::fs::read_to_string(folder.join("scenario.toml")).expect("scenario");
    let last_site = text.rfind("[[site]]").expect("a site");
    let after = text[last_site..]
        .find("\n\n")
        .map_or(text.len(), |i| last_site + i + 1);
    let text = format!("{}{extra}{}", &text[..after], &text[after..]);
    std::fs::write(folder.join("scenario.toml"), text).expect("write");
    folder
}

/// Whether the scenario loads: without SUMO, `run` then stops only for want of SUMO.
fn loads(folder: &Path) -> bool {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out"])
        .current_dir(folder)
        .env_remove("SUMO_HOME")
        .output()
        .expect("runs");
    String::from_utf8_lossy(&out.stderr).contains("pip install eclipse-sumo")
}

#[test]
fn sites_whose_harvesters_overlap_are_refused_naming_both() {
    let dir = tempfile::tempdir().expect("temp dir");
    // street-grid's bumps are 4 m long: inner-east's spans 73 to 77 m of edge B1C1.
    let twin = |pos: f64| {
        format!("\n[[site]]\nid = \"twin\"\nsumo = {{ edge = \"B1C1\", pos = {pos:?} }}\n")
    };
    // End to end (79 m, 71 m) too: netconvert cannot split the edge twice at one point.
    for pos in [75.0, 77.5, 71.1, 79.0, 71.0] {
        let folder = shipped_with(
            &dir.path().join(format!("{pos}")),
            "street-grid",
            &twin(pos),
        );
        let stderr = refused(&folder);
        assert!(
            stderr.contains(
                "key `site[4].sumo`: sites `inner-east` and `twin` overlap on lane `B1C1_0`"
            ) && stderr.contains("bumps (4 m and 4 m long)"),
            "{stderr}"
        );
    }
    for pos in [79.1, 70.9] {
        let folder = shipped_with(
            &dir.path().join(format!("{pos}")),
            "street-grid",
            &twin(pos),
        );
        assert!(loads(&folder), "bumps 0.1 m apart at {pos} m");
    }
    // Without bumps, a site is its harvester's cover (the thesis design's: 0.3683 m).
    let gate = |pos: f64| {
        format!("\n[[site]]\nid = \"gate-twin\"\nsumo = {{ edge = \"entry.98\", pos = {pos:?} }}\n")
    };
    let folder = shipped_with(&dir.path().join("cover"), "campus-lot-sumo", &gate(2.2));
    let stderr = refused(&folder);
    assert!(
        stderr.contains("sites `entry` and `gate-twin` overlap on lane `entry.98_0`")
            && stderr.contains("harvesters (0.368 m and 0.368 m long)"),
        "{stderr}"
    );
    let folder = shipped_with(
        &dir.path().join("cover-apart"),
        "campus-lot-sumo",
        &gate(2.3683),
    );
    assert!(loads(&folder), "covers end to end");
}

#[test]
fn an_additional_files_output_into_a_missing_folder_or_a_socket_is_refused_at_load() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (name, file, expected) in [
        (
            "folder",
            "nowhere/count.xml",
            "outputs.add.xml, line 2: <e1Detector file=\"nowhere/count.xml\">: there is no folder",
        ),
        (
            "socket",
            "10.0.0.1:9999",
            "outputs.add.xml, line 2: <e1Detector file=\"10.0.0.1:9999\"> names a TCP connection",
        ),
    ] {
        let additional = format!(
            "<additional>\n    <e1Detector id=\"count\" lane=\"B1C1_0\" pos=\"20\" period=\"300\" file=\"{file}\"/>\n    <edgeData id=\"edges\" file=\"edges.xml\"/>\n</additional>\n"
        );
        let folder = grid_config(dir.path(), name, "", Some(&additional));
        let stderr = refused(&folder);
        assert!(stderr.contains(expected), "{stderr}");
    }
}

/// `[sumo]` refusals name what the user wrote: `sumo.day_types` for the configuration's day
/// types, the configuration's line or `sumo.options` for SUMO's `end`; and day types, speed
/// limits that are no such thing are refused.
#[test]
fn sumo_refusals_name_the_keys_the_user_wrote() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pasubio: [(&str, &str, &str, &str); 7] = [
        (
            "no day types",
            "scenario.toml",
            "day_types = [\"weekday\"]",
            "day_types = []",
        ),
        (
            "a day type of the configuration the calendar lacks",
            "scenario.toml",
            "day_types = [\"weekday\"]",
            "day_types = [\"weekdays\"]",
        ),
        (
            "an end past the day in the configuration",
            "sumo/run.sumocfg",
            "    <input>",
            "    <time>\n        <end value=\"90000\"/>\n    </time>\n\n    <input>",
        ),
        (
            "a begin that is no number in the configuration",
            "sumo/run.sumocfg",
            "    <input>",
            "    <time>\n        <begin value=\"dawn\"/>\n    </time>\n\n    <input>",
        ),
        (
            "an output to a TCP connection in the configuration",
            "sumo/run.sumocfg",
            "<tripinfo-output value=\"tripinfos.xml\"/>",
            "<tripinfo-output value=\"127.0.0.1:9999\"/>",
        ),
        (
            "an end past the day in the options",
            "scenario.toml",
            "day_types = [\"weekday\"]\n",
            "day_types = [\"weekday\"]\noptions = { end = \"90000\" }\n",
        ),
        (
            "a step length out of range in the options",
            "scenario.toml",
            "day_types = [\"weekday\"]\n",
            "day_types = [\"weekday\"]\noptions = { \"step-length\" = \"20\" }\n",
        ),
    ];
    let grid: [(&str, &str, &str); 3] = [
        (
            "a baseline speed limit of 200 mph",
            "speed = \"8mph\" }",
            "speed = \"8mph\" }\nbaseline = { speed = \"200mph\" }",
        ),
        (
            "a bump speed limit of 200 mph",
            "speed = \"8mph\" }",
            "speed = \"200mph\" }",
        ),
        (
            "a day type of the routes the calendar lacks",
            "weekday = \"weekday.rou.xml\"",
            "weekdays = \"weekday.rou.xml\"",
        ),
    ];
    let mut report = String::new();
    let mut say = |name: &str, folder: &Path| {
        let stderr = refused(folder);
        assert!(
            !stderr.contains("pip install"),
            "{name}: refused at load: {stderr}"
        );
        let canonical = folder.canonicalize().expect("folder");
        let stderr = stderr.replace(&canonical.to_string_lossy().into_owned(), "[folder]");
        report.push_str(&format!("## {name}\n{}\n", stderr.trim_end()));
    };
    for (i, (name, file, from, to)) in pasubio.into_iter().enumerate() {
        let folder = pasubio_copy(&dir.path().join(format!("pasubio-{i}")));
        edit(&folder.join(file), from, to);
        say(name, &folder);
    }
    for (i, (name, from, to)) in grid.into_iter().enumerate() {
        let folder = shipped_with(&dir.path().join(format!("grid-{i}")), "street-grid", "");
        edit(&folder.join("scenario.toml"), from, to);
        say(name, &folder);
    }
    insta::assert_snapshot!(report);
}
