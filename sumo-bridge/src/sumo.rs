//! Finding SUMO and running it: a child process that is always ended (on success, on error, on
//! cancellation and when the caller unwinds), with the tail of its standard error kept for
//! messages.

use crate::config::is_output_option;
use crate::confine::{
    additional_outputs, check_path, check_route_file, check_run_folder, last_component,
};
use crate::detectors::{additional_file, Detector};
use crate::error::{BridgeError, Result};
use crate::instant::read_instant_output;
use crate::vtypes::VType;
use crate::watchdog::Watchdog;
use crate::Cancel;
use crate::{Crossing, CrossingSource};
use std::collections::{BTreeMap, BTreeSet};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The SUMO release bumpyield is tested with (its byte layouts, clocks and defaults are
/// docs/sumo-notes.md's).
pub const TESTED_VERSION: &str = "1.28.0";

/// The `sumo` binary: `$SUMO_HOME/bin/sumo` (the real binary, not PyPI's Python wrapper).
pub fn sumo_binary() -> Result<PathBuf> {
    let home = std::env::var_os("SUMO_HOME").ok_or_else(|| BridgeError::SumoMissing {
        looked: "SUMO_HOME is not set".into(),
    })?;
    let bin = PathBuf::from(home).join("bin").join("sumo");
    if bin.is_file() {
        Ok(bin)
    } else {
        Err(BridgeError::SumoMissing {
            looked: format!("no {}", bin.display()),
        })
    }
}

/// What to simulate: the network, the route files and SUMO's other options.
///
/// SUMO runs in the run's own folder (`work`, see [`SumoJob::command_line`]) with an
/// `--output-prefix` that puts every output into `work/outputs/` ([`SumoJob::output_prefix`]),
/// so that a scenario cannot make it write elsewhere (see [`crate::confine`]): the files are
/// named here, not in `options`.
#[derive(Debug, Clone)]
pub struct SumoJob {
    /// The folder that relative `net` and `routes` paths are in (the scenario's).
    pub dir: PathBuf,
    /// The network (`-n`).
    pub net: PathBuf,
    /// The route files (`-r`), read before SUMO starts: device outputs in them are refused.
    pub routes: Vec<PathBuf>,
    /// The user's additional files (`-a`, before the run's own), checked as route files are.
    pub additional: Vec<PathBuf>,
    /// SUMO's other options, naming no files: e.g. `--seed 7 --begin 0 --end 86400`.
    pub options: Vec<OsString>,
    /// How long SUMO may use no CPU time before a wait on it ends as hung
    /// ([`crate::watchdog::HUNG_AFTER`] by default).
    pub hung_after: Duration,
}

impl SumoJob {
    /// SUMO's arguments for a run whose files are in `work`: the network, route and additional
    /// files by absolute paths (refused with a comma), the route and additional files checked
    /// ([`crate::confine::check_route_file`]), the options, [`OWN_OUTPUT_OPTIONS`], the
    /// [`SumoJob::output_prefix`] and quiet logs. `own_additional` are the run's own additional
    /// files (in `work`), after the user's.
    pub fn command_line(&self, work: &Path, own_additional: &[&str]) -> Result<Vec<OsString>> {
        let prefix = self.output_prefix(work)?;
        let net = absolute(&self.dir.join(&self.net))?;
        check_path(&net)?;
        let checked_list = |files: &[PathBuf]| -> Result<OsString> {
            let mut list = OsString::new();
            for (i, f) in files.iter().enumerate() {
                let f = absolute(&self.dir.join(f))?;
                check_route_file(&f)?;
                if i > 0 {
                    list.push(",");
                }
                list.push(&f);
            }
            Ok(list)
        };
        let routes = checked_list(&self.routes)?;
        let mut additional = checked_list(&self.additional)?;
        for own in own_additional {
            check_path(Path::new(own))?;
            if !additional.is_empty() {
                additional.push(",");
            }
            additional.push(own);
        }
        let mut args = vec![OsString::from("-n"), net.into_os_string()];
        if !self.routes.is_empty() {
            args.extend([OsString::from("-r"), routes]);
        }
        if !additional.is_empty() {
            args.extend([OsString::from("-a"), additional]);
        }
        args.extend(self.options.iter().cloned());
        args.extend(
            OWN_OUTPUT_OPTIONS
                .iter()
                .map(|(name, value)| OsString::from(format!("--{name}={value}"))),
        );
        args.extend([
            OsString::from("--output-prefix"),
            prefix,
            OsString::from("--no-step-log"),
            OsString::from("--no-warnings"),
        ]);
        Ok(args)
    }
}

impl SumoJob {
    /// SUMO's `--output-prefix` for a run in `work`: `../` up to the root, then
    /// `work/outputs/` (the run folder refused with a comma or `TIME`,
    /// [`crate::confine::check_run_folder`]).
    ///
    /// SUMO puts the prefix before the last component of every output path (SUMO 1.28.0):
    /// `dir/name` becomes `dir/<prefix>name`, where `dir` is the folder of the additional file
    /// for its elements' outputs (or the absolute folder they name), and SUMO's working
    /// folder for the options' outputs. Climbing to the root first sends them all, from any
    /// folder that exists and is at most [`UP_TO_ROOT`] deep, to `work/outputs/name`: a
    /// configuration's outputs run as they do in SUMO, and none lands outside the run folder.
    pub fn output_prefix(&self, work: &Path) -> Result<OsString> {
        let work = absolute(work)?;
        check_run_folder(&work)?;
        let outputs = work.join(OUTPUTS);
        let from_root = outputs.strip_prefix("/").unwrap_or(&outputs);
        let mut prefix = OsString::from("../".repeat(UP_TO_ROOT));
        prefix.push(from_root);
        prefix.push("/");
        Ok(prefix)
    }

    /// The name for one of the run's own outputs: `wanted`, or `wanted` numbered
    /// (`stem-2.ext`, ...) when an output of the user's has that name (an output option, or an
    /// additional file's `file`, `output` or `dest`): they all land in `work/outputs/`, and
    /// the run's own must not be written over or mixed with them.
    pub fn own_output(&self, wanted: &str) -> Result<String> {
        let mut taken = BTreeSet::new();
        for option in &self.options {
            let option = option.to_string_lossy();
            let named = option.strip_prefix("--").and_then(|o| o.split_once('='));
            if let Some((_, files)) = named.filter(|(name, _)| is_output_option(name)) {
                taken.extend(
                    files
                        .split(',')
                        .map(|f| last_component(f.trim()).to_string()),
                );
            }
        }
        for file in &self.additional {
            additional_outputs(&absolute(&self.dir.join(file))?, &mut taken)?;
        }
        let (stem, extension) = wanted.rsplit_once('.').unwrap_or((wanted, ""));
        let (mut name, mut n) = (wanted.to_string(), 1);
        while taken.contains(&name) {
            n += 1;
            name = format!("{stem}-{n}.{extension}");
        }
        Ok(name)
    }
}

/// The folder of a run's folder that SUMO writes its outputs into ([`SumoJob::output_prefix`]).
pub const OUTPUTS: &str = "outputs";

/// How many folders up [`SumoJob::output_prefix`] climbs: to the root from any folder at most
/// this deep (a deeper output folder makes SUMO stop: "Could not build output file").
pub const UP_TO_ROOT: usize = 64;

/// Output options the run's own outputs (detectors, trips) are read with, whatever the
/// scenario says: SUMO has one setting of each for all outputs. `precision` is the number of
/// decimals (SUMO's default is 2: speeds to 0.01 m/s); human-readable times and CSV would not
/// be read; unfinished and undeparted vehicles are not trips.
pub const OWN_OUTPUT_OPTIONS: &[(&str, &str)] = &[
    ("precision", "6"),
    ("human-readable-time", "false"),
    ("output.format", "xml"),
    ("output-suffix", ""),
    ("tripinfo-output.write-unfinished", "false"),
    ("tripinfo-output.write-undeparted", "false"),
];

/// Where a run in `work` finds its output `name`.
pub fn output_file(work: &Path, name: &str) -> PathBuf {
    work.join(OUTPUTS).join(name)
}

/// Makes the folder SUMO writes into: it must exist before SUMO starts.
pub fn make_outputs_folder(work: &Path) -> Result<()> {
    let folder = work.join(OUTPUTS);
    std::fs::create_dir_all(&folder).map_err(|source| BridgeError::Write {
        file: folder,
        source,
    })
}

fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).map_err(|source| BridgeError::Read {
        file: path.to_path_buf(),
        source,
    })
}

