//! A TraCI client (std only, blocking) and the live co-simulation sources built on it.
//!
//! - [`constants`]: the protocol's bytes under SUMO's own names (`TraCIConstants.h`).
//! - [`codec`]: messages, commands, typed values, status and subscription responses.
//! - [`client`]: one connection and the control commands.
//! - [`inductionloop`], [`simulation`], [`vehicle`]: the domains this client asks about.
//! - [`spawn`]: a SUMO this process starts, on a port chosen and retried on collisions.
//! - [`source`]: the `traci` crossing sources ([`TraciSource`], [`TraciClient`]).

pub mod client;
pub mod codec;
pub mod constants;
pub mod inductionloop;
pub mod simulation;
pub mod source;
pub mod spawn;
pub mod vehicle;

pub use client::{Connection, Timeouts};
pub use inductionloop::LoopVehicle;
pub use source::{TraciClient, TraciSource};
pub use spawn::{free_port, start_sumo, PortUse, SpawnedSumo, PORT_ATTEMPTS};
