//! `bumpyield slurm --submit` on a real single-node Slurm (Debian's slurm-wlm, `cargo xtask
//! test` installs it): slurmctld and slurmd run as root in a private network namespace
//! (`unshare --net`), with `auth/none` (a test-only setting), and are stopped by PID. And the
//! paths in the scripts and in the command lines bumpyield prints to paste: a line break is
//! refused, anything else comes back from bash word for word.

mod common;

use common::{bumpyield, here, pasubio_copy};
use std::path::{Path, PathBuf};
use std::process::Command;

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn without_timing(summary: &str) -> String {
    let mut v: serde_json::Value = serde_json::from_str(summary).expect("summary.json");
    v.as_object_mut().expect("object").remove("timing");
    serde_json::to_string_pretty(&v).expect("json")
}

/// A single-node cluster's configuration, its folders in `dir`.
fn slurm_conf(dir: &Path) -> String {
    let d = dir.display();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!(
        "ClusterName=ci\nSlurmctldHost=localhost\nCommunicationParameters=NoInAddrAny\n\
         AuthType=auth/none\nCredType=cred/none\nSlurmUser=root\nSlurmdUser=root\n\
         StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
         SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
         SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\n\
         SelectTypeParameters=CR_Core\nSchedulerType=sched/backfill\n\
         AccountingStorageType=accounting_storage/none\nJobAcctGatherType=jobacct_gather/none\n\
         JobCompType=jobcomp/none\nMpiDefault=none\nReturnToService=2\n\
         NodeName=localhost CPUs={cpus} State=UNKNOWN\n\
         PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n"
    )
}

/// The whole session inside the namespace: daemons up, the good run and its merge waited for,
/// the run with a failing task waited for, daemons stopped. Prints `KEY=value` lines.
const SESSION: &str = r#"
set -u
ip link set lo up
# Without a second loopback address glibc counts IPv4 as unconfigured (SLURM-NOTES.md).
ip addr add 127.0.0.2/8 dev lo
slurmctld -D -f "$SLURM_CONF" > "$T/ctld.out" 2>&1 & CTLD=$!
sleep 2
slurmd -D -N localhost -f "$SLURM_CONF" > "$T/slurmd.out" 2>&1 & SLURMD=$!
for i in $(seq 1 40); do timeout 5 sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 0.5; done
echo "NODE=$(timeout 5 sinfo -h -o %T)"
# Waits (at most 10 minutes) until no job of $1 is pending or running.
wait_jobs() {
  for i in $(seq 1 1200); do
    timeout 5 squeue -h -j "$1" -o %T 2>/dev/null | grep -qE 'PENDING|RUNNING|CONFIGURING|COMPLETING' || return 0
    sleep 0.5
  done
  echo "TIMEOUT=$1"
}
"$BUMPYIELD" slurm "$SCENARIO" --tasks 3 --out "$T/good" --submit > "$T/good.submit" 2>&1
echo "GOOD_SUBMIT=$?"
read -r ARRAY MERGE < <(sed -n 's/^array job \([0-9]*\) .*merge job \([0-9]*\) .*/\1 \2/p' "$T/good.submit")
wait_jobs "$ARRAY"
wait_jobs "$MERGE"
echo "GOOD_MERGE=$(timeout 5 scontrol show job -o "$MERGE")"
mkdir -p "$T/bad/shards"
# Shard 1's folder is a file: its task fails (exit 2) and the merge must never run.
echo "not a folder" > "$T/bad/shards/1-of-3"
"$BUMPYIELD" slurm "$SCENARIO" --tasks 3 --out "$T/bad" --submit > "$T/bad.submit" 2>&1
echo "BAD_SUBMIT=$?"
read -r ARRAY MERGE < <(sed -n 's/^array job \([0-9]*\) .*merge job \([0-9]*\) .*/\1 \2/p' "$T/bad.submit")
wait_jobs "$ARRAY"
sleep 2
echo "BAD_MERGE=$(timeout 5 squeue -h -j "$MERGE" -o '%T %r')"
timeout 5 scancel "$MERGE"
kill "$SLURMD"; sleep 1; kill "$CTLD"; wait "$SLURMD" "$CTLD" 2>/dev/null
echo "STOPPED=1"
"#;

