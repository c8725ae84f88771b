//! bumpyield's development tasks (the cargo-xtask pattern: `cargo xtask` is an alias in
//! `.cargo/config.toml` for `cargo run --package xtask --`).
//!
//! - `cargo xtask test [-- TEST_ARGS]`: installs what the tests need where it is missing, then
//!   runs every test, those `#[ignore]`d under plain `cargo test` for needing SUMO or a browser
//!   included, and the `libsumo` feature's tests. SUMO 1.28.0 comes from `SUMO_HOME` when that is
//!   set, else from PyPI into `target/xtask/sumo-venv` (under `CARGO_TARGET_DIR` when that is
//!   set); Chromium from `BUMPYIELD_CHROMIUM`, `/usr/bin` or `PATH`, else Debian's package
//!   (as root). What it cannot install it names, with how to provide it, and fails.
//!   TEST_ARGS go to every test binary (a name filter, `--nocapture`, ...).
//! - `cargo xtask sumo-home`: the same SUMO; prints its SUMO_HOME on stdout.
//! - `cargo xtask bench [CARGO_BENCH_ARGS]`: `cargo bench` with that SUMO.
//! - `cargo xtask memory`: peak resident memory of a run of 50 sites × 3 200 vehicles a day.
//! - `cargo xtask city-year [--sites N]`: the city-year benchmark of issue #14 (module `city`).

mod city;
mod memory;

use anyhow::{bail, Context, Result};
use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicBool, Ordering};

/// The SUMO the bridge speaks to (TraCI API 22).
const SUMO_VERSION: &str = "1.28.0";
/// Debian's libraries that SUMO's binaries load, even headless.
const SUMO_DEBIAN_PACKAGES: [&str; 4] = ["libx11-6", "libxext6", "libxrender1", "libgl1"];

const USAGE: &str =
    "usage: cargo xtask test [-- TEST_ARGS]   every test, SUMO and the browser included
       cargo xtask sumo-home              install SUMO if needed and print its SUMO_HOME
       cargo xtask bench [ARGS]           cargo bench ARGS with SUMO_HOME set
       cargo xtask memory                 peak memory of a 50-site run (goal: under 150 MB)
       cargo xtask city-year [--sites N]  the city-year benchmark: 200 sites x 10 000 vehicles/day";

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("\nxtask: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<ExitCode> {
    let mut args = std::env::args_os().skip(1);
    let task = args.next().unwrap_or_default();
    let rest: Vec<OsString> = args.collect();
    let ws = Workspace::find()?;
    match task.to_str() {
        Some("test") => {
            let test_args = match rest.split_first() {
                None => &[][..],
                Some((first, after)) if first == "--" => after,
                Some(_) => bail!("test arguments go after `--`, e.g. `cargo xtask test -- every_source`\n{USAGE}"),
            };
            test(&ws, test_args)
        }
        Some("sumo-home") if rest.is_empty() => {
            println!("{}", sumo_home(&ws)?.display());
            Ok(ExitCode::SUCCESS)
        }
        Some("bench") => {
            let home = sumo_home(&ws)?;
            let mut cmd = ws.cargo();
            cmd.arg("bench").args(&rest).env("SUMO_HOME", &home);
            step(&shown(&cmd));
            status(&mut cmd)
        }
        Some("memory") if rest.is_empty() => memory::memory(&ws),
        Some("city-year") => city::city_year(ws.cargo(), &ws.target, &rest),
        Some("help" | "--help" | "-h") => {
            println!("{USAGE}");
            Ok(ExitCode::SUCCESS)
        }
        _ => bail!("unknown task {task:?}\n{USAGE}"),
    }
}

/// Every test, the ignored ones included, with SUMO and Chromium provided.
fn test(ws: &Workspace, test_args: &[OsString]) -> Result<ExitCode> {
    let home = sumo_home(ws)?;
    let chromium = chromium()?;
    slurm()?;
    let runs: [&[&str]; 3] = [
        &["test", "--workspace", "--locked"],
        // The libsumo feature (off by default) links SUMO in process.
        &[
            "test",
            "--locked",
            "-p",
            "sumo-bridge",
            "--features",
            "libsumo",
            "--test",
            "sumo",
        ],
        &[
            "test",
            "--locked",
            "-p",
            "bumpyield",
            "--features",
            "libsumo",
            "--test",
            "sumo_run",
        ],
    ];
    for args in runs {
        let mut cmd = ws.cargo();
        cmd.args(args)
            .args(["--", "--include-ignored"])
            .args(test_args)
            .env("SUMO_HOME", &home)
            .env("BUMPYIELD_CHROMIUM", &chromium);
        step(&shown(&cmd));
        let code = status(&mut cmd)?;
        if code != ExitCode::SUCCESS {
            eprintln!("\nxtask: `{}` failed", shown(&cmd));
            return Ok(code);
        }
    }
    if test_args.is_empty() {
        step("every test ran, the SUMO and browser tests included, and passed");
    } else {
        step("the tests selected by the test arguments passed");
    }
    Ok(ExitCode::SUCCESS)
}