/// SUMO's standard error, in the run's folder.
pub const STDERR_FILE: &str = "sumo-stderr.txt";

/// How often waits for SUMO look at the cancellation token and at the child.
pub(crate) const POLL: Duration = Duration::from_millis(10);

/// A running SUMO child: killed and reaped when dropped, so that no exit path (an error, a
/// cancellation, a panic unwinding) leaves a SUMO behind.
pub struct SumoProcess {
    child: Child,
    /// Its exit status, once reaped.
    ended: Option<ExitStatus>,
    stderr_file: PathBuf,
    cancel: Cancel,
    watchdog: Watchdog,
}

impl SumoProcess {
    /// Starts SUMO in `work` with the job's [`SumoJob::command_line`] with the run's own
    /// additional files `own_additional` (relative to `work`) and `extra` (other options of the
    /// caller's); its standard error goes to `work/sumo-stderr.txt`. `cancel` ends it: every
    /// wait on it polls the token.
    pub fn start(
        job: &SumoJob,
        work: &Path,
        own_additional: &[&str],
        extra: &[OsString],
        cancel: &Cancel,
    ) -> Result<Self> {
        cancel.check()?;
        let args = job.command_line(work, own_additional)?;
        make_outputs_folder(work)?;
        let stderr_file = work.join(STDERR_FILE);
        let bin = sumo_binary()?;
        let stderr = std::fs::File::create(&stderr_file).map_err(|source| BridgeError::Write {
            file: stderr_file.clone(),
            source,
        })?;
        let child = with_parent_death_signal(&bin)
            .current_dir(work)
            .args(&args)
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .map_err(|source| BridgeError::Spawn {
                program: bin.clone(),
                source,
            })?;
        Ok(Self {
            watchdog: Watchdog::new(child.id(), job.hung_after),
            child,
            ended: None,
            stderr_file,
            cancel: cancel.clone(),
        })
    }

