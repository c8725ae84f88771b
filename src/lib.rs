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

/// An error and its causes, `a: b: c`, each said once: a cause its parent's message already
/// holds (an error written as "cannot read FILE: {source}" that also gives that source as its
/// cause) is not said again.
pub fn error_text(error: &anyhow::Error) -> String {
    let mut text = error.to_string();
    let mut parent = text.clone();
    for cause in error.chain().skip(1) {
        let said = cause.to_string();
        if !parent.contains(&said) {
            text.push_str(": ");
            text.push_str(&said);
        }
        parent = said;
    }
    text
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

#[cfg(test)]
mod tests {
    use super::error_text;

    /// An error whose message holds its source, which it also gives as its cause.
    #[derive(Debug)]
    struct CannotRead(std::io::Error);

    impl std::fmt::Display for CannotRead {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "cannot read x.toml: {}", self.0)
        }
    }

    impl std::error::Error for CannotRead {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn each_cause_is_said_once() {
        let missing = std::io::Error::from(std::io::ErrorKind::NotFound);
        let error = anyhow::Error::new(CannotRead(missing)).context("key `a`");
        assert_eq!(
            error_text(&error),
            "key `a`: cannot read x.toml: entity not found"
        );
        let error = anyhow::anyhow!("inner").context("middle").context("outer");
        assert_eq!(error_text(&error), "outer: middle: inner");
    }
}
