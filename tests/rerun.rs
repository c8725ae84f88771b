//! Every file a bumpyield command writes is its own: each command of every shipped scenario runs
//! twice into one folder, after the others, and every time it replaces what is there.

mod common;

use common::{bumpyield, here, need_sumo};

/// Runs each command (its words, with `--out` and the folder added) twice into one folder.
fn twice_into_one_folder(scenario: &str, commands: &[&[&str]]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let out = out.to_string_lossy();
    let path = format!("scenarios/{scenario}");
    for command in commands {
        let mut args: Vec<&str> = command
            .iter()
            .map(|w| if *w == "SCENARIO" { path.as_str() } else { w })
            .collect();
        if args[0] == "merge" {
            args.push(&out);
        } else {
            args.extend(["--out", &out]);
        }
        for time in ["first", "second"] {
            let run = bumpyield(here(), &args);
            assert_eq!(
                run.code,
                0,
                "{scenario}: `{}`, the {time} time: {}",
                args.join(" "),
                run.stderr
            );
        }
    }
}

/// The commands of a `[sumo]` scenario, each with its outputs, `--report` where it has one.
const SUMO_COMMANDS: &[&[&str]] = &[
    &["run", "SCENARIO", "--report", "--quiet"],
    &["compare", "SCENARIO", "--by", "site", "--report", "--quiet"],
    &[
        "compare", "SCENARIO", "--by", "design", "--report", "--quiet",
    ],
    &["scan", "SCENARIO", "--report", "--quiet"],
    &["run", "SCENARIO", "--quiet"],
];

#[test]
fn campus_lot_every_command_twice_into_one_folder() {
    twice_into_one_folder(
        "campus-lot",
        &[
            &["run", "SCENARIO", "--report", "--quiet"],
            &["compare", "SCENARIO", "--by", "site", "--report", "--quiet"],
            &[
                "compare", "SCENARIO", "--by", "design", "--report", "--quiet",
            ],
            &["run", "SCENARIO", "--crossings", "parquet", "--quiet"],
            &[
                "optimize",
                "SCENARIO",
                "--site",
                "entry",
                "--vary",
                "r_o=20..200",
                "--max-evaluations",
                "6",
                "--quiet",
            ],
            &["run", "SCENARIO", "--shard", "0/2", "--quiet"],
            &["run", "SCENARIO", "--shard", "1/2", "--quiet"],
            &["merge"],
            &["slurm", "SCENARIO", "--tasks", "2"],
            &["merge"],
            &["run", "SCENARIO", "--quiet"],
        ],
    );
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn street_grid_every_command_twice_into_one_folder() {
    need_sumo();
    let mut commands = SUMO_COMMANDS.to_vec();
    commands.extend_from_slice(&[
        &["run", "SCENARIO", "--with-baseline", "--report", "--quiet"],
        &["run", "SCENARIO", "--shard", "0/2", "--quiet"],
        &["run", "SCENARIO", "--shard", "1/2", "--quiet"],
        &["merge"],
        &["scan", "SCENARIO", "--shard", "0/1", "--quiet"],
    ]);
    twice_into_one_folder("street-grid", &commands);
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn campus_lot_sumo_every_command_twice_into_one_folder() {
    need_sumo();
    twice_into_one_folder("campus-lot-sumo", SUMO_COMMANDS);
}

#[test]
#[ignore = "needs SUMO (cargo xtask test)"]
fn bologna_pasubio_every_command_twice_into_one_folder() {
    need_sumo();
    // A city's SUMO runs take long: its scan and design ranking twice are the street grid's.
    twice_into_one_folder(
        "bologna-pasubio",
        &[
            &["run", "SCENARIO", "--report", "--quiet"],
            &["compare", "SCENARIO", "--by", "site", "--report", "--quiet"],
            &["run", "SCENARIO", "--quiet"],
        ],
    );
}