    /// The child's process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// Whether SUMO has exited, and with what (the child is reaped then).
    pub fn exited(&mut self) -> Option<ExitStatus> {
        if self.ended.is_none() {
            self.ended = self.child.try_wait().ok().flatten();
        }
        self.ended
    }

    /// `Err` once the run is cancelled or SUMO has exited (with its message): for waits on
    /// something SUMO should do while it runs.
    pub fn check_running(&mut self) -> Result<()> {
        self.end_if_cancelled()?;
        match self.exited() {
            Some(status) => Err(self.failure(status)),
            None => Ok(()),
        }
    }

    /// [`SumoProcess::check_running`], and `Err` too once SUMO has used no CPU time for the
    /// job's `hung_after` (it is ended then): for waits while SUMO should be at work (loading,
    /// stepping), not while it waits for a TraCI client's command.
    pub fn check_working(&mut self) -> Result<()> {
        self.check_running()?;
        self.end_if_hung()
    }

    /// Waits for SUMO to end; an error carries its stderr tail. Cancelling ends it at once, and
    /// so does a SUMO that has used no CPU time for the job's `hung_after`.
    pub fn wait(&mut self) -> Result<()> {
        loop {
            self.end_if_cancelled()?;
            self.end_if_hung()?;
            match self.exited() {
                Some(status) if status.success() => return Ok(()),
                Some(status) => return Err(self.failure(status)),
                None => std::thread::sleep(POLL),
            }
        }
    }

    /// Once the run is cancelled: ends SUMO and says [`BridgeError::Cancelled`].
    fn end_if_cancelled(&mut self) -> Result<()> {
        if self.cancel.is_cancelled() {
            self.end();
            return Err(BridgeError::Cancelled);
        }
        Ok(())
    }

    /// Once SUMO has used no CPU time for the job's `hung_after`: ends it and says
    /// [`BridgeError::Hung`].
    fn end_if_hung(&mut self) -> Result<()> {
        if self.ended.is_some() {
            return Ok(());
        }
        match self.watchdog.hung() {
            Some(idle) => {
                self.end();
                Err(BridgeError::Hung {
                    idle,
                    stderr_tail: stderr_tail(&self.stderr_file),
                })
            }
            None => Ok(()),
        }
    }

    /// Kills SUMO (SIGKILL: it ignores SIGTERM while it waits for a TraCI client) and reaps it.
    pub fn end(&mut self) {
        if self.ended.is_none() {
            let _ = self.child.kill();
            self.ended = self.child.wait().ok();
        }
    }

