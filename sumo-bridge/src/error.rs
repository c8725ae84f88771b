//! Errors of the SUMO bridge: one variant per thing that went wrong, each message written for
//! the person running bumpyield (they reach users as they are).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;
use thiserror::Error;

/// What went wrong in the SUMO bridge; its `Display` is the message users see.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BridgeError {
    /// A file that could not be read.
    #[error("cannot read {}: {source}", file.display())]
    Read {
        /// The path that was opened.
        file: PathBuf,
        /// The operating system's reason (not found, permission denied, ...).
        source: std::io::Error,
    },
    /// A file that could not be written.
    #[error("cannot write {}: {source}", file.display())]
    Write {
        /// The path that was to be written.
        file: PathBuf,
        /// The operating system's reason (permission denied, disk full, ...).
        source: std::io::Error,
    },
    /// Malformed or unexpected XML, with the line where it was found.
    #[error("{}, line {line}: {message}", file.display())]
    Xml {
        /// The XML file.
        file: PathBuf,
        /// The line (1-based; 0 where the parser gives none).
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A site that does not fit the network.
    #[error("site `{site}`: {message}")]
    Site {
        /// The site's name in the scenario.
        site: String,
        /// What does not fit (no such lane or edge, a bump past the lane's end, ...).
        message: String,
    },
    /// A longitude and latitude could not be put on the network.
    #[error("projection: {message}")]
    Projection {
        /// The network's PROJ string and the projection's complaint.
        message: String,
    },
    /// SUMO is not installed where the bridge looks for it.
    #[error(
        "SUMO not found ({looked}): install it with `pip install eclipse-sumo==1.28.0` and set SUMO_HOME \
         (python -c 'import sumo; print(sumo.SUMO_HOME)')"
    )]
    SumoMissing {
        /// Where it was looked for (or that SUMO_HOME is not set).
        looked: String,
    },
    /// A SUMO program (sumo, netconvert) is there but could not be started.
    #[error("cannot start {}: {source}", program.display())]
    Spawn {
        /// The program's path.
        program: PathBuf,
        /// Why the system would not start it.
        source: std::io::Error,
    },
    /// A SUMO program ended with a failure; the last lines of its standard error.
    #[error("{program} failed ({status}): {stderr_tail}")]
    Exited {
        /// The program's name (`sumo`, `netconvert`).
        program: String,
        /// Its exit status as the system reports it.
        status: String,
        /// Its last lines of standard error, joined.
        stderr_tail: String,
    },
    /// The `libsumo` source was asked for, but this build has no libsumo in it.
    #[error(
        "this build has no libsumo: rebuild with `cargo build --release --features libsumo` \
         (needs SUMO_HOME), or use another [sumo] source"
    )]
    LibsumoNotBuilt,
    /// A libsumo call failed; SUMO's message.
    #[error("libsumo {call} failed: {message}")]
    Libsumo {
        /// The libsumo call that failed (`load`, `step`, `getSpeed`, ...).
        call: &'static str,
        /// SUMO's exception message.
        message: String,
    },
    /// The TraCI connection to SUMO could not be made or broke.
    #[error("TraCI connection to SUMO at {addr}: {source}")]
    Connection {
        /// Where SUMO listens (or was to).
        addr: SocketAddr,
        /// The socket error.
        source: std::io::Error,
    },
    /// The socket that SUMO streams its output to could not be opened or broke.
    #[error("SUMO's output stream at {addr}: {source}")]
    OutputSocket {
        /// The loopback address this process listens on for SUMO's output.
        addr: SocketAddr,
        /// The socket error.
        source: std::io::Error,
    },
    /// Bytes on the TraCI connection that are not what the protocol says should come.
    #[error("TraCI protocol error: expected {expected}, found {found}")]
    Protocol {
        /// What the protocol says should come there.
        expected: String,
        /// What came instead.
        found: String,
    },
    /// SUMO answered a TraCI command with an error status.
    #[error("TraCI command {} failed: {message}", crate::traci::constants::describe_command(*command))]
    Command {
        /// The command's id (a `CMD_*` or `RESPONSE_*` of [`crate::traci::constants`]).
        command: u8,
        /// SUMO's error description.
        message: String,
    },
    /// The TraCI API version differs from the one this client speaks.
    #[error("SUMO speaks TraCI API version {found} ({sumo}); this client needs version {expected} (SUMO 1.28.0)")]
    ApiVersion {
        /// The API version SUMO reports.
        found: i32,
        /// The version this client speaks ([`crate::traci::constants::TRACI_VERSION`]).
        expected: i32,
        /// SUMO's name for itself (`SUMO 1.28.0`).
        sumo: String,
    },
    /// Every TraCI port tried for a SUMO of this run was taken by another process first.
    #[error(
        "SUMO could not listen for TraCI: {attempts} ports in a row were taken by other \
         processes (the last was {last_port})"
    )]
    PortsTaken {
        /// How many ports were tried ([`crate::traci::PORT_ATTEMPTS`]).
        attempts: u32,
        /// The last port tried.
        last_port: u16,
    },
    /// No answer within the wait allowed for it.
    #[error("no answer from {from} within {} s (waiting for {waiting_for})", waited.as_secs_f64())]
    Timeout {
        /// Who was to answer (`the TraCI server at ADDR`, `SUMO`).
        from: String,
        /// What was waited for (a command's answer, a connection to be accepted).
        waiting_for: String,
        /// How long was waited.
        waited: Duration,
    },
    /// SUMO used no CPU time for the wait's bound: it waits for something that does not come.
    #[error(
        "SUMO did nothing for {} s (it used no CPU time: it waits for something that does not \
         come, such as an input that is a pipe nobody writes, or it was stopped) and was ended; \
         its last messages: {stderr_tail}",
        idle.as_secs()
    )]
    Hung {
        /// How long SUMO used no CPU time.
        idle: Duration,
        /// Its last lines of standard error, joined.
        stderr_tail: String,
    },
    /// The run was cancelled (Ctrl-C); any SUMO it ran was stopped.
    #[error("cancelled; SUMO was stopped")]
    Cancelled,
    /// A path that SUMO would read as something else.
    #[error("`{}` {reason}: rename or move it", path.display())]
    UnsafePath {
        /// The path as SUMO would be given it.
        path: PathBuf,
        /// What SUMO would misread in it (a comma, `TIME`), and how.
        reason: &'static str,
    },
    /// A name or argument with a NUL byte, which SUMO cannot take.
    #[error("`{}` contains a NUL byte, which SUMO cannot take", text.escape_debug())]
    NulByte {
        /// The offending text (shown escaped in the message).
        text: String,
    },
    /// A scenario file asks SUMO to write outside the run's folder (or to connect anywhere).
    #[error(
        "{}, line {line}: {what}; bumpyield runs SUMO so that a scenario cannot make it write \
         files or open connections: remove it",
        file.display()
    )]
    ScenarioOutput {
        /// The route, additional or configuration file.
        file: PathBuf,
        /// Its line (1-based).
        line: usize,
        /// The element or option that asks for it, and what it names.
        what: String,
    },
}

