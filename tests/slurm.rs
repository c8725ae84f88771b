//! `bumpyield slurm --submit` on a real single-node Slurm (Debian's slurm-wlm, `cargo xtask
//! test` installs it): slurmctld and slurmd run as root in a private network namespace
//! (`unshare --net`), with `auth/none` (a test-only setting), and are stopped by PID.

mod common;

use common::{bumpyield, here};
use std::path::Path;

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
        merge.stderr.contains("missing shard(s) 1 of 3"),
        "{}",
        merge.stderr
    );
}
