//! bumpyield: speed-bump energy harvesters on real traffic. The physics lives in
//! `bumpyield-core`; this crate is the pipeline around it, one module per stage:
//!
//! ```text
//! scenario::Scenario::load   parse + check only: no process started, no file written
//! traffic::materialize       every lane-day's vehicles (synthetic, recorded, SUMO)
//! batch::run                 the crossings, harvester carried, in parallel, deterministic
//! year::YearAccumulator      site-days, years, P50/P90, tallies: computed once, as they come
//! report::*                  CSV, JSON, HTML and plots, each from the year, in one output set
//! ```
//!
//! `scan` makes every lane of a SUMO network a candidate site and ranks them, through the same
//! stages; `optimize` searches one site's design keys for the best yearly energy on that site's
//! own traffic, a batch and a year per candidate.
//!
//! `cli` drives the stages; `output` writes safely; `units` parses what users type; `shell`
//! quotes the command lines bumpyield writes into scripts or prints to paste.

/// A line on standard error that never panics: a closed or full standard error loses the line,
/// it does not end the run.
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod batch;
pub mod cancel;
pub mod cli;
pub mod optimize;
pub mod output;
pub mod report;
pub mod scan;
pub mod scenario;
pub mod shard;
pub mod shell;
pub mod sweep;
pub mod traffic;
pub mod units;
pub mod worth;
pub mod year;
