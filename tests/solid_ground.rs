//! The program around the physics: outputs that never lie, output sets replaced whole or not at
//! all, inputs that cannot hurt, exit codes that mean one thing. Each test pins a finding of the
//! hostile audit of the release binary.

mod common;

use common::{bumpyield, here, Run};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A small scenario: one lane, a few class-c cars on weekdays (about a second to run).
const SMALL: &str = r#"
[scenario]
name = "small"
[calendar]
year = 2027
[[site]]
id = "a"
[[traffic]]
site = "a"
day_types = ["weekday"]
vehicles_per_day = 20
mix = { class-c = 1.0 }
speed = { mean = "7mph", sd = "1mph", min = "5mph", max = "9mph" }
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write");
    path
}

/// Every file of a folder with its bytes, sorted by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .expect("folder")
        .map(|e| {
            let e = e.expect("entry");
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).expect("read"))
        })
        .collect();
    files.sort();
    files
}

/// The names in a folder (staging folders show up here if left behind).
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .expect("folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

fn run_ok(dir: &Path, args: &[&str]) -> Run {
    let run = bumpyield(dir, args);
    assert_eq!(run.code, 0, "{args:?}: {}", run.stderr);
    run
}

/// SMALL with a design of its own for the site, its keys given in `design`.
fn small_with_design(design: &str) -> String {
    SMALL.replace(
        "[[site]]\nid = \"a\"\n",
        &format!(
            "[designs.d]\nbase = \"thesis\"\n{design}\n[[site]]\nid = \"a\"\ndesign = \"d\"\n"
        ),
    )
}

/// SMALL at the loosest solver tolerance the key accepts: its energy balance cannot close to
/// `--balance-tol 1e-9`.
fn loose() -> String {
    SMALL.replace("name = \"small\"", "name = \"small\"\nrtol = 1e-3")
}

#[test]
fn a_crossing_that_breaks_the_energy_balance_fails_the_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    // rtol = 0.9 gave +7 % kWh silently.
    write(d, "scenario.toml", &loose());
    let run = bumpyield(d, &["run", ".", "--out", "out", "--balance-tol", "1e-9"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    for named in [
        "site `a`",
        "lane `1`",
        "weekday",
        "vehicle a/1/",
        " s: energy balance",
    ] {
        assert!(run.stderr.contains(named), "names {named}: {}", run.stderr);
    }
    assert!(!d.join("out").exists(), "no output set from a failed check");
    let errors = std::fs::read_to_string(d.join("out.partial/errors.txt")).expect("errors.txt");
    assert!(errors.contains("energy balance"), "{errors}");
}

#[test]
fn an_absurd_design_is_refused_before_it_reaches_an_output() {
    // i_f = 1e300: the audit saw 6.3e286 kWh a year with exit 0.
    for (design, key) in [
        ("i_f = 1e300", "`i_f` = 1e300"),
        ("n = 1e300", "`n`"),
        ("k_b = 1e300", "`k_b`"),
    ] {
        refused(&small_with_design(design), key);
    }
}

#[test]
fn a_vehicle_that_is_no_vehicle_is_refused_instead_of_stalling_the_solver() {
    // m_s = 1e-6 kg: a crossing that never ended, memory growing 125 MB/s.
    let text = format!(
        "{}[vehicles.dust]\nbase = \"class-c\"\nm_s = 1e-6\n",
        SMALL.replace("mix = { class-c = 1.0 }", "mix = { dust = 1.0 }")
    );
    refused(&text, "m_s");
}

#[test]
fn no_output_holds_a_number_that_is_not_finite() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out", "--report"]);
    for (name, bytes) in snapshot(&d.join("out")) {
        let text = String::from_utf8_lossy(&bytes).to_lowercase();
        // serde_json writes a NaN as null: no null may stand in summary.json.
        let bad: &[&str] = match name.as_str() {
            "summary.json" => &["null", "nan", "inf"],
            "report.html" | ".bumpyield-output" => &[],
            _ => &["nan", "inf"],
        };
        for b in bad {
            assert!(!text.contains(b), "{name} holds `{b}`");
        }
    }
}

#[test]
fn a_second_run_replaces_the_whole_set_and_no_stale_file_survives() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out", "--report"]);
    assert!(d.join("out/report.html").is_file());
    let run = run_ok(d, &["run", ".", "--out", "out", "--seed", "9"]);
    assert!(run.stdout.contains("outputs in out"), "{}", run.stdout);
    assert!(
        !d.join("out/report.html").exists(),
        "report.html of the earlier run survived"
    );
    let summary = std::fs::read_to_string(d.join("out/summary.json")).expect("summary");
    assert!(summary.contains("\"seed\": 9"), "{summary}");
    assert_eq!(
        names(d),
        ["out", "scenario.toml"],
        "no staging folder left behind"
    );
}