struct Workspace {
    root: PathBuf,
    /// Cargo's target directory: `CARGO_TARGET_DIR` if set, else `target/` in the workspace.
    target: PathBuf,
}

impl Workspace {
    fn find() -> Result<Self> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .context("xtask/ has no parent folder")?
            .to_path_buf();
        let target = match std::env::var_os("CARGO_TARGET_DIR").filter(|t| !t.is_empty()) {
            Some(t) => std::env::current_dir()
                .context("the current folder")?
                .join(t),
            None => root.join("target"),
        };
        Ok(Self { root, target })
    }

    fn cargo(&self) -> Command {
        let mut cmd = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
        cmd.current_dir(&self.root);
        cmd
    }
}

/// SUMO_HOME of a working SUMO: the environment's, or one installed from PyPI into the target
/// directory.
fn sumo_home(ws: &Workspace) -> Result<PathBuf> {
    step("SUMO");
    let venv = ws.target.join("xtask/sumo-venv");
    if let Some(home) = std::env::var_os("SUMO_HOME").filter(|h| !h.is_empty()) {
        let home = PathBuf::from(home);
        eprintln!("SUMO_HOME={} (from the environment)", home.display());
        check_sumo(&home).with_context(|| {
            format!(
                "SUMO_HOME is set to {}, but its SUMO does not run: fix it, or unset SUMO_HOME \
                 and cargo xtask installs SUMO {SUMO_VERSION} into {}",
                home.display(),
                venv.display()
            )
        })?;
        return Ok(home);
    }
    let home = sumo_from_pypi(&venv).with_context(|| {
        format!(
            "could not install SUMO {SUMO_VERSION} from PyPI into {}; provide it yourself: \
             pip install eclipse-sumo=={SUMO_VERSION} and \
             export SUMO_HOME=$(python3 -c 'import sumo; print(sumo.SUMO_HOME)')",
            venv.display()
        )
    })?;
    eprintln!("SUMO_HOME={}", home.display());
    check_sumo(&home)?;
    Ok(home)
}

/// `pip install eclipse-sumo==SUMO_VERSION` in a virtual environment of its own (skipped when it
/// is there already); returns its SUMO_HOME.
fn sumo_from_pypi(venv: &Path) -> Result<PathBuf> {
    let python = venv.join("bin/python");
    let pip_runs = || succeeds(Command::new(&python).args(["-m", "pip", "--version"]));
    if !pip_runs() {
        eprintln!(
            "creating a Python virtual environment in {}",
            venv.display()
        );
        if venv.exists() {
            // A half-made one (Debian's python3 without python3-venv leaves one without pip).
            std::fs::remove_dir_all(venv)
                .with_context(|| format!("removing {}", venv.display()))?;
        }
        let mut create = Command::new("python3");
        create.args(["-m", "venv"]).arg(venv);
        if !succeeds(&mut create) {
            if !can_apt() {
                bail!(
                    "`python3 -m venv` failed: it needs python3 with its venv module \
                     (Debian: apt-get install python3 python3-venv, as root)"
                );
            }
            apt_install(&["python3", "python3-venv"])?;
            if venv.exists() {
                std::fs::remove_dir_all(venv)
                    .with_context(|| format!("removing {}", venv.display()))?;
            }
            run_checked(&mut create)?;
        }
        if !pip_runs() {
            bail!("the virtual environment in {} has no pip", venv.display());
        }
    }
    let installed = stdout_of(Command::new(&python).args([
        "-c",
        "import importlib.metadata as m; print(m.version('eclipse-sumo'))",
    ]));
    if installed.as_deref() == Some(SUMO_VERSION) {
        eprintln!(
            "eclipse-sumo {SUMO_VERSION} is installed in {}",
            venv.display()
        );
    } else {
        eprintln!(
            "installing eclipse-sumo=={SUMO_VERSION} from PyPI into {} (about 500 MB once installed)",
            venv.display()
        );
        run_checked(Command::new(&python).args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "-q",
            &format!("eclipse-sumo=={SUMO_VERSION}"),
        ]))?;
    }
    let home = stdout_of(Command::new(&python).args(["-c", "import sumo; print(sumo.SUMO_HOME)"]))
        .context("the installed eclipse-sumo does not say its SUMO_HOME")?;
    Ok(PathBuf::from(home))
}

