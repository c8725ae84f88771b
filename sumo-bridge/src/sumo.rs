//! Finding SUMO and running it: a child process that is always ended (on success, on error and
//! when the caller unwinds), with the tail of its standard error kept for messages.

use crate::detectors::{additional_file, Detector};
use crate::error::{BridgeError, Result};
use crate::instant::read_instant_output;
use crate::vtypes::VType;
use crate::{Crossing, CrossingSource};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, Weak};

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

/// What to simulate: SUMO's own arguments (network, routes, begin/end, seed, ...), run in `dir`.
#[derive(Debug, Clone)]
pub struct SumoJob {
    pub dir: PathBuf,
    pub args: Vec<OsString>,
}

type SharedChild = Arc<Mutex<Option<Child>>>;

/// Every SUMO this process runs, so that an interrupt can end them all.
static RUNNING: Mutex<Vec<Weak<Mutex<Option<Child>>>>> = Mutex::new(Vec::new());
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Ends every running SUMO and makes every later SUMO step or wait fail with
/// [`BridgeError::Cancelled`] (for a Ctrl-C handler).
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
    let running = RUNNING.lock().unwrap_or_else(|p| p.into_inner());
    for child in running.iter().filter_map(Weak::upgrade) {
        if let Some(c) = child.lock().unwrap_or_else(|p| p.into_inner()).as_mut() {
            let _ = c.kill();
        }
    }
}

/// Whether [`interrupt`] was called.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// A running SUMO, ended when dropped (or on [`interrupt`]).
pub struct SumoProcess {
    child: SharedChild,
    stderr_file: PathBuf,
}

impl SumoProcess {
    /// Starts SUMO with the job's arguments and `extra`; its standard error goes to `stderr_file`.
    pub fn start(job: &SumoJob, extra: &[OsString], stderr_file: &Path) -> Result<Self> {
        if interrupted() {
            return Err(BridgeError::Cancelled);
        }
        let bin = sumo_binary()?;
        let stderr = std::fs::File::create(stderr_file).map_err(|source| BridgeError::Write {
            file: stderr_file.to_path_buf(),
            source,
        })?;
        let child = Command::new(&bin)
            .current_dir(&job.dir)
            .args(&job.args)
            .args(extra)
            .arg("--no-step-log")
            .arg("--no-warnings")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .map_err(|source| BridgeError::Spawn {
                program: bin.clone(),
                source,
            })?;
        let child = Arc::new(Mutex::new(Some(child)));
        let mut running = RUNNING.lock().unwrap_or_else(|p| p.into_inner());
        running.retain(|w| w.strong_count() > 0);
        running.push(Arc::downgrade(&child));
        Ok(Self {
            child,
            stderr_file: stderr_file.to_path_buf(),
        })
    }

    fn child(&self) -> std::sync::MutexGuard<'_, Option<Child>> {
        self.child.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Whether SUMO has exited, and with what.
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child()
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
    }

    /// Waits for SUMO to end; an error carries its stderr tail.
    pub fn wait(mut self) -> Result<()> {
        loop {
            if interrupted() {
                return Err(BridgeError::Cancelled);
            }
            if let Some(status) = self.exited() {
                self.child().take();
                return if status.success() {
                    Ok(())
                } else {
                    Err(self.failure(status.to_string()))
                };
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    }

    /// The error for a SUMO that failed, with the last lines it printed.
    pub fn failure(&self, status: String) -> BridgeError {
        if interrupted() {
            return BridgeError::Cancelled;
        }
        let text = std::fs::read_to_string(&self.stderr_file).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        let tail = lines[lines.len().saturating_sub(8)..].join(" | ");
        BridgeError::Exited {
            program: "sumo".into(),
            status,
            stderr_tail: if tail.is_empty() {
                "(no output)".into()
            } else {
                tail
            },
        }
    }
}

impl Drop for SumoProcess {
    fn drop(&mut self) {
        if let Some(mut child) = self.child().take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The `sumo-output` source: runs SUMO with instant induction loops at the sites and replays
/// their output file (streamed, so a large day needs little memory).
pub struct InstantOutputSource {
    pub job: SumoJob,
    pub detectors: Vec<Detector>,
    pub vtypes: BTreeMap<String, VType>,
    /// Folder for the additional and output files.
    pub work: PathBuf,
}

impl CrossingSource for InstantOutputSource {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        let additional = self.work.join("bumpyield.det.xml");
        let output = self.work.join("bumpyield-instant.xml");
        write(
            &additional,
            &additional_file(&self.detectors, &output.to_string_lossy()),
        )?;
        let extra = [OsString::from("-a"), additional.clone().into_os_string()];
        let sumo = SumoProcess::start(&self.job, &extra, &self.work.join("sumo-stderr.txt"))?;
        sumo.wait()?;
        let file = crate::xml::open(&output)?;
        read_instant_output(file, &output, &self.detectors, &self.vtypes)
    }
}

/// The live `sumo-output` source: SUMO streams its instant-loop output to a TCP socket that this
/// process listens on (any output `file="127.0.0.1:PORT"` does that), and crossings are read as
/// they are written; nothing goes to disk.
pub struct LiveOutputSource {
    pub job: SumoJob,
    pub detectors: Vec<Detector>,
    pub vtypes: BTreeMap<String, VType>,
    /// Folder for the additional file and SUMO's messages.
    pub work: PathBuf,
}

impl CrossingSource for LiveOutputSource {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        let loopback: std::net::SocketAddr = ([127, 0, 0, 1], 0).into();
        let socket_error = |addr| move |source| BridgeError::OutputSocket { addr, source };
        let listener = std::net::TcpListener::bind(loopback).map_err(socket_error(loopback))?;
        let addr = listener.local_addr().map_err(socket_error(loopback))?;
        let port = addr.port();
        listener.set_nonblocking(true).map_err(socket_error(addr))?;
        let additional = self.work.join("bumpyield.det.xml");
        write(
            &additional,
            &additional_file(&self.detectors, &format!("127.0.0.1:{port}")),
        )?;
        let extra = [OsString::from("-a"), additional.into_os_string()];
        let mut sumo = SumoProcess::start(&self.job, &extra, &self.work.join("sumo-stderr.txt"))?;
        let start = std::time::Instant::now();
        let stream = loop {
            match listener.accept() {
                Ok((stream, _)) => break stream,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    if let Some(status) = sumo.exited() {
                        return Err(sumo.failure(status.to_string()));
                    }
                    let waited = std::time::Duration::from_secs(30);
                    if start.elapsed() > waited {
                        return Err(BridgeError::Timeout {
                            from: "SUMO".into(),
                            waiting_for: format!("its connection to the output stream at {addr}"),
                            waited,
                        });
                    }
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                Err(e) => return Err(socket_error(addr)(e)),
            }
        };
        stream.set_nonblocking(false).map_err(socket_error(addr))?;
        let name = PathBuf::from(format!("127.0.0.1:{port}"));
        let crossings = read_instant_output(
            std::io::BufReader::new(stream),
            &name,
            &self.detectors,
            &self.vtypes,
        );
        sumo.wait()?;
        crossings
    }
}

pub fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|source| BridgeError::Write {
        file: path.to_path_buf(),
        source,
    })
}
