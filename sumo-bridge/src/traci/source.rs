//! The `traci` crossing sources: a SUMO this process starts, or one that someone else runs and
//! this process joins; induction loops subscribed, one step at a time.

use super::client::{Connection, Timeouts};
use super::constants::TRACI_VERSION;
use super::spawn::{free_port, start_sumo, PortUse, SpawnedSumo};
use super::{inductionloop, simulation, vehicle};
use crate::detectors::Detector;
use crate::error::{BridgeError, Result};
use crate::stepping::{collect_crossings, vtype_with_defaults, StepData, Stepper};
use crate::sumo::{write, SumoJob};
use crate::vtypes::VType;
use crate::{Cancel, Crossing, CrossingSource};

use std::net::SocketAddr;
use std::path::PathBuf;

/// The `traci` source: SUMO started with `--remote-port`, an E1 induction loop per site lane,
/// their vehicle data subscribed, one step at a time.
///
/// SUMO's TraCI server listens on all interfaces while the run lasts (see [`crate::traci`]):
/// other hosts can reach it as far as the firewall allows. The default source,
/// `sumo-output` ([`crate::sumo::InstantOutputSource`]), opens no port.
pub struct TraciSource {
    /// What SUMO runs: network, routes, additional files, options.
    pub job: SumoJob,
    /// One E1 loop per site lane, written to the run's additional file.
    pub detectors: Vec<Detector>,
    /// The run's folder: SUMO runs there and writes nothing elsewhere (the additional file,
    /// SUMO's messages).
    pub work: PathBuf,
    /// Simulation end (s): the client stops there or when no vehicle is left to come.
    pub end_s: f64,
    /// How long to wait for SUMO ([`Timeouts::default`]: 300 s to start, 60 s an answer).
    pub timeouts: Timeouts,
    /// Cancelling it ends SUMO and the run.
    pub cancel: Cancel,
}

impl TraciSource {
    /// [`CrossingSource::crossings`] with the TraCI port from `choose_port` rather than
    /// [`free_port`] (for tests of port collisions), and the port SUMO got.
    pub fn crossings_on_ports(
        &mut self,
        choose_port: &mut dyn FnMut() -> Result<u16>,
    ) -> Result<(Vec<Crossing>, PortUse)> {
        let additional = "bumpyield.e1.xml";
        write(
            &self.work.join(additional),
            &crate::detectors::e1_file(&self.detectors),
        )?;
        let SpawnedSumo { mut conn, port } = start_sumo(
            &self.job,
            &self.work,
            &[additional],
            &[],
            self.timeouts,
            &self.cancel,
            choose_port,
        )?;
        let result = subscribe_and_collect(&mut conn, &self.detectors, self.end_s, &self.cancel);
        let closed = close_after(&mut conn, &result);
        let mut sumo = conn.into_sumo();
        match (result, sumo.as_mut()) {
            (Err(e), Some(sumo)) => match sumo.exited() {
                Some(status) if !status.success() => Err(sumo.failure(status)),
                _ => Err(e),
            },
            (Err(e), None) => Err(e),
            (Ok(crossings), sumo) => {
                closed?;
                if let Some(sumo) = sumo {
                    sumo.wait()?;
                }
                Ok((crossings, port))
            }
        }
    }
}

impl CrossingSource for TraciSource {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        Ok(self.crossings_on_ports(&mut free_port)?.0)
    }
}

/// Joins a SUMO that someone else started with `--remote-port PORT --num-clients N` (and this
/// run's detectors, [`crate::detectors::e1_file`], in its additional files) as client number
/// `order`: SUMO advances only when every client has stepped. That SUMO listens on all
/// interfaces (see [`crate::traci`]); `addr` may be another host's.
pub struct TraciClient {
    /// Where the shared SUMO listens for TraCI clients.
    pub addr: SocketAddr,
    /// This client's `CMD_SETORDER` number among SUMO's `--num-clients`.
    pub order: i32,
    /// The loops to subscribe: they must be in that SUMO's additional files already.
    pub detectors: Vec<Detector>,
    /// Simulation end (s): the client leaves there or when no vehicle is left to come.
    pub end_s: f64,
    /// How long to wait for SUMO ([`Timeouts::default`]: 300 s to start, 60 s an answer).
    pub timeouts: Timeouts,
    /// Cancelling it leaves the shared simulation (the connection is dropped).
    pub cancel: Cancel,
}

impl CrossingSource for TraciClient {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        let mut conn = Connection::connect(self.addr, self.timeouts, &self.cancel, &mut || Ok(()))?;
        conn.set_order(self.order)?;
        let result = check_version(&mut conn).and_then(|()| {
            subscribe_and_collect(&mut conn, &self.detectors, self.end_s, &self.cancel)
        });
        let closed = close_after(&mut conn, &result);
        let crossings = result?;
        closed?;
        Ok(crossings)
    }
}

/// Closes the connection after a run that went well, or that SUMO ended with an error answer
/// (the connection is still in step then); not after a timeout, a broken connection or a
/// cancellation, where CMD_CLOSE would only wait again: dropping the connection is enough.
fn close_after<T>(conn: &mut Connection, result: &Result<T>) -> Result<()> {
    match result {
        Ok(_) | Err(BridgeError::Command { .. }) => conn.close(),
        Err(_) => Ok(()),
    }
}

/// TraCI as a [`Stepper`]: the loops' vehicle data and the clock arrive with each step, through
/// the subscriptions made at the start.
struct TraciStepper<'c> {
    conn: &'c mut Connection,
}

impl Stepper for TraciStepper<'_> {
    fn delta_t(&mut self) -> Result<f64> {
        simulation::delta_t(self.conn)
    }

    fn step(&mut self) -> Result<StepData> {
        let mut data = StepData {
            time: f64::NAN,
            min_expected: 1,
            loops: Vec::new(),
        };
        for s in self.conn.step()? {
            if let Some((time, expected)) = simulation::clock(&s)? {
                data.time = time.unwrap_or(data.time);
                data.min_expected = expected.unwrap_or(data.min_expected);
                continue;
            }
            for (_, value) in &s.values {
                let vehicles = inductionloop::loop_vehicles(value)?;
                if !vehicles.is_empty() {
                    data.loops.push((s.object.clone(), vehicles));
                }
            }
        }
        Ok(data)
    }

    fn vehicle_speed(&mut self, id: &str) -> Result<f64> {
        vehicle::speed(self.conn, id)
    }

    fn vtype(&mut self, id: &str) -> Result<VType> {
        let (vclass, mass, length_m) = vehicle::vehicle_type(self.conn, id)?;
        Ok(vtype_with_defaults(id, vclass, mass, length_m))
    }
}

/// Checks that the server speaks [`TRACI_VERSION`].
fn check_version(conn: &mut Connection) -> Result<()> {
    let (api, sumo) = conn.version()?;
    if api != TRACI_VERSION {
        return Err(BridgeError::ApiVersion {
            found: api,
            expected: TRACI_VERSION,
            sumo,
        });
    }
    Ok(())
}

/// Subscribes to the loops and the clock, and collects the crossings.
fn subscribe_and_collect(
    conn: &mut Connection,
    detectors: &[Detector],
    end_s: f64,
    cancel: &Cancel,
) -> Result<Vec<Crossing>> {
    for d in detectors {
        inductionloop::subscribe_vehicle_data(conn, &d.id)?;
    }
    simulation::subscribe_clock(conn)?;
    collect_crossings(&mut TraciStepper { conn }, detectors, end_s, cancel)
}