    /// The error for a SUMO that ended with `status`, with the last lines it printed.
    pub fn failure(&self, status: ExitStatus) -> BridgeError {
        if self.cancel.is_cancelled() {
            return BridgeError::Cancelled;
        }
        BridgeError::Exited {
            program: "sumo".into(),
            status: status.to_string(),
            stderr_tail: stderr_tail(&self.stderr_file),
        }
    }

    /// The last lines SUMO wrote to its standard error so far.
    pub fn stderr_tail(&self) -> String {
        stderr_tail(&self.stderr_file)
    }
}

fn stderr_tail(file: &Path) -> String {
    let text = std::fs::read_to_string(file).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let tail = lines[lines.len().saturating_sub(8)..].join(" | ");
    if tail.is_empty() {
        "(no output)".into()
    } else {
        tail
    }
}

/// `bin` to be run with SIGKILL as its parent-death signal where util-linux's `setpriv` is
/// installed (it sets the signal and executes `bin` in its place): a SUMO child then ends with
/// this process even when it is killed with SIGKILL, which no destructor survives. Without
/// `setpriv` SUMO runs as it is.
fn with_parent_death_signal(bin: &Path) -> Command {
    match SETPRIV.iter().map(Path::new).find(|p| p.is_file()) {
        Some(setpriv) => {
            let mut command = Command::new(setpriv);
            command.args(["--pdeathsig", "KILL", "--"]).arg(bin);
            command
        }
        None => Command::new(bin),
    }
}

/// Where util-linux puts `setpriv`.
const SETPRIV: [&str; 2] = ["/usr/bin/setpriv", "/bin/setpriv"];

impl Drop for SumoProcess {
    fn drop(&mut self) {
        self.end();
    }
}

/// The `sumo-output` source, the default: runs SUMO with instant induction loops at the sites
/// and replays their output file (streamed, so a large day needs little memory). SUMO opens no
/// port and writes only into the run's folder.
pub struct InstantOutputSource {
    /// What SUMO runs: network, routes, additional files, options.
    pub job: SumoJob,
    /// One instant loop per site lane, written to the run's additional file.
    pub detectors: Vec<Detector>,
    /// The route files' vTypes by id ([`crate::vtypes::read_vtypes`]): they give each
    /// crossing's vClass, mass and guiShape, which the loop output does not carry.
    pub vtypes: BTreeMap<String, VType>,
    /// The run's folder: SUMO runs there and writes nothing elsewhere (the additional and
    /// output files, SUMO's messages).
    pub work: PathBuf,
    /// Cancelling it ends SUMO and the run.
    pub cancel: Cancel,
}

impl CrossingSource for InstantOutputSource {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        // Named without a folder: SUMO runs in `work`, its outputs go to `work/outputs/`.
        let additional = "bumpyield.det.xml";
        let name = self.job.own_output("bumpyield-instant.xml")?;
        write(
            &self.work.join(additional),
            &additional_file(&self.detectors, &name)?,
        )?;
        let mut sumo = SumoProcess::start(&self.job, &self.work, &[additional], &[], &self.cancel)?;
        sumo.wait()?;
        let output = output_file(&self.work, &name);
        let file = crate::xml::open(&output)?;
        read_instant_output(file, &output, &self.detectors, &self.vtypes)
    }
}

/// The `sumo-output-socket` source: SUMO streams its instant-loop output to a TCP socket that
/// this process listens on, on loopback only (any output `file="127.0.0.1:PORT"` makes SUMO
/// connect there), and crossings are read as they are written; nothing goes to disk. SUMO
/// itself opens no listening port.
pub struct LiveOutputSource {
    /// What SUMO runs: network, routes, additional files, options.
    pub job: SumoJob,
    /// One instant loop per site lane, written to the run's additional file.
    pub detectors: Vec<Detector>,
    /// The route files' vTypes by id ([`crate::vtypes::read_vtypes`]): they give each
    /// crossing's vClass, mass and guiShape, which the loop output does not carry.
    pub vtypes: BTreeMap<String, VType>,
    /// The run's folder: SUMO runs there and writes nothing elsewhere (the additional file,
    /// SUMO's messages).
    pub work: PathBuf,
    /// Cancelling it ends SUMO and the run.
    pub cancel: Cancel,
}