#[test]
fn a_failed_run_leaves_the_previous_outputs_whole() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out"]);
    let before = snapshot(&d.join("out"));
    write(d, "scenario.toml", &loose());
    let run = bumpyield(d, &["run", ".", "--out", "out", "--balance-tol", "1e-9"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert_eq!(
        snapshot(&d.join("out")),
        before,
        "the previous set is untouched"
    );
    assert!(d.join("out.partial/errors.txt").is_file());
    // A later run that succeeds clears the stale partial folder.
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out"]);
    assert!(
        !d.join("out.partial").exists(),
        "stale out.partial survived a good run"
    );
}

/// A scenario big enough to be interrupted: every weekday of a busy lane, 20 replications.
fn busy(dir: &Path) {
    write(
        dir,
        "scenario.toml",
        &SMALL
            .replace("vehicles_per_day = 20", "vehicles_per_day = 3000")
            .replace("year = 2027", "year = 2027\nreplications = 40"),
    );
}

/// Starts a run, sends `signal` once it has begun its batch, and waits for it.
fn interrupted_run(dir: &Path, signal: &str) -> Run {
    interrupted(dir, &["run", ".", "--out", "out", "--threads", "2"], signal)
}

/// Starts bumpyield with `args`, sends `signal` once it has begun its batch, and waits for it.
fn interrupted(dir: &Path, args: &[&str], signal: &str) -> Run {
    let child = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    // Long enough to be inside the batch (the scenario takes far longer than this to run).
    std::thread::sleep(Duration::from_millis(700));
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let started = Instant::now();
    let out = child.wait_with_output().expect("waits");
    assert!(
        started.elapsed() < Duration::from_secs(30),
        "stopped promptly"
    );
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn check_interrupt(signal: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out"]);
    let before = snapshot(&d.join("out"));
    busy(d);
    let run = interrupted_run(d, signal);
    assert_eq!(run.code, 130, "{}", run.stderr);
    assert_eq!(
        run.stderr.matches("interrupted").count(),
        2,
        "said once, then where the partial results went: {}",
        run.stderr
    );
    assert!(!run.stderr.contains("failed"), "{}", run.stderr);
    assert_eq!(
        snapshot(&d.join("out")),
        before,
        "the previous set is untouched"
    );
    let errors = std::fs::read_to_string(d.join("out.partial/errors.txt")).expect("errors.txt");
    assert_eq!(errors.trim(), "interrupted");
    assert_eq!(
        names(d),
        ["out", "out.partial", "scenario.toml"],
        "no temporary left behind"
    );
}

#[test]
fn an_interrupted_run_leaves_the_previous_outputs_whole() {
    check_interrupt("-INT");
}

#[test]
fn sigterm_is_an_interrupt_too() {
    check_interrupt("-TERM");
}

#[test]
fn an_interrupted_rerun_of_a_finished_shard_leaves_it_whole() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    let shard = [
        "run",
        ".",
        "--shard",
        "0/1",
        "--out",
        "out",
        "--threads",
        "2",
    ];
    run_ok(d, &shard);
    let before = snapshot(&d.join("out/shards/0-of-1"));
    busy(d);
    let run = interrupted(d, &shard, "-INT");
    assert_eq!(run.code, 130, "{}", run.stderr);
    assert_eq!(
        snapshot(&d.join("out/shards/0-of-1")),
        before,
        "the finished shard is untouched"
    );
    // What it computed, if the interrupt came after its start, is beside it.
    if let Ok(partial) = std::fs::read_to_string(d.join("out/shards/0-of-1.partial/manifest.json"))
    {
        assert!(partial.contains("\"status\": \"interrupted\""), "{partial}");
    }
    // The finished shard still merges; a shard that finishes again clears the partial one.
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["merge", "out"]);
    run_ok(d, &shard);
    assert_eq!(names(&d.join("out/shards")), ["0-of-1"]);
}

#[test]
fn a_killed_run_leaves_the_previous_outputs_whole() {
    // SIGKILL runs no code: the swap is one atomic rename, so the old set is either all there
    // or replaced whole; killed mid-batch, it is all there.
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out"]);
    let before = snapshot(&d.join("out"));
    busy(d);
    let run = interrupted_run(d, "-KILL");
    assert_eq!(run.code, -1, "killed: {}", run.stderr);
    assert_eq!(
        snapshot(&d.join("out")),
        before,
        "the previous set is untouched"
    );
    assert!(!d.join("out.partial").exists());
}

