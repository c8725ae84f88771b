//! A SUMO user's configuration, checked at load (no SUMO needed): what is missing or cannot be
//! simulated is said before SUMO runs, naming the file and what to add.

mod common;

use common::{bumpyield, pasubio_copy};
use std::path::Path;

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