#[test]
#[ignore = "needs root and Slurm (cargo xtask test)"]
fn a_scenario_on_slurm_comes_back_byte_for_byte() {
    let root = std::process::Command::new("id")
        .arg("-u")
        .output()
        .expect("id");
    assert_eq!(
        String::from_utf8_lossy(&root.stdout).trim(),
        "0",
        "this test runs Slurm's daemons: it needs root (cargo xtask test as root)"
    );
    assert!(
        Path::new("/usr/sbin/slurmctld").is_file(),
        "this test needs Slurm: apt-get install slurmctld slurmd slurm-client (cargo xtask test does)"
    );
    let dir = tempfile::tempdir().expect("temp dir");
    let t = dir.path();
    for sub in ["state", "spool"] {
        std::fs::create_dir(t.join(sub)).expect("folder");
    }
    std::fs::write(t.join("slurm.conf"), slurm_conf(t)).expect("slurm.conf");
    std::fs::write(t.join("session.sh"), SESSION).expect("session");
    let scenario = here().join("scenarios/street-grid");
    let session = std::process::Command::new("unshare")
        .args(["--net", "bash"])
        .arg(t.join("session.sh"))
        .env("T", t)
        .env("SLURM_CONF", t.join("slurm.conf"))
        .env("BUMPYIELD", env!("CARGO_BIN_EXE_bumpyield"))
        .env("SCENARIO", &scenario)
        .output()
        .expect("unshare runs");
    let said = String::from_utf8_lossy(&session.stdout).into_owned();
    let logs = || {
        let log = |name: &str| std::fs::read_to_string(t.join(name)).unwrap_or_default();
        format!(
            "{said}\n{}\nslurmctld: {}\n",
            String::from_utf8_lossy(&session.stderr),
            log("slurmctld.log")
        )
    };
    let value = |key: &str| {
        said.lines()
            .find_map(|l| l.strip_prefix(&format!("{key}=")))
            .unwrap_or_default()
            .to_string()
    };
    assert_eq!(value("STOPPED"), "1", "{}", logs());
    assert!(value("NODE").contains("idle"), "{}", logs());
    assert!(value("TIMEOUT").is_empty(), "{}", logs());
    assert_eq!(value("GOOD_SUBMIT"), "0", "{}", read(t, "good.submit"));
    assert!(
        value("GOOD_MERGE").contains("COMPLETED") && value("GOOD_MERGE").contains("ExitCode=0:0"),
        "{}",
        logs()
    );
    // The merged set equals a local run, byte for byte.
    let local = t.join("local");
    let run = bumpyield(
        here(),
        &[
            "run",
            &scenario.to_string_lossy(),
            "--out",
            &local.to_string_lossy(),
            "--quiet",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let good = t.join("good");
    for name in ["crossings.csv", "site_days.csv", "sites_yearly.csv"] {
        assert!(
            read(&local, name) == read(&good, name),
            "{name} from Slurm differs from the local run's"
        );
    }
    assert_eq!(
        without_timing(&read(&local, "summary.json")),
        without_timing(&read(&good, "summary.json"))
    );
    assert!(good.join("run.sbatch").is_file() && good.join("shards/2-of-3").is_dir());
    // The failed task held the merge back (afterok), and merge names the missing shard.
    assert_eq!(value("BAD_SUBMIT"), "0", "{}", read(t, "bad.submit"));
    assert!(
        value("BAD_MERGE").contains("PENDING") && value("BAD_MERGE").contains("Dependency"),
        "{}",
        logs()
    );
    let bad = t.join("bad");
    assert!(!bad.join("summary.json").exists());
    let merge = bumpyield(here(), &["merge", &bad.to_string_lossy()]);
    assert_eq!(merge.code, 1, "{}", merge.stderr);
    assert!(
        merge.stderr.contains("missing shard 1 of 3"),
        "{}",
        merge.stderr
    );
}

/// A folder name bash would act on unquoted: a quote, spaces, `$(…)` and backquotes (each
/// would make a file `INJECTED` in the folder bash runs in).
const ODD: &str = "it's a \"site\" $(touch INJECTED) `touch INJECTED`";

/// campus-lot's scenario.toml in `dir/name`.
fn campus_lot_in(dir: &Path, name: &str) -> PathBuf {
    let folder = dir.join(name);
    std::fs::create_dir_all(&folder).expect("folder");
    let shipped = here().join("scenarios/campus-lot/scenario.toml");
    std::fs::copy(shipped, folder.join("scenario.toml")).expect("copy");
    folder.join("scenario.toml")
}

fn text(path: &Path) -> String {
    path.to_str().expect("UTF-8").to_string()
}

/// The words bash makes of `line` (run in `dir`), which shlex must make of it too.
fn words(dir: &Path, line: &str) -> Vec<String> {
    let out = Command::new("bash")
        .args(["-c", &format!("printf '%s\\0' {line}")])
        .current_dir(dir)
        .output()
        .expect("bash");
    assert!(out.status.success(), "bash cannot read `{line}`");
    let mut words: Vec<String> = String::from_utf8(out.stdout)
        .expect("UTF-8")
        .split('\0')
        .map(String::from)
        .collect();
    words.pop();
    assert_eq!(shlex::split(line), Some(words.clone()), "shlex on `{line}`");
    words
}

/// What follows `prefix` on the line of `text` that holds it.
fn after<'a>(text: &'a str, prefix: &str) -> &'a str {
    text.lines()
        .find_map(|l| l.split_once(prefix).map(|(_, rest)| rest))
        .unwrap_or_else(|| panic!("no `{prefix}` in:\n{text}"))
}

