//! `bumpyield run --shard K/N` and `bumpyield merge`: shards merged are the unsharded run,
//! byte for byte; missing, failed and foreign shards are named.

mod common;

use common::{bumpyield, here, need_sumo};
use std::path::Path;

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// summary.json without `timing`, as text: the only key that differs between identical runs.
fn without_timing(summary: &str) -> String {
    let mut v: serde_json::Value = serde_json::from_str(summary).expect("summary.json");
    v.as_object_mut().expect("object").remove("timing");
    serde_json::to_string_pretty(&v).expect("json")
}

fn run(args: &[&str]) {
    let run = bumpyield(here(), args);
    assert_eq!(run.code, 0, "{args:?}: {}", run.stderr);
}

fn shard(scenario: &str, k: usize, n: usize, out: &Path) -> common::Run {
    bumpyield(
        here(),
        &[
            "run",
            scenario,
            "--shard",
            &format!("{k}/{n}"),
            "--out",
            &out.to_string_lossy(),
            "--quiet",
        ],
    )
}

/// Asserts that `merged` holds the output set of `whole`, byte for byte (timing aside).
fn assert_same_set(whole: &Path, merged: &Path, what: &str) {
    for name in ["crossings.csv", "site_days.csv", "sites_yearly.csv"] {
        assert!(
            read(whole, name) == read(merged, name),
            "{what}: {name} differs from the unsharded run's"
        );
    }
    assert_eq!(
        without_timing(&read(whole, "summary.json")),
        without_timing(&read(merged, "summary.json")),
        "{what}: summary.json"
    );
}

/// Every shard count of the issue, and more shards than units, merged equal to `run`.
fn shards_merge_to_the_run(name: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = format!("scenarios/{name}");
    let whole = dir.path().join("whole");
    run(&[
        "run",
        &scenario,
        "--out",
        &whole.to_string_lossy(),
        "--quiet",
    ]);
    for n in [1, 2, 3, 7] {
        let out = dir.path().join(format!("n{n}"));
        for k in 0..n {
            let ran = shard(&scenario, k, n, &out);
            assert_eq!(ran.code, 0, "shard {k}/{n}: {}", ran.stderr);
        }
        run(&["merge", &out.to_string_lossy()]);
        assert_same_set(&whole, &out, &format!("{name} in {n} shards"));
        let timing: serde_json::Value =
            serde_json::from_str(&read(&out, "summary.json")).expect("summary");
        assert_eq!(
            timing["timing"]["shards"].as_array().map(Vec::len),
            Some(n),
            "the merged timing lists every shard's"
        );
    }
}