#[test]
fn traffic_that_does_not_fit_its_day_is_a_warning() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    // 3 000 vehicles at least 40 s apart need 33 hours.
    let text = SMALL
        .replace("vehicles_per_day = 20", "vehicles_per_day = 3000")
        .replace("mix =", "min_headway_s = 40\nmix =");
    write(d, "scenario.toml", &text);
    let run = run_ok(d, &["run", ".", "--out", "out", "--quiet"]);
    assert!(run.stderr.contains("after midnight"), "{}", run.stderr);
}

#[test]
fn output_never_follows_a_symlink() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    let precious = write(d, "precious.txt", "keep me\n");
    std::os::unix::fs::symlink(&precious, d.join("link.csv")).expect("symlink");
    std::os::unix::fs::symlink(&precious, d.join("link.svg")).expect("symlink");
    std::os::unix::fs::symlink(d.join("elsewhere"), d.join("outlink")).expect("symlink");
    let cases: [&[&str]; 4] = [
        &[
            "crossing",
            "--vehicle",
            "class-d",
            "--speed",
            "5mph",
            "--series",
            "link.csv",
        ],
        &[
            "crossing",
            "--vehicle",
            "class-d",
            "--speed",
            "5mph",
            "--plot",
            "link.svg",
        ],
        &[
            "sweep",
            "--vehicle",
            "class-d",
            "--speeds",
            "5mph",
            "--out",
            "link.csv",
        ],
        &["run", ".", "--out", "outlink"],
    ];
    for args in cases {
        let run = bumpyield(d, args);
        assert_eq!(run.code, 2, "{args:?}: {}", run.stderr);
        assert!(
            run.stderr.contains("symbolic link"),
            "{args:?}: {}",
            run.stderr
        );
    }
    assert_eq!(
        std::fs::read_to_string(&precious).expect("read"),
        "keep me\n"
    );
    assert!(!d.join("elsewhere").exists());
}

#[test]
fn a_device_or_a_folder_is_never_replaced() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    std::fs::create_dir(d.join("folder.csv")).expect("dir");
    let cases: [(&[&str], &str); 3] = [
        (
            &[
                "sweep",
                "--vehicle",
                "class-d",
                "--speeds",
                "5mph",
                "--out",
                "/dev/null",
            ],
            "a device",
        ),
        (
            &[
                "crossing",
                "--vehicle",
                "class-d",
                "--speed",
                "5mph",
                "--series",
                "folder.csv",
            ],
            "a folder",
        ),
        (&["run", ".", "--out", "/dev/null"], "not a folder"),
    ];
    for (args, said) in cases {
        let run = bumpyield(d, args);
        assert_eq!(run.code, 2, "{args:?}: {}", run.stderr);
        assert!(run.stderr.contains(said), "{args:?}: {}", run.stderr);
    }
    let null = Path::new("/dev/null").metadata().expect("/dev/null");
    assert!(std::os::unix::fs::FileTypeExt::is_char_device(
        &null.file_type()
    ));
}

#[test]
fn a_folder_of_other_files_is_never_replaced() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    std::fs::create_dir(d.join("mine")).expect("dir");
    write(&d.join("mine"), "thesis.pdf", "mine");
    let run = bumpyield(d, &["run", ".", "--out", "mine"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("thesis.pdf"), "{}", run.stderr);
    assert_eq!(names(&d.join("mine")), ["thesis.pdf"]);
}

#[test]
fn the_output_folder_is_checked_before_the_simulation() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    busy(d);
    write(d, "a-file", "");
    let started = Instant::now();
    let run = bumpyield(d, &["run", ".", "--out", "a-file/out"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("--out a-file/out"), "{}", run.stderr);
    assert!(
        !run.stderr.contains("site-days"),
        "no simulation ran: {}",
        run.stderr
    );
    assert!(started.elapsed() < Duration::from_secs(20));
}