/// `$home/bin/sumo --version` runs (with Debian's X and GL libraries installed first, as root,
/// when it lacks them).
fn check_sumo(home: &Path) -> Result<()> {
    let sumo = home.join("bin/sumo");
    if !sumo.is_file() {
        bail!("there is no {}", sumo.display());
    }
    let version = || Command::new(&sumo).arg("--version").output();
    let mut out = version().with_context(|| format!("could not start {}", sumo.display()))?;
    if !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("shared librar") {
        if !can_apt() {
            bail!(
                "{} --version failed: {}\nSUMO needs Debian's {}: apt-get install them, as root",
                sumo.display(),
                String::from_utf8_lossy(&out.stderr).trim(),
                SUMO_DEBIAN_PACKAGES.join(" ")
            );
        }
        eprintln!("SUMO lacks system libraries: installing Debian's");
        apt_install(&SUMO_DEBIAN_PACKAGES)?;
        out = version().with_context(|| format!("could not start {}", sumo.display()))?;
    }
    if !out.status.success() {
        bail!(
            "{} --version failed ({}): {}",
            sumo.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let first = stdout.lines().next().unwrap_or_default();
    eprintln!("{first}");
    if !first.contains(SUMO_VERSION) {
        eprintln!("xtask: warning: the tests are written against SUMO {SUMO_VERSION}");
    }
    Ok(())
}

/// Slurm's daemons and client, for the real-Slurm test (tests/slurm.rs), which needs root: a
/// single-node Slurm in a private network namespace (docs in the test).
const SLURM_DEBIAN_PACKAGES: [&str; 3] = ["slurmctld", "slurmd", "slurm-client"];

fn slurm() -> Result<()> {
    step("Slurm");
    let installed = || {
        ["slurmctld", "slurmd", "sbatch"].iter().all(|b| {
            Path::new("/usr/sbin").join(b).is_file() || Path::new("/usr/bin").join(b).is_file()
        })
    };
    if installed() {
        return Ok(());
    }
    if !can_apt() {
        bail!(
            "the real-Slurm test needs root and Slurm: as root, apt-get install {} (Debian)",
            SLURM_DEBIAN_PACKAGES.join(" ")
        );
    }
    eprintln!(
        "Slurm is not installed: installing Debian's {}",
        SLURM_DEBIAN_PACKAGES.join(" ")
    );
    apt_install(&SLURM_DEBIAN_PACKAGES)?;
    if !installed() {
        bail!("Debian's Slurm was installed but slurmctld, slurmd or sbatch is missing");
    }
    Ok(())
}

/// A Chromium that runs, for the browser test (which reads `BUMPYIELD_CHROMIUM`).
fn chromium() -> Result<PathBuf> {
    step("Chromium");
    if let Some(given) = std::env::var_os("BUMPYIELD_CHROMIUM").filter(|c| !c.is_empty()) {
        let given = PathBuf::from(given);
        if !chromium_runs(&given) {
            bail!(
                "BUMPYIELD_CHROMIUM is set to {}, but `{0} --version` fails: fix it, or unset it \
                 to use Debian's chromium",
                given.display()
            );
        }
        return Ok(given);
    }
    let found = || {
        let on_path = std::env::var_os("PATH")
            .map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
            .unwrap_or_default();
        ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
            .into_iter()
            .map(PathBuf::from)
            .chain(on_path.iter().flat_map(|dir| {
                ["chromium", "chromium-browser"]
                    .into_iter()
                    .map(|name| dir.join(name))
            }))
            .find(|p| p.is_file())
    };
    let chromium = match found() {
        Some(c) => c,
        None if can_apt() => {
            eprintln!("Chromium is not installed: installing Debian's chromium");
            apt_install(&["chromium"])?;
            found().context("Debian's chromium was installed but is not in /usr/bin")?
        }
        None => bail!(
            "the browser test needs Chromium, which is not installed: apt-get install chromium \
             (Debian, as root), or set BUMPYIELD_CHROMIUM to a Chromium or Chrome binary"
        ),
    };
    if !chromium_runs(&chromium) {
        bail!(
            "`{} --version` fails: reinstall it (apt-get install --reinstall chromium), or set \
             BUMPYIELD_CHROMIUM to a Chromium or Chrome binary that runs",
            chromium.display()
        );
    }
    Ok(chromium)
}

fn chromium_runs(chromium: &Path) -> bool {
    match stdout_of(Command::new(chromium).arg("--version")) {
        Some(version) => {
            eprintln!("{} ({version})", chromium.display());
            true
        }
        None => false,
    }
}

/// Root on a machine with apt-get: Debian packages can be installed.
fn can_apt() -> bool {
    stdout_of(Command::new("id").arg("-u")).as_deref() == Some("0")
        && succeeds(Command::new("apt-get").arg("--version"))
}

fn apt_install(packages: &[&str]) -> Result<()> {
    static UPDATED: AtomicBool = AtomicBool::new(false);
    if !UPDATED.swap(true, Ordering::Relaxed) {
        run_checked(Command::new("apt-get").args(["update", "-qq"]))?;
    }
    run_checked(
        Command::new("apt-get")
            .args(["install", "-y", "-qq"])
            .args(packages)
            .env("DEBIAN_FRONTEND", "noninteractive"),
    )
}

fn step(title: &str) {
    eprintln!("\n== xtask: {title}");
}

/// A command as a shell line, for the log.
fn shown(cmd: &Command) -> String {
    let program = Path::new(cmd.get_program())
        .file_name()
        .unwrap_or_else(|| OsStr::new("?"))
        .to_string_lossy()
        .into_owned();
    std::iter::once(program)
        .chain(cmd.get_args().map(|a| a.to_string_lossy().into_owned()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Runs the command; its exit status as ours.
fn status(cmd: &mut Command) -> Result<ExitCode> {
    let status = cmd
        .status()
        .with_context(|| format!("could not start `{}`", shown(cmd)))?;
    Ok(match status.code() {
        Some(0) => ExitCode::SUCCESS,
        Some(code) => ExitCode::from(u8::try_from(code).unwrap_or(1)),
        None => ExitCode::FAILURE,
    })
}

/// Runs the command, shown first; an error unless it succeeds.
fn run_checked(cmd: &mut Command) -> Result<()> {
    eprintln!("$ {}", shown(cmd));
    let status = cmd
        .status()
        .with_context(|| format!("could not start `{}`", shown(cmd)))?;
    if !status.success() {
        bail!("`{}` failed ({status})", shown(cmd));
    }
    Ok(())
}

/// Whether the command runs and succeeds (its output discarded).
fn succeeds(cmd: &mut Command) -> bool {
    cmd.output().is_ok_and(|o| o.status.success())
}

/// The command's trimmed stdout, if it runs and succeeds.
fn stdout_of(cmd: &mut Command) -> Option<String> {
    let out = cmd.output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// GNU time (/usr/bin/time), installed from Debian when missing and possible.
fn need_gnu_time() -> Result<()> {
    if Path::new("/usr/bin/time").is_file() {
        return Ok(());
    }
    if !can_apt() {
        bail!("GNU time (/usr/bin/time) is needed to measure peak memory: apt-get install time");
    }
    apt_install(&["time"])
}

/// What GNU time measured of one `bumpyield run`.
struct Timed {
    /// Peak resident memory (MB).
    mb: f64,
    /// Wall time (s).
    seconds: f64,
}

/// Writes `scenario` to a fresh `dir/scenario.toml` and runs `bin run . --out out --quiet
/// --threads 2 EXTRA` there under GNU time.
fn timed_run(bin: &Path, dir: &Path, scenario: &str, extra: &[&str]) -> Result<Timed> {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::write(dir.join("scenario.toml"), scenario).context("the scenario")?;
    timed_command(bin, dir, "run", extra, None)
}

/// `out/summary.json` of a run in `dir`, parsed; an error names the file.
fn read_summary(dir: &Path) -> Result<serde_json::Value> {
    let file = dir.join("out/summary.json");
    let bytes = std::fs::read(&file).with_context(|| format!("{}", file.display()))?;
    serde_json::from_slice(&bytes).with_context(|| format!("{}", file.display()))
}

/// Runs `bin COMMAND . --out out --quiet --threads 2 EXTRA` in `dir` (a scenario folder) under
/// GNU time, with `sumo_home` as SUMO_HOME if given: its peak RSS and wall time.
fn timed_command(
    bin: &Path,
    dir: &Path,
    command: &str,
    extra: &[&str],
    sumo_home: Option<&Path>,
) -> Result<Timed> {
    let report = dir.join("time.txt");
    let mut run = Command::new("/usr/bin/time");
    run.arg("-f")
        .arg("%M %e")
        .arg("-o")
        .arg(&report)
        .arg(bin)
        .args([command, ".", "--out", "out", "--quiet", "--threads", "2"])
        .args(extra)
        .current_dir(dir);
    if let Some(home) = sumo_home {
        run.env("SUMO_HOME", home);
    }
    // The figures are read from the outputs: the terminal's table would only bury them.
    run.stdout(std::process::Stdio::null());
    run_checked(&mut run)?;
    let text = std::fs::read_to_string(&report).context("GNU time's report")?;
    let mut fields = text.split_whitespace().map(str::parse::<f64>);
    let (Some(Ok(kb)), Some(Ok(seconds))) = (fields.next(), fields.next()) else {
        bail!("GNU time's report {}: {text:?}", report.display());
    };
    Ok(Timed {
        mb: kb / 1024.0,
        seconds,
    })
}