#[test]
fn campus_lot_in_shards_merges_to_the_unsharded_run() {
    shards_merge_to_the_run("campus-lot");
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn campus_lot_sumo_in_shards_merges_to_the_unsharded_run() {
    need_sumo();
    shards_merge_to_the_run("campus-lot-sumo");
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn street_grid_in_shards_merges_to_the_unsharded_run() {
    need_sumo();
    shards_merge_to_the_run("street-grid");
}

#[test]
fn a_missing_shard_is_named_and_only_it_is_run_again() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    for k in 0..3 {
        assert_eq!(shard("scenarios/campus-lot", k, 3, &out).code, 0);
    }
    run(&["merge", &out.to_string_lossy()]);
    let first = read(&out, "crossings.csv");
    std::fs::remove_dir_all(out.join("shards/1-of-3")).expect("remove shard 1");
    let merge = bumpyield(here(), &["merge", &out.to_string_lossy()]);
    assert_eq!(merge.code, 1, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("missing shard 1 of 3"),
        "{}",
        merge.stderr
    );
    // The merged set from before is left as it was.
    assert!(read(&out, "crossings.csv") == first);
    assert_eq!(shard("scenarios/campus-lot", 1, 3, &out).code, 0);
    run(&["merge", &out.to_string_lossy()]);
    // Idempotent: merged again, the same set, shards kept.
    run(&["merge", &out.to_string_lossy()]);
    assert!(read(&out, "crossings.csv") == first);
    assert!(out.join("shards/2-of-3/manifest.json").is_file());
    // A shard that failed, and one whose folder has no manifest (it did not finish), are named.
    let manifest = out.join("shards/0-of-3/manifest.json");
    let text = read(&out.join("shards/0-of-3"), "manifest.json");
    std::fs::write(
        &manifest,
        text.replace(
            "\"status\": \"complete\",\n  \"errors\"",
            "\"status\": \"failed\",\n  \"errors\"",
        ),
    )
    .expect("manifest");
    std::fs::remove_file(out.join("shards/2-of-3/manifest.json")).expect("remove");
    let merge = bumpyield(here(), &["merge", &out.to_string_lossy()]);
    assert_eq!(merge.code, 1, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("failed shards 0, 2 of 3"),
        "{}",
        merge.stderr
    );
}

#[test]
fn the_slurm_scripts_run_the_shards_and_the_merge() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let slurm = |extra: &[&str]| {
        let out = out.to_string_lossy();
        let mut args = vec![
            "slurm",
            "scenarios/campus-lot",
            "--tasks",
            "3",
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        bumpyield(here(), &args)
    };
    let bad = slurm(&["--partition", "a\n#SBATCH --x"]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);
    let written = slurm(&[
        "--partition",
        "batch",
        "--time",
        "01:00:00",
        "--cpus-per-task",
        "2",
        "--mem",
        "1G",
        "--sbatch-arg=--account=roads",
    ]);
    assert_eq!(written.code, 0, "{}", written.stderr);
    let run_script = read(&out, "run.sbatch");
    for line in [
        "#SBATCH --array=0-2\n",
        "_%A_%a.out\n",
        "#SBATCH --partition=batch\n",
        "#SBATCH --time=01:00:00\n",
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --mem=1G\n",
        "#SBATCH --account=roads\n",
        "--shard auto --shards 3",
        "SLURM_CPUS_PER_TASK",
        env!("CARGO_BIN_EXE_bumpyield"),
    ] {
        assert!(run_script.contains(line), "`{line}` in:\n{run_script}");
    }
    // The scripts as a Slurm task runs them: each shard, then the merge.
    for k in 0..3 {
        let task = std::process::Command::new("bash")
            .arg(out.join("run.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .current_dir(dir.path())
            .output()
            .expect("bash");
        assert!(
            task.status.success(),
            "{}",
            String::from_utf8_lossy(&task.stderr)
        );
    }
    let merge = std::process::Command::new("bash")
        .arg(out.join("merge.sbatch"))
        .current_dir(dir.path())
        .output()
        .expect("bash");
    assert!(
        merge.status.success(),
        "{}",
        String::from_utf8_lossy(&merge.stderr)
    );
    // The scripts name the scenario by its absolute path, and summary.json's `file` says so.
    let whole = dir.path().join("whole");
    let scenario = here().join("scenarios/campus-lot");
    run(&[
        "run",
        &scenario.to_string_lossy(),
        "--out",
        &whole.to_string_lossy(),
        "--quiet",
    ]);
    assert_same_set(&whole, &out, "campus-lot from the Slurm scripts");
    assert!(
        out.join("run.sbatch").is_file(),
        "the scripts stay beside the merged set"
    );
}

#[test]
fn shards_of_two_scenarios_are_refused_by_name() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let other = dir.path().join("other");
    std::fs::create_dir(&other).expect("folder");
    let text = read(&here().join("scenarios/campus-lot"), "scenario.toml");
    std::fs::write(other.join("scenario.toml"), format!("{text}\n# another\n")).expect("copy");
    for f in std::fs::read_dir(here().join("scenarios/campus-lot")).expect("list") {
        let f = f.expect("entry").path();
        if f.file_name().is_some_and(|n| n != "scenario.toml") && f.is_file() {
            let name = f.file_name().expect("name");
            std::fs::copy(&f, other.join(name)).expect("copy");
        }
    }
    assert_eq!(shard("scenarios/campus-lot", 0, 2, &out).code, 0);
    assert_eq!(shard(&other.to_string_lossy(), 1, 2, &out).code, 0);
    let merge = bumpyield(here(), &["merge", &out.to_string_lossy()]);
    assert_eq!(merge.code, 2, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("shards of another run") && merge.stderr.contains("shards/1-of-2"),
        "{}",
        merge.stderr
    );
    assert!(!out.join("summary.json").exists());
}

#[test]
fn a_shard_is_k_of_n_or_the_schedulers() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let bad = shard("scenarios/campus-lot", 3, 3, &out);
    assert_eq!(bad.code, 2);
    assert!(
        bad.stderr.contains("K = 3 is not below N = 3"),
        "{}",
        bad.stderr
    );
    let auto = |vars: &[(&str, &str)], extra: &[&str]| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_bumpyield"));
        cmd.args([
            "run",
            "scenarios/campus-lot",
            "--shard",
            "auto",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .args(extra)
        .current_dir(here())
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .env_remove("JOB_COMPLETION_INDEX");
        for (k, v) in vars {
            cmd.env(k, v);
        }
        cmd.output().expect("runs").status.code()
    };
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
    ];
    assert_eq!(auto(&slurm, &[]), Some(0));
    assert!(out.join("shards/1-of-2/manifest.json").is_file());
    assert_eq!(auto(&[("JOB_COMPLETION_INDEX", "0")], &[]), Some(2));
    assert_eq!(
        auto(&[("JOB_COMPLETION_INDEX", "0")], &["--shards", "2"]),
        Some(0)
    );
    run(&["merge", &out.to_string_lossy()]);
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn a_scan_in_shards_merges_to_the_unsharded_scan_with_its_crossing_tables() {
    need_sumo();
    let dir = tempfile::tempdir().expect("temp dir");
    let scan = |out: &Path, extra: &[&str]| {
        let out = out.to_string_lossy();
        let mut args = vec!["scan", "scenarios/street-grid", "--out", &out, "--quiet"];
        args.extend_from_slice(&["--crossings", "csv"]);
        args.extend_from_slice(extra);
        let ran = bumpyield(here(), &args);
        assert_eq!(ran.code, 0, "{args:?}: {}", ran.stderr);
    };
    // Each SUMO run decides the tables of its own site-days, in whichever shard it runs.
    let whole = dir.path().join("whole");
    scan(&whole, &[]);
    let summary: serde_json::Value =
        serde_json::from_str(&read(&whole, "summary.json")).expect("summary.json");
    let tables = &summary["crossing_tables"];
    assert!(
        tables["panels"].as_u64() > Some(0) && tables["crossings_from_table"].as_u64() > Some(0),
        "the scan serves crossings from tables: {tables}"
    );
    let out = dir.path().join("sharded");
    for k in 0..3 {
        scan(&out, &["--shard", &format!("{k}/3")]);
    }
    run(&["merge", &out.to_string_lossy()]);
    for name in ["crossings.csv", "scan.csv", "scan.geojson"] {
        assert!(
            read(&whole, name) == read(&out, name),
            "{name} differs from the unsharded scan's"
        );
    }
    assert_eq!(
        without_timing(&read(&whole, "summary.json")),
        without_timing(&read(&out, "summary.json"))
    );
}

/// Shards of campus-lot in 2, and `merge`'s verdict on them after `damage` changed shard 1.
fn merge_after(damage: impl FnOnce(&Path)) -> (common::Run, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    for k in 0..2 {
        assert_eq!(shard("scenarios/campus-lot", k, 2, &out).code, 0);
    }
    damage(&out.join("shards/1-of-2"));
    let merge = bumpyield(here(), &["merge", &out.to_string_lossy()]);
    assert!(
        !out.join("summary.json").exists(),
        "nothing merged from a damaged shard"
    );
    (merge, dir)
}

/// Writes `bytes` as shard's units.bin and records their size and SHA-256 in its manifest, as
/// a forger would.
fn forge_units(shard: &Path, bytes: &[u8]) {
    use sha2::Digest;
    std::fs::write(shard.join("units.bin"), bytes).expect("units.bin");
    let mut manifest: serde_json::Value =
        serde_json::from_str(&read(shard, "manifest.json")).expect("manifest");
    manifest["units_file"] = serde_json::json!({
        "bytes": bytes.len(),
        "sha256": format!("{:x}", sha2::Sha256::digest(bytes)),
    });
    std::fs::write(
        shard.join("manifest.json"),
        serde_json::to_vec_pretty(&manifest).expect("json"),
    )
    .expect("manifest");
}

#[test]
fn merge_refuses_a_units_file_damaged_since_its_shard_wrote_it() {
    // One flipped bit: the SHA-256 the manifest recorded no longer matches.
    let (merge, _dir) = merge_after(|shard| {
        let path = shard.join("units.bin");
        let mut bytes = std::fs::read(&path).expect("units.bin");
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0x10;
        std::fs::write(&path, bytes).expect("write");
    });
    assert_eq!(merge.code, 2, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("1-of-2/units.bin") && merge.stderr.contains("run the shard again"),
        "{}",
        merge.stderr
    );
    // Bytes added after the last site-day.
    let (merge, _dir) = merge_after(|shard| {
        let mut bytes = std::fs::read(shard.join("units.bin")).expect("units.bin");
        bytes.push(0);
        std::fs::write(shard.join("units.bin"), bytes).expect("write");
    });
    assert_eq!(merge.code, 2, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("bytes after its last site-day"),
        "{}",
        merge.stderr
    );
}

#[test]
fn merge_refuses_forged_rows_even_with_their_hash_recomputed() {
    // The first row's time (after the magic line, the unit's index and row count) as NaN.
    let (merge, _dir) = merge_after(|shard| {
        let mut bytes = std::fs::read(shard.join("units.bin")).expect("units.bin");
        bytes[32..40].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
        forge_units(shard, &bytes);
    });
    assert_eq!(merge.code, 2, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("row 1: a figure that is not finite"),
        "{}",
        merge.stderr
    );
    // A vehicle class the scenario does not have.
    let (merge, _dir) = merge_after(|shard| {
        let bytes = std::fs::read(shard.join("units.bin")).expect("units.bin");
        let at = bytes
            .windows(7)
            .position(|w| w == b"class-c")
            .expect("a class-c row");
        let mut forged = bytes.clone();
        forged[at + 6] = b'q';
        forge_units(shard, &forged);
    });
    assert_eq!(merge.code, 2, "{}", merge.stderr);
    assert!(
        merge
            .stderr
            .contains("vehicle `class-q`, which the scenario does not have"),
        "{}",
        merge.stderr
    );
    // A speed no vehicle crosses a harvester at (the row's speed follows its vehicle).
    let (merge, _dir) = merge_after(|shard| {
        let mut bytes = std::fs::read(shard.join("units.bin")).expect("units.bin");
        let at = bytes
            .windows(7)
            .position(|w| w == b"class-c")
            .expect("a class-c row")
            + 7;
        bytes[at..at + 8].copy_from_slice(&1e39f64.to_le_bytes());
        forge_units(shard, &bytes);
    });
    assert_eq!(merge.code, 2, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("a simulated crossing at 1e39 m/s"),
        "{}",
        merge.stderr
    );
}

#[test]
fn a_shard_writes_no_crossings_file_that_merge_would_not_read() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    assert_eq!(shard("scenarios/campus-lot", 0, 1, &out).code, 0);
    let mut names: Vec<String> = std::fs::read_dir(out.join("shards/0-of-1"))
        .expect("shard folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, [".bumpyield-output", "manifest.json", "units.bin"]);
}