#[test]
fn a_full_disk_leaves_the_previous_outputs_whole() {
    // A 256 KiB tmpfs in a mount namespace of its own: the small run fits, the campus lot's
    // crossings.csv (about 750 KB) does not.
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    let disk = d.join("disk");
    std::fs::create_dir(&disk).expect("dir");
    let campus = here().join("scenarios/campus-lot");
    let bin = env!("CARGO_BIN_EXE_bumpyield");
    let script = format!(
        "mount -t tmpfs -o size=256k tmpfs disk && \
         {bin} run . --out disk/out --quiet >/dev/null && \
         sha256sum disk/out/* > before.txt && \
         {{ {bin} run {campus} --out disk/out --quiet --balance-tol 0.5 >/dev/null 2>err.txt; echo $? > code.txt; }} && \
         sha256sum disk/out/* > after.txt && ls -A disk > left.txt",
        campus = campus.display()
    );
    // As root a plain mount namespace; otherwise a user namespace maps us to root in it.
    let unshare_args: &[&str] = if is_root() { &["-m"] } else { &["-r", "-m"] };
    let status = Command::new("unshare")
        .args(unshare_args)
        .args(["sh", "-c", &script])
        .current_dir(d)
        .status()
        .expect("unshare runs");
    assert!(status.success(), "the tmpfs script ran");
    let read = |name: &str| std::fs::read_to_string(d.join(name)).expect(name);
    assert_eq!(read("code.txt").trim(), "2", "{}", read("err.txt"));
    assert!(
        read("err.txt").contains("No space left"),
        "{}",
        read("err.txt")
    );
    assert_eq!(
        read("before.txt"),
        read("after.txt"),
        "the previous set is untouched"
    );
    assert_eq!(
        read("left.txt").trim(),
        "out",
        "no staging folder left on the full disk"
    );
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// One bad value of a scenario key: the run is refused (exit 2) naming the key, quickly.
fn refused(text: &str, key: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    write(dir.path(), "scenario.toml", text);
    let started = Instant::now();
    let run = bumpyield(dir.path(), &["run", ".", "--out", "out"]);
    assert_eq!(run.code, 2, "{key}: {}", run.stderr);
    assert!(run.stderr.contains(key), "names {key}: {}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "{key}: answered at once"
    );
}

#[test]
fn every_size_is_bounded() {
    let cases = [
        (
            "vehicles_per_day = 20",
            "vehicles_per_day = 1e20",
            "vehicles_per_day",
        ),
        (
            "vehicles_per_day = 20",
            "vehicles_per_day = 1e30",
            "vehicles_per_day",
        ),
        (
            "vehicles_per_day = 20",
            "hourly = [1e9, 0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]",
            "hourly",
        ),
        (
            "year = 2027",
            "year = 2027\nreplications = 1000000",
            "replications",
        ),
        ("year = 2027", "year = 99999", "calendar.year"),
        (
            "year = 2027",
            "year = 2027\nmonthly_factors = [1e308,1,1,1,1,1,1,1,1,1,1,1]",
            "monthly_factors",
        ),
        ("mix =", "min_headway_s = 1e12\nmix =", "min_headway_s"),
        ("min = \"5mph\"", "min = \"1e-9\"", "speed.min"),
        ("max = \"9mph\"", "max = \"900mph\"", "speed.max"),
    ];
    for (from, to, key) in cases {
        refused(&SMALL.replace(from, to), key);
    }
    let bump = |k: &str| small_with_design(&format!("profile = {{ kind = \"flat_top\", {k} }}"));
    refused(&bump("h = 1.0, l1 = 0.3, l2 = 0.3, l3 = 0.3"), "`h`");
    refused(&bump("h = 0.05, l1 = 1e9, l2 = 0.3, l3 = 0.3"), "`l1`");
}

#[test]
fn command_line_sizes_are_bounded() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    let cases: [(&[&str], &str); 5] = [
        (
            &[
                "sweep",
                "--vehicle",
                "class-d",
                "--speeds",
                "1..2:log18446744073709551615",
            ],
            "points",
        ),
        (
            &[
                "sweep",
                "--vehicle",
                "class-d",
                "--speeds",
                "5mph",
                "--param",
                "r_o=1..2:lin10000",
                "--param",
                "i_g=0..1:lin10000",
            ],
            "--param",
        ),
        (
            &["crossing", "--vehicle", "class-d", "--speed", "1e-9"],
            "--speed",
        ),
        (&["run", ".", "--threads", "0"], "--threads"),
        (&["run", ".", "--threads", "100000"], "--threads"),
    ];
    for (args, said) in cases {
        let started = Instant::now();
        let run = bumpyield(d, args);
        assert_eq!(run.code, 2, "{args:?}: {}", run.stderr);
        assert!(run.stderr.contains(said), "{args:?}: {}", run.stderr);
        assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "{args:?}: answered at once"
        );
    }
}

#[test]
fn nothing_is_accepted_silently() {
    let site_b = "[[site]]\nid = \"a\"\n";
    let cases = [
        (
            SMALL.replace("mix = { class-c = 1.0 }", "mix = { class-c = nan }"),
            "mix.class-c",
        ),
        (
            SMALL.replace(
                "mix = { class-c = 1.0 }",
                "mix = { class-c = 1.5, class-d = -0.5 }",
            ),
            "mix.class-d",
        ),
        (
            SMALL.replace(site_b, &format!("{site_b}{site_b}")),
            "site[1].id",
        ),
        (
            SMALL.replace(
                "id = \"a\"\n",
                "id = \"a\"\nlanes = [{ id = \"x\" }, { id = \"x\" }]\n",
            ),
            "lanes[1].id",
        ),
        (
            format!("{SMALL}[vehicles.all]\nbase = \"class-c\"\n"),
            "vehicles.all",
        ),
    ];
    for (text, key) in cases {
        refused(&text, key);
    }
}

