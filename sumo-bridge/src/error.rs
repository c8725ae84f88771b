//! Errors of the SUMO bridge.

use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BridgeError {
    #[error("cannot read {file}: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    /// Malformed or unexpected XML, with the line where it was found.
    #[error("{file}, line {line}: {message}")]
    Xml {
        file: PathBuf,
        line: usize,
        message: String,
    },
    /// A site that does not fit the network.
    #[error("site `{site}`: {message}")]
    Site { site: String, message: String },
    /// SUMO is not installed where we look for it.
    #[error(
        "SUMO not found ({looked}): install it with `pip install eclipse-sumo==1.28.0` and set SUMO_HOME \
         (python -c 'import sumo; print(sumo.SUMO_HOME)')"
    )]
    SumoMissing { looked: String },
    /// SUMO exited with an error; the tail of its standard error.
    #[error("sumo failed ({status}): {stderr_tail}")]
    SumoFailed { status: String, stderr_tail: String },
    /// A TraCI message that does not decode.
    #[error("TraCI protocol error: {0}")]
    Protocol(String),
    /// SUMO answered a TraCI command with an error status.
    #[error("TraCI command 0x{command:02x} failed: {message}")]
    Command { command: u8, message: String },
    /// The TraCI API version differs from the one this client speaks.
    #[error("SUMO speaks TraCI API version {found} ({sumo}); this client needs version {expected} (SUMO 1.28.0)")]
    ApiVersion {
        found: i32,
        expected: i32,
        sumo: String,
    },
    #[error("TraCI connection: {0}")]
    Connection(String),
    /// The run was interrupted (Ctrl-C); SUMO was ended.
    #[error("interrupted")]
    Interrupted,
}

pub type Result<T> = std::result::Result<T, BridgeError>;