#[test]
fn a_line_break_in_a_path_never_reaches_a_script() {
    let dir = tempfile::tempdir().expect("temp dir");
    let t = dir.path();
    let out = t.join("out");
    let slurm = |scenario: &Path, out: &Path, env: &[(&str, &str)]| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_bumpyield"));
        cmd.args([
            "slurm",
            &text(scenario),
            "--tasks",
            "2",
            "--out",
            &text(out),
        ])
        .current_dir(t)
        .envs(env.iter().copied());
        let r = cmd.output().expect("runs");
        (
            r.status.code(),
            String::from_utf8_lossy(&r.stderr).into_owned(),
        )
    };
    // The audit's: the line after the break ran in every task, and Slurm read no #SBATCH after.
    let broken = campus_lot_in(t, "site\n#SBATCH --wrap=id\ntouch INJECTED #");
    let (code, stderr) = slurm(&broken, &out, &[]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains(r#"SCENARIO "/"#) && stderr.contains(r"site\n#SBATCH --wrap=id\ntouch"),
        "{stderr}"
    );
    assert!(!out.join("run.sbatch").exists() && !out.join("merge.sbatch").exists());
    let good = campus_lot_in(t, "good");
    let broken_out = t.join("out\n#SBATCH --wrap=id");
    let (code, stderr) = slurm(&good, &broken_out, &[]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("--out") && stderr.contains(r"out\n#SBATCH") && stderr.contains("control"),
        "{stderr}"
    );
    assert!(!broken_out.exists(), "refused before the folder is made");
    let (code, stderr) = slurm(&good, &out, &[("SUMO_HOME", "/opt/sumo\ntouch INJECTED")]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains(r#"SUMO_HOME "/opt/sumo\ntouch INJECTED""#),
        "{stderr}"
    );
    // This very binary, as the scripts start it, from a folder with a line break.
    let bin = t.join("bin\ntouch INJECTED");
    std::fs::create_dir(&bin).expect("folder");
    let exe = bin.join("bumpyield");
    std::fs::hard_link(env!("CARGO_BIN_EXE_bumpyield"), &exe)
        .or_else(|_| std::fs::copy(env!("CARGO_BIN_EXE_bumpyield"), &exe).map(|_| ()))
        .expect("a bumpyield in the folder");
    let r = Command::new(&exe)
        .args(["slurm", &text(&good), "--tasks", "2", "--out", &text(&out)])
        .current_dir(t)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(r"bin\ntouch INJECTED/bumpyield"),
        "{stderr}"
    );
    assert!(!out.join("run.sbatch").exists() && !t.join("INJECTED").exists());
}

