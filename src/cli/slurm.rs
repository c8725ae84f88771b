//! `bumpyield slurm`: a scenario as a Slurm array of shards and a merge that runs once they
//! all succeeded (`--dependency=afterok`), written as two scripts and optionally submitted.
//! Every path and value in them is one line (a line break would start a command of its own, and
//! end the `#SBATCH` lines Slurm reads) and every path is quoted for bash.

use super::run::say;
use super::{Outcome, SlurmArgs};
use crate::output::write_file;
use crate::shard::MAX_SHARDS;
use crate::shell::{command_line, one_line, quote};
use anyhow::{anyhow, bail, Context, Result};
use std::path::Path;

/// `path` as the scripts name it: absolute, symlinks resolved, UTF-8 and one line.
fn absolute(path: &Path, what: &str) -> Result<String> {
    let path = std::fs::canonicalize(path)
        .with_context(|| format!("{what} {}: cannot find it", path.display()))?;
    let text = path
        .to_str()
        .ok_or_else(|| anyhow!("{what} {}: not UTF-8", path.display()))?;
    one_line(what, text)?;
    Ok(text.into())
}

/// Refuses an output folder that `#SBATCH --output` would not take as it is: Slurm splits its
/// value at white space, reads quotes, `\` and `#` itself, and expands `%`.
fn slurm_folder(dir: &str) -> Result<()> {
    one_line("--out", dir)?;
    if dir
        .chars()
        .any(|c| c.is_whitespace() || "'\"\\#%".contains(c))
    {
        bail!("--out {dir}: Slurm's #SBATCH --output cannot take a path with a space, a quote, `\\`, `#` or `%`");
    }
    Ok(())
}

/// The `#SBATCH` lines every job of the run shares: partition, time, memory, the user's own.
fn shared_lines(args: &SlurmArgs) -> Result<String> {
    let mut lines = String::new();
    let options = [
        ("--partition", &args.partition),
        ("--time", &args.time),
        ("--mem", &args.mem),
    ];
    for (flag, value) in options {
        if let Some(v) = value {
            one_line(flag, v)?;
            lines.push_str(&format!("#SBATCH {flag}={v}\n"));
        }
    }
    for arg in &args.sbatch_arg {
        one_line("--sbatch-arg", arg)?;
        lines.push_str(&format!("#SBATCH {arg}\n"));
    }
    Ok(lines)
}

/// run.sbatch and merge.sbatch for `args`, with absolute paths and this very binary.
fn scripts(args: &SlurmArgs, scenario: &str, dir: &str) -> Result<(String, String)> {
    let exe = std::env::current_exe().context("the path of this bumpyield")?;
    let exe = absolute(&exe, "bumpyield")?;
    let shared = shared_lines(args)?;
    let sumo_home = match std::env::var("SUMO_HOME") {
        Ok(home) => {
            one_line("SUMO_HOME", &home)?;
            format!("export SUMO_HOME={}\n", quote(&home))
        }
        Err(_) => String::new(),
    };
    let head = format!(
        "#!/bin/bash\n# Written by `bumpyield slurm` ({}): {} in {} shards into {}.\n",
        env!("CARGO_PKG_VERSION"),
        scenario,
        args.tasks,
        dir
    );
    let cpus = args
        .cpus_per_task
        .map(|c| format!("#SBATCH --cpus-per-task={c}\n"))
        .unwrap_or_default();
    let seed = args
        .seed
        .map(|s| format!(" --seed {s}"))
        .unwrap_or_default();
    let crossings = serde_json::to_value(args.crossings)?;
    let run = format!(
        "{head}#SBATCH --job-name=bumpyield-run\n#SBATCH --array=0-{last}\n#SBATCH --output={logs}/run_%A_%a.out\n{cpus}{shared}{sumo_home}exec {exe} run {scenario_q} --shard auto --shards {n} --out {dir_q} --quiet --crossings {crossings}{seed} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        last = args.tasks - 1,
        logs = dir_logs(dir),
        exe = quote(&exe),
        scenario_q = quote(scenario),
        n = args.tasks,
        dir_q = quote(dir),
        crossings = crossings.as_str().unwrap_or("csv"),
    );
    let merge = format!(
        "{head}#SBATCH --job-name=bumpyield-merge\n#SBATCH --output={logs}/merge_%j.out\n{shared}exec {exe} merge {dir_q}\n",
        logs = dir_logs(dir),
        exe = quote(&exe),
        dir_q = quote(dir),
    );
    Ok((run, merge))
}

fn dir_logs(dir: &str) -> String {
    format!("{dir}/slurm-logs")
}

pub fn slurm(args: &SlurmArgs) -> Result<Outcome> {
    if !(1..=MAX_SHARDS).contains(&args.tasks) {
        bail!("--tasks {}: expected 1 to {MAX_SHARDS}", args.tasks);
    }
    // Bad input is said here, not in every task.
    super::run::load_with_sites(&args.scenario, args.seed)?;
    let scenario_file = if args.scenario.is_dir() {
        args.scenario.join("scenario.toml")
    } else {
        args.scenario.clone()
    };
    let scenario = absolute(&scenario_file, "SCENARIO")?;
    // Refused before the folder is made, and again as the scripts name it.
    let wanted =
        std::path::absolute(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    slurm_folder(&wanted.to_string_lossy())?;
    crate::output::prepare_folder(&args.out, "--out")?;
    let dir = absolute(&args.out, "--out")?;
    slurm_folder(&dir)?;
    crate::output::prepare_folder(Path::new(&dir_logs(&dir)), "--out")?;
    let (run, merge) = scripts(args, &scenario, &dir)?;
    let run_script = Path::new(&dir).join("run.sbatch");
    let merge_script = Path::new(&dir).join("merge.sbatch");
    write_file(&run_script, run.as_bytes(), "--out")?;
    write_file(&merge_script, merge.as_bytes(), "--out")?;
    if !args.submit {
        say(&format!(
            "wrote {} and {}; submit them with\n  A=$(sbatch --parsable {})\n  sbatch --dependency=afterok:${{A%%;*}} {}\n",
            run_script.display(),
            merge_script.display(),
            quote(&run_script.to_string_lossy()),
            quote(&merge_script.to_string_lossy())
        ))?;
        return Ok(Outcome::Ok);
    }
    let array = sbatch(&[run_script.to_string_lossy().as_ref()])?;
    let after = format!("--dependency=afterok:{array}");
    let merge_job = sbatch(&[&after, merge_script.to_string_lossy().as_ref()])?;
    say(&format!(
        "array job {array} ({} tasks), merge job {merge_job} (runs once every task succeeded)\nfollow them with\n  squeue -j {array},{merge_job}\n  sacct -j {array},{merge_job} --format=JobID,JobName,State,ExitCode,Elapsed\nlogs in {}, outputs in {dir}\n",
        args.tasks,
        dir_logs(&dir)
    ))?;
    Ok(Outcome::Ok)
}

/// `sbatch --parsable ARGS`: the job id it gave.
fn sbatch(args: &[&str]) -> Result<String> {
    let out = std::process::Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .context("cannot start sbatch (is Slurm's client installed and on PATH?)")?;
    if !out.status.success() {
        bail!(
            "sbatch --parsable {}: {}",
            command_line(args.iter().copied()),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints "jobid" or "jobid;cluster".
    let id = text
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!(
            "sbatch --parsable {}: no job id in its answer `{}`",
            command_line(args.iter().copied()),
            text.trim()
        );
    }
    Ok(id)
}