#[test]
fn a_recording_with_an_unknown_column_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(
        d,
        "scenario.toml",
        "[scenario]\nname = \"r\"\n[calendar]\nyear = 2027\n[[site]]\nid = \"gate\"\n\
         [[recorded]]\nfile = \"c.csv\"\nday_type = \"weekday\"\n",
    );
    // A misspelt `mass_kg`: the audit saw it ignored.
    write(
        d,
        "c.csv",
        "time_s,site,lane,vehicle_id,vehicle,speed_mps,mass\n10,gate,1,v,class-d,2.0,1800\n",
    );
    let run = bumpyield(d, &["run", ".", "--out", "out"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains("c.csv, line 1: unknown column `mass`"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_source_with_no_vehicles_is_a_warning_and_strict_fails_on_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(
        d,
        "scenario.toml",
        &SMALL.replace("vehicles_per_day = 20", "vehicles_per_day = 0"),
    );
    let run = run_ok(d, &["run", ".", "--out", "out"]);
    assert!(
        run.stderr
            .contains("warning: site `a` lane `1` has no vehicles on weekday"),
        "{}",
        run.stderr
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("out/summary.json")).expect("summary"),
    )
    .expect("json");
    assert!(summary["warnings"][0]
        .as_str()
        .expect("a warning")
        .contains("no vehicles"));
    let run = bumpyield(d, &["run", ".", "--out", "out", "--strict"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
}

#[test]
fn traffic_for_a_day_type_the_calendar_lacks_is_a_warning() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    // No holidays listed: traffic for holidays is never used.
    write(
        d,
        "scenario.toml",
        &SMALL.replace(
            "day_types = [\"weekday\"]",
            "day_types = [\"weekday\", \"holiday\"]",
        ),
    );
    let run = run_ok(d, &["run", ".", "--out", "out"]);
    assert!(run.stderr.contains("has no holiday"), "{}", run.stderr);
}

#[test]
fn a_design_file_that_is_not_a_design_is_refused_without_echoing_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "secret.txt", "root:hunter2:19000:0:99999:7:::\n");
    write(
        d,
        "scenario.toml",
        &SMALL.replace("[[site]]", "[designs.d]\nfile = \"secret.txt\"\n[[site]]"),
    );
    let run = bumpyield(d, &["run", ".", "--out", "out"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains("not a design TOML file"),
        "{}",
        run.stderr
    );
    assert!(!run.stderr.contains("hunter2"), "{}", run.stderr);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Any number for a volume, a headway or a speed: the run finishes or is refused (exit 0
    /// or 2), promptly, never with a panic.
    #[test]
    fn any_number_is_run_or_refused_never_panics(
        key in prop::sample::select(vec!["vehicles_per_day", "min_headway_s", "mean", "sd"]),
        value in prop::sample::select(vec![-1.0, 0.0, 1e-300, 1e-9, 0.5, 3.0, 400.0, 1e6, 1e20, 1e308, f64::INFINITY, f64::NAN]),
    ) {
        let text = match key {
            "mean" | "sd" => SMALL.replace(
                "speed = { mean = \"7mph\", sd = \"1mph\"",
                &if key == "mean" { format!("speed = {{ mean = {value:?}, sd = \"1mph\"") } else { format!("speed = {{ mean = \"7mph\", sd = {value:?}") },
            ),
            "min_headway_s" => SMALL.replace("mix =", &format!("min_headway_s = {value:?}\nmix =")),
            _ => SMALL.replace("vehicles_per_day = 20", &format!("vehicles_per_day = {value:?}")),
        }
        .replace("NaN", "nan");
        let dir = tempfile::tempdir().expect("temp dir");
        write(dir.path(), "scenario.toml", &text);
        let started = Instant::now();
        let run = bumpyield(dir.path(), &["run", ".", "--out", "out", "--quiet"]);
        prop_assert!(run.code == 0 || run.code == 2, "{key} = {value}: exit {}: {}", run.code, run.stderr);
        prop_assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        prop_assert!(started.elapsed() < Duration::from_secs(60), "{key} = {value}: took too long");
    }
}

#[test]
fn a_vtype_mapping_that_matches_no_vtype_is_refused_before_sumo_runs() {
    // Loading only parses and checks: the misspelt key is found with no SUMO installed.
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let shipped = here().join("scenarios/campus-lot-sumo");
    for entry in std::fs::read_dir(&shipped).expect("shipped scenario") {
        let path = entry.expect("entry").path();
        std::fs::copy(&path, d.join(path.file_name().expect("name"))).expect("copy");
    }
    let text = std::fs::read_to_string(d.join("scenario.toml")).expect("scenario");
    write(
        d,
        "scenario.toml",
        &text.replace(
            "midsize = \"class-d\"",
            "midsize = \"class-d\"\nmidsise = \"class-d\"",
        ),
    );
    let run = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out"])
        .current_dir(d)
        .env_remove("SUMO_HOME")
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("key `sumo.vtypes.\"midsise\"`: no vType `midsise`"),
        "{stderr}"
    );
    assert!(!d.join("out").exists());
}

#[test]
fn a_users_file_beside_an_earlier_set_is_never_deleted() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "prev"]);
    write(&d.join("prev"), "user.txt", "mine\n");
    let run = bumpyield(d, &["run", ".", "--out", "prev"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("user.txt"), "{}", run.stderr);
    assert_eq!(
        std::fs::read_to_string(d.join("prev/user.txt")).expect("kept"),
        "mine\n"
    );
    // A forged marker proves nothing.
    std::fs::create_dir(d.join("forged")).expect("dir");
    write(&d.join("forged"), ".bumpyield-output", "x");
    write(&d.join("forged"), "thesis.docx", "mine");
    let run = bumpyield(d, &["run", ".", "--out", "forged"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(d.join("forged/thesis.docx").is_file());
}

#[test]
fn a_strict_run_with_warnings_leaves_the_previous_outputs_whole() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out"]);
    let before = snapshot(&d.join("out"));
    write(
        d,
        "scenario.toml",
        &SMALL.replace("vehicles_per_day = 20", "vehicles_per_day = 0"),
    );
    let run = bumpyield(d, &["run", ".", "--out", "out", "--strict"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert_eq!(
        snapshot(&d.join("out")),
        before,
        "the previous set is untouched"
    );
    let errors = std::fs::read_to_string(d.join("out.partial/errors.txt")).expect("errors.txt");
    assert!(errors.contains("no vehicles"), "{errors}");
}

#[test]
fn a_pipe_or_a_device_as_input_is_refused_at_once() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let fifo = d.join("fifo.toml");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo")
        .success());
    for input in [fifo.to_string_lossy().into_owned(), "/dev/zero".to_string()] {
        let started = Instant::now();
        let run = bumpyield(d, &["run", &input, "--out", "out"]);
        assert_eq!(run.code, 2, "{input}: {}", run.stderr);
        assert!(run.stderr.contains("not a regular file"), "{}", run.stderr);
        assert!(started.elapsed() < Duration::from_secs(20));
    }
    let run = bumpyield(
        d,
        &["crossing", "--vehicle", "/dev/zero", "--speed", "5mph"],
    );
    assert_eq!(run.code, 2, "{}", run.stderr);
}

#[test]
fn a_closed_or_full_standard_output_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full")
    };
    let out = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args([
            "crossing",
            "--vehicle",
            "class-c",
            "--speed",
            "5mph",
            "--json",
        ])
        .current_dir(d)
        .stdout(full())
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("cannot write to standard output"),
        "{stderr}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out"])
        .current_dir(d)
        .stderr(full())
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "a full standard error loses its lines only"
    );
}