impl CrossingSource for LiveOutputSource {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        let loopback: std::net::SocketAddr = ([127, 0, 0, 1], 0).into();
        let socket_error = |addr| move |source| BridgeError::OutputSocket { addr, source };
        let listener = std::net::TcpListener::bind(loopback).map_err(socket_error(loopback))?;
        let addr = listener.local_addr().map_err(socket_error(loopback))?;
        let port = addr.port();
        listener.set_nonblocking(true).map_err(socket_error(addr))?;
        let additional = "bumpyield.det.xml";
        write(
            &self.work.join(additional),
            &additional_file(&self.detectors, &format!("127.0.0.1:{port}"))?,
        )?;
        let mut sumo = SumoProcess::start(&self.job, &self.work, &[additional], &[], &self.cancel)?;
        let start = Instant::now();
        let stream = loop {
            match listener.accept() {
                Ok((stream, _)) => break stream,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    sumo.check_working()?;
                    if start.elapsed() > OUTPUT_CONNECT_WAIT {
                        return Err(BridgeError::Timeout {
                            from: "SUMO".into(),
                            waiting_for: format!("its connection to the output stream at {addr}"),
                            waited: OUTPUT_CONNECT_WAIT,
                        });
                    }
                    std::thread::sleep(POLL);
                }
                Err(e) => return Err(socket_error(addr)(e)),
            }
        };
        stream.set_nonblocking(false).map_err(socket_error(addr))?;
        stream
            .set_read_timeout(Some(STREAM_POLL))
            .map_err(socket_error(addr))?;
        let name = PathBuf::from(format!("127.0.0.1:{port}"));
        let mut reader = WatchedStream {
            stream,
            sumo: &mut sumo,
            stopped: None,
        };
        let crossings = read_instant_output(
            std::io::BufReader::with_capacity(1 << 16, &mut reader),
            &name,
            &self.detectors,
            &self.vtypes,
        );
        if let Some(why) = reader.stopped {
            return Err(why);
        }
        match crossings {
            Ok(crossings) => {
                sumo.wait()?;
                Ok(crossings)
            }
            // A broken stream is most often SUMO's failure: say that rather than "bad XML".
            Err(e) => match sumo.exited() {
                Some(status) if !status.success() => Err(sumo.failure(status)),
                _ => Err(e),
            },
        }
    }
}

/// The longest wait for SUMO to connect to the output stream: it connects once it has loaded
/// the network and the additional files, which takes seconds even for a large city.
const OUTPUT_CONNECT_WAIT: Duration = Duration::from_secs(300);
/// How often a read of the output stream looks at the cancellation token and at SUMO.
const STREAM_POLL: Duration = Duration::from_millis(50);

/// The output stream, read with a short timeout so that a cancellation ends a quiet wait
/// (SUMO writes to it only when a vehicle crosses a loop).
/// SUMO's output stream, read while its SUMO is watched: a cancellation or a hung SUMO ends
/// the read (SUMO is stopped, and `stopped` says why).
struct WatchedStream<'s> {
    stream: std::net::TcpStream,
    sumo: &'s mut SumoProcess,
    stopped: Option<BridgeError>,
}

impl std::io::Read for WatchedStream<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        loop {
            match self.stream.read(buf) {
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    let watched = self.sumo.end_if_cancelled();
                    if let Err(why) = watched.and_then(|()| self.sumo.end_if_hung()) {
                        self.stopped = Some(why);
                        return Err(std::io::Error::other("SUMO was stopped"));
                    }
                }
                other => return other,
            }
        }
    }
}

