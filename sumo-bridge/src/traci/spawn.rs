//! A SUMO this process starts for TraCI: a port chosen, SUMO started on it, connected and
//! checked to be that SUMO, and all of it again on another port when the port was taken.
//!
//! A port cannot be reserved for SUMO: any free port this process picks can be taken by
//! another process before SUMO listens on it. SUMO (1.28.0) creates its listening socket on all
//! interfaces at start, before it loads anything, and exits with "Address already in use" when
//! it cannot; a client polling the port may meanwhile reach whoever took it. So each attempt
//! checks, before trusting the connection, that the server answers getVersion as SUMO of
//! [`TRACI_VERSION`] and that its `output-prefix` option is this run's folder (no other SUMO
//! has it); an attempt that finds the port taken is retried on a new port, up to
//! [`PORT_ATTEMPTS`] times.

use super::client::{Connection, Timeouts, POLL};
use super::constants::TRACI_VERSION;
use super::simulation;
use crate::error::{BridgeError, Result};
use crate::sumo::{SumoJob, SumoProcess};
use crate::Cancel;
use std::ffi::OsString;
use std::net::{SocketAddr, TcpListener};
use std::path::Path;
use std::time::{Duration, Instant};

/// How many ports are tried for one SUMO before giving up with
/// [`BridgeError::PortsTaken`].
pub const PORT_ATTEMPTS: u32 = 5;

/// A TCP port that is free on every interface at the moment of asking (SUMO's TraCI server
/// listens on all interfaces); by the time SUMO binds it, it may not be any more.
pub fn free_port() -> Result<u16> {
    let addr: SocketAddr = ([0, 0, 0, 0], 0).into();
    let error = |source| BridgeError::Connection { addr, source };
    let listener = TcpListener::bind(addr).map_err(error)?;
    listener.local_addr().map(|a| a.port()).map_err(error)
}

/// A SUMO child and the TraCI connection to it, which owns it ([`Connection::own`]).
pub struct SpawnedSumo {
    /// The connection, checked to be this run's SUMO; dropping it ends SUMO.
    pub conn: Connection,
    /// The port SUMO got, and after how many attempts.
    pub port: PortUse,
}

/// The TraCI port a SUMO got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PortUse {
    /// The port SUMO listens on.
    pub port: u16,
    /// How many ports it took (1 when the first was free).
    pub attempts: u32,
}

/// Why an attempt failed.
enum Attempt {
    /// The port was taken by another process: try another.
    PortTaken,
    /// Anything else: give up with it.
    Failed(BridgeError),
}

impl From<BridgeError> for Attempt {
    fn from(e: BridgeError) -> Self {
        Attempt::Failed(e)
    }
}

/// Starts SUMO in `work` with the job, `extra` and `--remote-port` on a port from
/// `choose_port` (normally [`free_port`]), connects to it on loopback and checks that the
/// server is this SUMO; on a taken port, again with the next port from `choose_port`.
pub fn start_sumo(
    job: &SumoJob,
    work: &Path,
    own_additional: &[&str],
    extra: &[OsString],
    timeouts: Timeouts,
    cancel: &Cancel,
    choose_port: &mut dyn FnMut() -> Result<u16>,
) -> Result<SpawnedSumo> {
    let prefix = job.output_prefix(work)?.to_string_lossy().into_owned();
    let mut last_port = 0;
    for attempt in 1..=PORT_ATTEMPTS {
        let port = choose_port()?;
        last_port = port;
        match try_port(
            job,
            work,
            (own_additional, extra),
            timeouts,
            cancel,
            port,
            &prefix,
        ) {
            Ok(conn) => {
                return Ok(SpawnedSumo {
                    conn,
                    port: PortUse {
                        port,
                        attempts: attempt,
                    },
                })
            }
            Err(Attempt::PortTaken) => continue,
            Err(Attempt::Failed(e)) => return Err(e),
        }
    }
    Err(BridgeError::PortsTaken {
        attempts: PORT_ATTEMPTS,
        last_port,
    })
}

/// How long an attempt waits, after an answer that is not this SUMO's, for this SUMO to fail to
/// listen: it binds its port within moments of starting, so if it still runs after this, the
/// answer was its own.
const BIND_WAIT: Duration = Duration::from_secs(5);