#[test]
fn a_seed_sumo_cannot_take_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let folder = here().join("scenarios/campus-lot-sumo");
    for seed in ["18446744073709551615", "3000000000"] {
        let out = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
            .args(["run", &folder.to_string_lossy(), "--seed", seed, "--out"])
            .arg(dir.path().join("out"))
            .env_remove("SUMO_HOME")
            .output()
            .expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains("32-bit seeds"), "{stderr}");
    }
}

#[test]
fn compare_fails_a_check_with_1_and_never_writes_through_a_symlink() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", &loose());
    let args = [
        "compare",
        ".",
        "--by",
        "site",
        "--out",
        "c",
        "--balance-tol",
        "1e-9",
    ];
    let run = bumpyield(d, &args);
    assert_eq!(run.code, 1, "{}", run.stderr);
    write(d, "scenario.toml", SMALL);
    std::fs::create_dir(d.join("elsewhere")).expect("dir");
    std::os::unix::fs::symlink(d.join("elsewhere"), d.join("cl")).expect("symlink");
    let run = bumpyield(d, &["compare", ".", "--by", "site", "--out", "cl"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("symbolic link"), "{}", run.stderr);
    assert_eq!(names(&d.join("elsewhere")).len(), 0);
}

#[test]
fn a_vehicle_creeping_over_the_bump_is_counted_as_stopped_not_simulated() {
    // A queue: 0.3 m/s at the bump. Below 0.5 m/s the constant-speed crossing is no model of
    // it (and heavy vehicles' clutches chatter there): counted, said, not simulated.
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(
        d,
        "scenario.toml",
        "[scenario]\nname = \"r\"\n[calendar]\nyear = 2027\n[[site]]\nid = \"gate\"\n\
         [[recorded]]\nfile = \"c.csv\"\nday_type = \"weekday\"\n",
    );
    write(
        d,
        "c.csv",
        "time_s,site,lane,vehicle_id,vehicle,speed_mps\n10,gate,1,queued,bus,0.3\n100,gate,1,moving,class-c,2.5\n",
    );
    let run = run_ok(d, &["run", ".", "--out", "out"]);
    assert!(
        run.stderr
            .contains("1 crossing slower than 0.5 m/s counted as stopped"),
        "{}",
        run.stderr
    );
    let crossings =
        common::records(&std::fs::read_to_string(d.join("out/crossings.csv")).expect("csv"));
    let queued = crossings
        .iter()
        .find(|c| c["vehicle_id"] == "queued")
        .expect("counted");
    assert_eq!(queued["energy_load_j"], "0");
    let moving = crossings
        .iter()
        .find(|c| c["vehicle_id"] == "moving")
        .expect("simulated");
    assert!(moving["energy_load_j"].parse::<f64>().expect("number") > 100.0);
}

