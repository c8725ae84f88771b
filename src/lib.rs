//! bumpyield: speed-bump energy harvesters on real traffic. The binary's commands, the input
//! files and units at the edges, and the reports; the physics lives in `bumpyield-core`.

pub mod batch;
pub mod calendar;
pub mod cli;
pub mod html_report;
pub mod inputs;
pub mod output;
pub mod plots;
pub mod recorded;
pub mod report;
pub mod run;
pub mod scenario;
pub mod sumo_traffic;
pub mod sweep;
pub mod traffic;
pub mod units;