/// Writes `text` to `path`, a failure being a [`BridgeError::Write`] naming the file.
pub fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|source| BridgeError::Write {
        file: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(dir: &Path, routes: &[&str]) -> SumoJob {
        SumoJob {
            dir: dir.to_path_buf(),
            net: "city.net.xml".into(),
            routes: routes.iter().map(PathBuf::from).collect(),
            additional: Vec::new(),
            options: vec!["--seed".into(), "7".into()],
            hung_after: crate::watchdog::HUNG_AFTER,
        }
    }

    #[test]
    fn the_command_line_names_files_absolutely_and_sends_outputs_into_the_run_folder() {
        let scenario = tempfile::tempdir().expect("dir");
        let work = tempfile::tempdir().expect("dir");
        for r in ["a.rou.xml", "b.rou.xml"] {
            std::fs::write(scenario.path().join(r), "<routes/>").expect("write");
        }
        let args = job(scenario.path(), &["a.rou.xml", "b.rou.xml"])
            .command_line(work.path(), &[])
            .expect("command line");
        let s = |p: &Path| p.to_string_lossy().into_owned();
        let expected = [
            "-n".to_string(),
            s(&scenario.path().join("city.net.xml")),
            "-r".into(),
            format!(
                "{},{}",
                s(&scenario.path().join("a.rou.xml")),
                s(&scenario.path().join("b.rou.xml"))
            ),
            "--seed".into(),
            "7".into(),
            "--precision=6".into(),
            "--human-readable-time=false".into(),
            "--output.format=xml".into(),
            "--output-suffix=".into(),
            "--tripinfo-output.write-unfinished=false".into(),
            "--tripinfo-output.write-undeparted=false".into(),
            "--output-prefix".into(),
            format!(
                "{}{}/outputs/",
                "../".repeat(UP_TO_ROOT),
                s(work.path()).trim_start_matches('/')
            ),
            "--no-step-log".into(),
            "--no-warnings".into(),
        ];
        let got: Vec<String> = args
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        assert_eq!(got, expected);
    }

    #[test]
    fn the_runs_own_outputs_take_names_no_output_of_the_users_has() {
        let scenario = tempfile::tempdir().expect("dir");
        std::fs::create_dir(scenario.path().join("sub")).expect("dir");
        std::fs::write(
            scenario.path().join("out.add.xml"),
            "<additional>\n    <edgeData id=\"e\" file=\"sub/own.xml\"/>\n    <include href=\"more.xml\"/>\n</additional>\n",
        )
        .expect("write");
        std::fs::write(
            scenario.path().join("more.xml"),
            "<additional><calibrator id=\"c\" output=\"own-2.xml\"/></additional>",
        )
        .expect("write");
        let mut job = job(scenario.path(), &[]);
        job.additional = vec!["out.add.xml".into()];
        assert_eq!(job.own_output("free.xml").expect("name"), "free.xml");
        job.options.push("--summary-output=/x/own-3.xml".into());
        assert_eq!(job.own_output("own.xml").expect("name"), "own-4.xml");
    }

    #[test]
    fn commas_in_file_names_are_refused_before_sumo_starts() {
        let scenario = tempfile::tempdir().expect("dir");
        let work = tempfile::tempdir().expect("dir");
        std::fs::write(scenario.path().join("a,b.rou.xml"), "<routes/>").expect("write");
        let err = job(scenario.path(), &["a,b.rou.xml"])
            .command_line(work.path(), &[])
            .expect_err("comma");
        assert!(
            matches!(&err, BridgeError::UnsafePath { path, .. } if path.ends_with("a,b.rou.xml")),
            "{err:?}"
        );
        let comma_work = work.path().join("x,y");
        std::fs::create_dir(&comma_work).expect("dir");
        std::fs::write(scenario.path().join("ok.rou.xml"), "<routes/>").expect("write");
        let err = job(scenario.path(), &["ok.rou.xml"])
            .command_line(&comma_work, &[])
            .expect_err("comma in the run folder");
        assert!(err.to_string().contains("comma"), "{err}");
        let err = additional_file(&[], "out,put.xml").expect_err("comma in an output");
        assert!(err.to_string().contains("out,put.xml"), "{err}");
    }

    #[test]
    fn a_route_file_with_a_device_output_stops_the_run_before_sumo_starts() {
        let scenario = tempfile::tempdir().expect("dir");
        let work = tempfile::tempdir().expect("dir");
        std::fs::write(
            scenario.path().join("spy.rou.xml"),
            "<routes>\n<vType id=\"t\"><param key=\"device.ssm.file\" value=\"/tmp/x.xml\"/></vType>\n</routes>",
        )
        .expect("write");
        let err = SumoProcess::start(
            &job(scenario.path(), &["spy.rou.xml"]),
            work.path(),
            &[],
            &[],
            &Cancel::new(),
        )
        .err()
        .expect("refused");
        assert!(
            matches!(&err, BridgeError::ScenarioOutput { line: 2, .. }),
            "{err:?}"
        );
        assert_eq!(
            std::fs::read_dir(work.path()).expect("dir").count(),
            0,
            "nothing ran, nothing written"
        );
    }
}