#[test]
fn outputs_are_created_with_the_umask() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    let status = Command::new("sh")
        .args(["-c", "umask 077 && exec \"$0\" run . --out out --quiet"])
        .arg(env!("CARGO_BIN_EXE_bumpyield"))
        .current_dir(d)
        .status()
        .expect("sh");
    assert!(status.success());
    let mode = |p: &Path| std::fs::metadata(p).expect("meta").permissions().mode() & 0o777;
    assert_eq!(mode(&d.join("out")), 0o700, "the folder");
    assert_eq!(mode(&d.join("out/summary.json")), 0o600, "a file");
}

/// The audit's year: 100 sites of 10 000 vehicles a day, 10 replications (minutes of work).
fn hundred_busy_sites() -> String {
    let mut text =
        String::from("[scenario]\nname = \"big\"\n[calendar]\nyear = 2027\nreplications = 10\n");
    for i in 0..100 {
        text.push_str(&format!(
            "[[site]]\nid = \"s{i}\"\n[[traffic]]\nsite = \"s{i}\"\nday_types = [\"weekday\"]\nvehicles_per_day = 10000\nmix = {{ class-c = 0.7, class-e = 0.3 }}\nspeed = {{ mean = \"7mph\", sd = \"1mph\", min = \"5mph\", max = \"9mph\" }}\n"
        ));
    }
    text
}

#[test]
fn every_stage_stops_by_itself_soon_after_an_interrupt() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    write(d, "scenario.toml", SMALL);
    run_ok(d, &["run", ".", "--out", "out"]);
    let before = snapshot(&d.join("out"));
    write(d, "scenario.toml", &hundred_busy_sites());
    for wait_ms in [300, 2000, 5000] {
        let child = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
            .args(["run", ".", "--out", "out", "--threads", "2"])
            .current_dir(d)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starts");
        std::thread::sleep(Duration::from_millis(wait_ms));
        let signalled = Instant::now();
        let status = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
        let out = child.wait_with_output().expect("waits");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{stderr}");
        // It stopped by itself: the one-second grace did not have to end it.
        assert!(
            !stderr.contains("not stopped"),
            "after {wait_ms} ms: {stderr}"
        );
        assert!(
            signalled.elapsed() < Duration::from_secs(5),
            "after {wait_ms} ms: stopped in {:?}",
            signalled.elapsed()
        );
        assert_eq!(
            snapshot(&d.join("out")),
            before,
            "the previous set is untouched"
        );
    }
}