#[test]
fn the_scripts_and_the_hints_give_every_path_back_word_for_word() {
    let dir = tempfile::tempdir().expect("temp dir");
    let t = &std::fs::canonicalize(dir.path()).expect("temp dir");
    let scenario = text(&campus_lot_in(t, ODD));
    // Slurm's #SBATCH --output takes no space nor quote, but bash would still act on these.
    let out = text(&t.join("out$(touch${IFS}INJECTED)&;!`id`"));
    let sumo_home = text(&t.join(ODD));
    let exe = env!("CARGO_BIN_EXE_bumpyield");
    let r = Command::new(exe)
        .args(["slurm", &scenario, "--tasks", "2", "--out", &out])
        .env("SUMO_HOME", &sumo_home)
        .current_dir(t)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let run_script = read(Path::new(&out), "run.sbatch");
    let merge_script = read(Path::new(&out), "merge.sbatch");
    for (name, script) in [("run.sbatch", &run_script), ("merge.sbatch", &merge_script)] {
        let check = Command::new("bash")
            .args(["-n", &format!("{out}/{name}")])
            .output()
            .expect("bash");
        assert!(check.status.success(), "bash -n {name}:\n{script}");
        // A shebang, the comment, the #SBATCH lines, then the commands: Slurm reads them all.
        let lines: Vec<&str> = script.lines().collect();
        assert!(
            lines[1].starts_with("# Written by `bumpyield slurm`"),
            "{script}"
        );
        let commands = lines
            .iter()
            .skip(2)
            .skip_while(|l| l.starts_with("#SBATCH "));
        let commands: Vec<&&str> = commands.collect();
        assert!(
            commands.iter().all(|l| !l.starts_with('#')) && commands.len() <= 2,
            "{script}"
        );
        let exec = commands.last().expect("an exec line");
        let mut expected = vec!["exec", exe];
        if name == "run.sbatch" {
            expected.extend([
                "run", &scenario, "--shard", "auto", "--shards", "2", "--out",
            ]);
            expected.extend([out.as_str(), "--quiet", "--crossings", "csv", "--threads"]);
            expected.push("${SLURM_CPUS_PER_TASK:-1}");
            assert_eq!(
                shlex::split(commands[0]),
                Some(vec!["export".into(), format!("SUMO_HOME={sumo_home}")])
            );
            assert!(lines
                .contains(&format!("#SBATCH --output={out}/slurm-logs/run_%A_%a.out").as_str()));
        } else {
            expected.extend(["merge", &out]);
            assert!(
                lines.contains(&format!("#SBATCH --output={out}/slurm-logs/merge_%j.out").as_str())
            );
        }
        assert_eq!(
            shlex::split(exec),
            Some(expected.iter().map(|w| w.to_string()).collect())
        );
    }
    // The two lines printed to submit them, through bash with a stand-in sbatch.
    let fake = t.join("fake-bin");
    std::fs::create_dir(&fake).expect("folder");
    std::fs::write(
        fake.join("sbatch"),
        "#!/bin/bash\nprintf '%s\\n' \"$@\" >> \"$SBATCH_LOG\"\necho '4242;ci'\n",
    )
    .expect("fake sbatch");
    let chmod = Command::new("chmod")
        .arg("+x")
        .arg(fake.join("sbatch"))
        .status();
    assert!(chmod.expect("chmod").success());
    let submit: Vec<&str> = stdout.lines().skip(1).map(str::trim).collect();
    assert_eq!(submit.len(), 2, "{stdout}");
    let path = format!(
        "{}:{}",
        text(&fake),
        std::env::var("PATH").unwrap_or_default()
    );
    let sbatch_log = t.join("sbatch.log");
    let ran = Command::new("bash")
        .args(["-c", &submit.join("\n")])
        .env("PATH", &path)
        .env("SBATCH_LOG", &sbatch_log)
        .current_dir(t)
        .output()
        .expect("bash");
    assert!(ran.status.success(), "{stdout}");
    assert_eq!(
        read(t, "sbatch.log"),
        format!("--parsable\n{out}/run.sbatch\n--dependency=afterok:4242\n{out}/merge.sbatch\n")
    );
    // One task of two, then merge's hint: the words intended, and bash runs it as it reads.
    let task = Command::new("bash")
        .arg(format!("{out}/run.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "0")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .current_dir(t)
        .output()
        .expect("bash");
    assert!(
        task.status.success(),
        "{}",
        String::from_utf8_lossy(&task.stderr)
    );
    let merge = bumpyield(t, &["merge", &out]);
    assert_eq!(merge.code, 1, "{}", merge.stderr);
    let hint = after(&merge.stderr, "re-run only those: ").replace("K/2", "1/2");
    let exe_dir = text(Path::new(exe).parent().expect("folder"));
    assert_eq!(
        words(t, &hint),
        [
            "bumpyield",
            "run",
            &scenario,
            "--shard",
            "1/2",
            "--out",
            &out
        ]
    );
    let rerun = Command::new("bash")
        .args(["-c", &hint])
        .env("PATH", format!("{exe_dir}:{path}"))
        .current_dir(t)
        .output()
        .expect("bash");
    assert!(
        rerun.status.success(),
        "{}",
        String::from_utf8_lossy(&rerun.stderr)
    );
    let merge = bumpyield(t, &["merge", &out]);
    assert_eq!(merge.code, 0, "{}", merge.stderr);
    // A merge with no shard at all names the command to run first.
    let empty = t.join("empty $(touch INJECTED)");
    std::fs::create_dir_all(empty.join("shards")).expect("folder");
    let none = bumpyield(t, &["merge", &text(&empty)]);
    assert_ne!(none.code, 0);
    let first = after(&none.stderr, "run `")
        .split('`')
        .next()
        .unwrap_or_default();
    assert_eq!(
        words(t, first),
        [
            "bumpyield",
            "run",
            "SCENARIO",
            "--shard",
            "K/N",
            "--out",
            &text(&empty)
        ]
    );
    assert!(!t.join("INJECTED").exists(), "bash ran a path");
}

#[test]
fn sumo_prepare_prints_command_lines_that_paste_word_for_word() {
    let dir = tempfile::tempdir().expect("temp dir");
    let t = &std::fs::canonicalize(dir.path()).expect("temp dir");
    let folder = pasubio_copy(&t.join(ODD));
    let out = format!("prepared {ODD}");
    let said = bumpyield(&folder, &["sumo", "prepare", ".", "--out", &out]);
    assert_eq!(said.code, 0, "{}", said.stderr);
    let json = bumpyield(&folder, &["sumo", "prepare", ".", "--out", &out, "--json"]);
    assert_eq!(json.code, 0, "{}", json.stderr);
    let json: serde_json::Value = serde_json::from_str(&json.stdout).expect("json");
    let text_of = |v: &serde_json::Value| v.as_str().expect("a string").to_string();
    let mut sumo = vec!["sumo".to_string()];
    sumo.extend(
        json["sumo_args"]["weekday"]
            .as_array()
            .expect("args")
            .iter()
            .map(text_of),
    );
    assert!(sumo.iter().any(|w| w.contains(ODD)), "{sumo:?}");
    let said = said.stdout;
    assert_eq!(words(t, after(&said, "weekday: ")), sumo);
    assert_eq!(
        words(t, after(&said, "weekday: sumo-gui ")),
        ["-c".to_string(), text_of(&json["configs"]["weekday"])]
    );
    let folder_said = after(&said, "to run in ")
        .rsplit_once(" (add")
        .expect("(add")
        .0;
    assert_eq!(words(t, folder_said), [out.as_str()]);
    assert!(!t.join("INJECTED").exists() && !folder.join("INJECTED").exists());
}
