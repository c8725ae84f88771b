//! A TraCI client (std only, blocking) and the live co-simulation sources built on it.
//!
//! **SUMO's TraCI server listens on all interfaces**, not only on loopback: measured with SUMO
//! 1.28.0, `sumo --remote-port P` listens on `0.0.0.0:P` (`ss -ltn`), and it takes as its
//! clients the first connections that come, from any host that can reach the port. While a
//! `traci` run lasts, its simulation can therefore be reached (and, before this client
//! connects, its client slot taken) from the network, as far as the firewall lets anyone
//! through; this client connects over loopback and checks that the server it reached is its own
//! SUMO ([`spawn`]). Run it on a machine whose firewall keeps SUMO's ports in, or use the
//! `sumo-output` source, the default, which has SUMO open no listening port at all (it writes
//! to a file in the run's folder; `sumo-output-socket` has SUMO connect out to a loopback
//! listener of this process): [`crate::sumo::InstantOutputSource`],
//! [`crate::sumo::LiveOutputSource`].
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