/// The shipped campus-lot-sumo scenario (no bumps, so no netconvert) copied into `dir`, one
/// replication, with `extra` added to its `[sumo]` table, and a stand-in SUMO_HOME whose `sumo`
/// answers `--version` and otherwise writes its PID into `dir/pids` and sleeps: a SUMO that
/// hangs. Returns that SUMO_HOME.
fn campus_with_hung_sumo(dir: &Path, extra: &str) -> PathBuf {
    let shipped = here().join("scenarios/campus-lot-sumo");
    for entry in std::fs::read_dir(&shipped).expect("scenario") {
        let path = entry.expect("entry").path();
        std::fs::copy(&path, dir.join(path.file_name().expect("name"))).expect("copy");
    }
    let toml = std::fs::read_to_string(dir.join("scenario.toml")).expect("toml");
    let toml = toml
        .replace("replications = 2", "replications = 1")
        .replace("[sumo]\n", &format!("[sumo]\n{extra}\n"));
    write(dir, "scenario.toml", &toml);
    let home = dir.join("sumo-home");
    std::fs::create_dir_all(home.join("bin")).expect("bin");
    let sumo = write(
        &home.join("bin"),
        "sumo",
        &format!(
            "#!/bin/sh\ncase \"$1\" in --version) echo 'Eclipse SUMO sumo Version 1.28.0'; exit 0;; esac\n\
             echo $$ >> '{}'\nexec sleep 600\n",
            dir.join("pids").display()
        ),
    );
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&sumo, std::fs::Permissions::from_mode(0o755)).expect("chmod");
    home
}

/// `run` in `dir` with SUMO_HOME at `home`, which must fail its check (exit 1): its standard error.
fn failed_run_with_sumo_home(dir: &Path, home: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out", "--threads", "2"])
        .current_dir(dir)
        .env("SUMO_HOME", home)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    stderr
}

/// The PIDs the stand-in SUMOs wrote.
fn sumo_pids(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("pids")).unwrap_or_default();
    text.lines().map(String::from).collect()
}

/// Whether a process still runs (a zombie nobody reaps does not).
fn still_runs(pid: &str) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        stat.rsplit(')')
            .next()
            .is_some_and(|s| !s.trim_start().starts_with('Z'))
    })
}

#[test]
fn a_hung_sumo_is_ended_after_hung_after_s_with_a_message() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let home = campus_with_hung_sumo(d, "hung_after_s = 2");
    let started = Instant::now();
    let stderr = failed_run_with_sumo_home(d, &home);
    assert!(
        stderr.contains("SUMO did nothing for 2 s (it used no CPU time"),
        "{stderr}"
    );
    // Four day types, a hung SUMO each, two at a time: far less than SUMO's 600 s of sleep.
    assert!(started.elapsed() < Duration::from_secs(120), "{stderr}");
    let pids = sumo_pids(d);
    assert_eq!(pids.len(), 4, "every day type's SUMO started");
    assert!(!pids.iter().any(|p| still_runs(p)), "every SUMO was ended");
}

#[test]
fn a_killed_run_takes_its_sumo_with_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let home = campus_with_hung_sumo(d, "");
    let mut child = Command::new(env!("CARGO_BIN_EXE_bumpyield"))
        .args(["run", ".", "--out", "out", "--threads", "2"])
        .current_dir(d)
        .env("SUMO_HOME", &home)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starts");
    let started = Instant::now();
    while sumo_pids(d).len() < 2 && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let pids = sumo_pids(d);
    assert_eq!(pids.len(), 2, "two SUMOs run, one per thread");
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    let killed = Instant::now();
    while pids.iter().any(|p| still_runs(p)) && killed.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        !pids.iter().any(|p| still_runs(p)),
        "no SUMO outlives a SIGKILLed bumpyield"
    );
}

#[test]
fn joining_a_sumo_that_is_not_there_says_what_it_waits_for_and_gives_up() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    // A port nobody listens on: bound, then closed.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port")
        .port();
    let home = campus_with_hung_sumo(
        d,
        &format!("hung_after_s = 1\njoin = {{ address = \"127.0.0.1:{port}\", order = 2, day_type = \"weekday\", wait_s = 2 }}"),
    );
    let stderr = failed_run_with_sumo_home(d, &home);
    assert!(
        stderr.contains(&format!("joining the SUMO at 127.0.0.1:{port} for the weekday traffic as TraCI client 2: waiting up to 2 s")),
        "{stderr}"
    );
    let errors = std::fs::read_to_string(d.join("out.partial/errors.txt")).expect("errors.txt");
    assert!(
        errors.contains(&format!("no answer from the TraCI server at 127.0.0.1:{port} within 2 s (waiting for it to accept the connection; the last attempt: Connection refused")),
        "{errors}"
    );
}

#[test]
fn a_hung_sumo_under_traci_is_ended_after_hung_after_s_too() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let home = campus_with_hung_sumo(d, "hung_after_s = 2");
    let toml = std::fs::read_to_string(d.join("scenario.toml")).expect("toml");
    write(
        d,
        "scenario.toml",
        &toml.replace("source = \"sumo-output\"", "source = \"traci\""),
    );
    let stderr = failed_run_with_sumo_home(d, &home);
    assert!(stderr.contains("SUMO did nothing for 2 s"), "{stderr}");
    assert!(!sumo_pids(d).iter().any(|p| still_runs(p)));
}