/// The attempt's verdict on an error from SUMO's side: a SUMO that could not listen on its
/// port means the port was taken.
fn taken_or(e: BridgeError) -> Attempt {
    match &e {
        BridgeError::Exited { stderr_tail, .. }
            if stderr_tail.contains("Address already in use") =>
        {
            Attempt::PortTaken
        }
        _ => Attempt::Failed(e),
    }
}

/// The server answered (or hung up) as this SUMO would not. Either another process has the
/// port, and this SUMO fails to listen and exits with "Address already in use" within moments,
/// or the answer was this SUMO's own and `e` stands. The connection is dropped without
/// CMD_CLOSE (which would end someone else's simulation), and this SUMO with it.
fn not_ours(mut conn: Connection, e: BridgeError) -> Attempt {
    let deadline = Instant::now() + BIND_WAIT;
    while let Some(sumo) = conn.sumo() {
        match sumo.check_running() {
            Ok(()) if Instant::now() < deadline => std::thread::sleep(POLL),
            Ok(()) => return Attempt::Failed(e),
            Err(exit) => return taken_or(exit),
        }
    }
    Attempt::Failed(e)
}

/// `(own_additional, extra)`: the run's additional files and other options, as for
/// [`start_sumo`].
fn try_port(
    job: &SumoJob,
    work: &Path,
    (own_additional, extra): (&[&str], &[OsString]),
    timeouts: Timeouts,
    cancel: &Cancel,
    port: u16,
    prefix: &str,
) -> std::result::Result<Connection, Attempt> {
    let mut args = extra.to_vec();
    args.extend([
        OsString::from("--remote-port"),
        OsString::from(port.to_string()),
    ]);
    let mut sumo = SumoProcess::start(job, work, own_additional, &args, cancel)?;
    let addr: SocketAddr = ([127, 0, 0, 1], port).into();
    // A SUMO that loads its network uses CPU time; one that does nothing will never listen.
    let mut conn = Connection::connect(addr, timeouts, cancel, &mut || sumo.check_working())
        .map_err(taken_or)?;
    conn.own(sumo);
    match conn.version() {
        Ok((api, _)) if api == TRACI_VERSION => {}
        Ok((found, sumo)) => {
            let e = BridgeError::ApiVersion {
                found,
                expected: TRACI_VERSION,
                sumo,
            };
            return Err(not_ours(conn, e));
        }
        Err(e) if answered_wrongly(&e) => return Err(not_ours(conn, e)),
        Err(e) => return Err(taken_or(e)),
    }
    match simulation::option(&mut conn, "output-prefix") {
        Ok(p) if p == prefix => Ok(conn),
        Ok(found) => {
            let e = BridgeError::Protocol {
                expected: format!("this run's output-prefix `{prefix}`"),
                found: format!("`{found}`"),
            };
            Err(not_ours(conn, e))
        }
        Err(e) if answered_wrongly(&e) => Err(not_ours(conn, e)),
        Err(e) => Err(taken_or(e)),
    }
}

/// Errors of a server that answers, or hangs up, unlike this SUMO.
fn answered_wrongly(e: &BridgeError) -> bool {
    matches!(
        e,
        BridgeError::Protocol { .. } | BridgeError::Command { .. } | BridgeError::Connection { .. }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_sumo_that_could_not_listen_means_a_taken_port() {
        let exited = |tail: &str| BridgeError::Exited {
            program: "sumo".into(),
            status: "exit status: 1".into(),
            stderr_tail: tail.into(),
        };
        // SUMO 1.28.0's words when its port is taken.
        let taken = "Error: tcpip::Socket::accept() Unable to create listening socket: Address \
                     already in use | Quitting (on error).";
        assert!(matches!(taken_or(exited(taken)), Attempt::PortTaken));
        assert!(matches!(
            taken_or(exited("Error: File 'x.net.xml' is not accessible")),
            Attempt::Failed(BridgeError::Exited { .. })
        ));
        assert!(matches!(
            taken_or(BridgeError::Cancelled),
            Attempt::Failed(BridgeError::Cancelled)
        ));
    }
}