/// A result whose error is a [`BridgeError`].
pub type Result<T> = std::result::Result<T, BridgeError>;

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Error, ErrorKind};

    /// Every variant's message, pinned: they reach users, so a change should be a choice.
    #[test]
    fn the_error_catalogue() {
        let io = || Error::new(ErrorKind::ConnectionRefused, "connection refused");
        let addr: SocketAddr = ([127, 0, 0, 1], 8813).into();
        let catalogue = [
            BridgeError::Read {
                file: "in.xml".into(),
                source: Error::new(ErrorKind::NotFound, "no such file"),
            },
            BridgeError::Write {
                file: "out.xml".into(),
                source: Error::new(ErrorKind::PermissionDenied, "permission denied"),
            },
            BridgeError::Xml {
                file: "net.xml".into(),
                line: 3,
                message: "<lane> outside an <edge>".into(),
            },
            BridgeError::Site {
                site: "gate".into(),
                message: "no lane `x`".into(),
            },
            BridgeError::Projection {
                message: "the network has no <location projParameter>: give x and y".into(),
            },
            BridgeError::SumoMissing {
                looked: "SUMO_HOME is not set".into(),
            },
            BridgeError::Spawn {
                program: "/opt/sumo/bin/sumo".into(),
                source: Error::new(ErrorKind::PermissionDenied, "permission denied"),
            },
            BridgeError::Exited {
                program: "sumo".into(),
                status: "exit status: 1".into(),
                stderr_tail: "Error: File 'x.net.xml' is not accessible | Quitting (on error)."
                    .into(),
            },
            BridgeError::LibsumoNotBuilt,
            BridgeError::Libsumo {
                call: "load",
                message: "TraCIException: Could not access configuration 'x'".into(),
            },
            BridgeError::Connection { addr, source: io() },
            BridgeError::OutputSocket { addr, source: io() },
            BridgeError::Protocol {
                expected: "the status of CMD_GETVERSION (0x00)".into(),
                found: "a status of CMD_SIMSTEP (0x02)".into(),
            },
            BridgeError::Command {
                command: crate::traci::constants::CMD_GET_VEHICLE_VARIABLE,
                message: "Vehicle 'x' is not known.".into(),
            },
            BridgeError::ApiVersion {
                found: 21,
                expected: 22,
                sumo: "SUMO 1.20.0".into(),
            },
            BridgeError::PortsTaken {
                attempts: 5,
                last_port: 41234,
            },
            BridgeError::Timeout {
                from: "SUMO at 127.0.0.1:8813".into(),
                waiting_for: "the answer to CMD_SIMSTEP (0x02)".into(),
                waited: Duration::from_secs(60),
            },
            BridgeError::Hung {
                idle: Duration::from_secs(60),
                stderr_tail: "(no output)".into(),
            },
            BridgeError::Cancelled,
            BridgeError::UnsafePath {
                path: "a,b.rou.xml".into(),
                reason: "contains a comma, and SUMO splits file lists at commas",
            },
            BridgeError::NulByte {
                text: "gate\0".into(),
            },
            BridgeError::ScenarioOutput {
                file: "day.rou.xml".into(),
                line: 7,
                what: "<param key=\"device.ssm.file\"> names an output (`/tmp/ssm.xml`)".into(),
            },
        ];
        let messages: Vec<String> = catalogue.iter().map(ToString::to_string).collect();
        let expected = [
            "cannot read in.xml: no such file",
            "cannot write out.xml: permission denied",
            "net.xml, line 3: <lane> outside an <edge>",
            "site `gate`: no lane `x`",
            "projection: the network has no <location projParameter>: give x and y",
            "SUMO not found (SUMO_HOME is not set): install it with `pip install eclipse-sumo==1.28.0` and set SUMO_HOME (python -c 'import sumo; print(sumo.SUMO_HOME)')",
            "cannot start /opt/sumo/bin/sumo: permission denied",
            "sumo failed (exit status: 1): Error: File 'x.net.xml' is not accessible | Quitting (on error).",
            "this build has no libsumo: rebuild with `cargo build --release --features libsumo` (needs SUMO_HOME), or use another [sumo] source",
            "libsumo load failed: TraCIException: Could not access configuration 'x'",
            "TraCI connection to SUMO at 127.0.0.1:8813: connection refused",
            "SUMO's output stream at 127.0.0.1:8813: connection refused",
            "TraCI protocol error: expected the status of CMD_GETVERSION (0x00), found a status of CMD_SIMSTEP (0x02)",
            "TraCI command CMD_GET_VEHICLE_VARIABLE (0xa4) failed: Vehicle 'x' is not known.",
            "SUMO speaks TraCI API version 21 (SUMO 1.20.0); this client needs version 22 (SUMO 1.28.0)",
            "SUMO could not listen for TraCI: 5 ports in a row were taken by other processes (the last was 41234)",
            "no answer from SUMO at 127.0.0.1:8813 within 60 s (waiting for the answer to CMD_SIMSTEP (0x02))",
            "SUMO did nothing for 60 s (it used no CPU time: it waits for something that does not come, such as an input that is a pipe nobody writes, or it was stopped) and was ended; its last messages: (no output)",
            "cancelled; SUMO was stopped",
            "`a,b.rou.xml` contains a comma, and SUMO splits file lists at commas: rename or move it",
            "`gate\\0` contains a NUL byte, which SUMO cannot take",
            "day.rou.xml, line 7: <param key=\"device.ssm.file\"> names an output (`/tmp/ssm.xml`); bumpyield runs SUMO so that a scenario cannot make it write files or open connections: remove it",
        ];
        assert_eq!(messages, expected);
    }
}
