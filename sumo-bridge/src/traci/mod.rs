//! A TraCI client (std only, blocking) and the live co-simulation source built on it.

pub mod codec;

use crate::detectors::Detector;
use crate::error::{BridgeError, Result};
use crate::stepping::{collect_crossings, vtype_with_defaults, StepData, Stepper};
use crate::sumo::{write, SumoJob, SumoProcess};
use crate::vtypes::VType;
use crate::{Crossing, CrossingSource};
use codec::*;
use std::ffi::OsString;
use std::io::{BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The TraCI API version of SUMO 1.28.0.
pub const API_VERSION: i32 = 22;

/// One TraCI connection. Answers are read through a buffer (one read for an answer's length
/// and body rather than two).
pub struct Connection {
    stream: TcpStream,
    answers: BufReader<TcpStream>,
}

impl Connection {
    /// Connects to `addr`, polling every 30 ms until `timeout` (SUMO needs a moment to listen).
    pub fn connect(
        addr: SocketAddr,
        timeout: Duration,
        alive: &mut dyn FnMut() -> Result<()>,
    ) -> Result<Self> {
        let start = Instant::now();
        loop {
            match TcpStream::connect_timeout(&addr, Duration::from_millis(200)) {
                Ok(stream) => {
                    stream.set_nodelay(true).ok();
                    let answers = stream
                        .try_clone()
                        .map_err(|e| BridgeError::Connection(e.to_string()))?;
                    return Ok(Self {
                        stream,
                        answers: BufReader::with_capacity(1 << 16, answers),
                    });
                }
                Err(e) if start.elapsed() > timeout => {
                    return Err(BridgeError::Connection(format!(
                        "cannot connect to {addr}: {e}"
                    )))
                }
                Err(_) => {
                    alive()?;
                    std::thread::sleep(Duration::from_millis(30));
                }
            }
        }
    }

    /// Sends one message and returns the answer's body (after its length).
    pub fn exchange(&mut self, commands: &[(u8, Content)]) -> Result<Vec<u8>> {
        let io = |e: std::io::Error| BridgeError::Connection(e.to_string());
        self.stream.write_all(&message(commands)).map_err(io)?;
        let mut length = [0u8; 4];
        self.answers.read_exact(&mut length).map_err(io)?;
        let length = i32::from_be_bytes(length);
        let body_len = usize::try_from(length - 4)
            .map_err(|_| protocol(format!("message length {length}")))?;
        if body_len > 256 << 20 {
            return Err(protocol(format!("message of {body_len} bytes")));
        }
        let mut body = vec![0u8; body_len];
        self.answers.read_exact(&mut body).map_err(io)?;
        Ok(body)
    }

    /// (API version, SUMO's name for itself).
    pub fn version(&mut self) -> Result<(i32, String)> {
        let body = self.exchange(&[(CMD_GETVERSION, Content::default())])?;
        let mut c = Cursor::new(&body);
        check_status(&mut c, CMD_GETVERSION)?;
        let (_, content) = c.command()?;
        let mut r = Cursor::new(content);
        Ok((r.i32()?, r.string()?))
    }

    pub fn set_order(&mut self, order: i32) -> Result<()> {
        let body = self.exchange(&[(CMD_SETORDER, Content::default().i32(order))])?;
        check_status(&mut Cursor::new(&body), CMD_SETORDER)
    }

    /// Subscribes to variables of object `id` (command 0xd0.. for its kind), from now on.
    pub fn subscribe(&mut self, command: u8, id: &str, vars: &[u8]) -> Result<()> {
        let mut content = Content::default()
            .f64(INVALID_DOUBLE)
            .f64(INVALID_DOUBLE)
            .string(id)
            .u8(vars.len() as u8);
        for &v in vars {
            content = content.u8(v);
        }
        let body = self.exchange(&[(command, content)])?;
        check_status(&mut Cursor::new(&body), command)
    }

    /// One simulation step; the subscriptions' values after it.
    pub fn step(&mut self) -> Result<Vec<Subscription>> {
        step_response(&self.exchange(&[(CMD_SIMSTEP, Content::default().f64(0.0))])?)
    }

    /// GET `var` of `object` with command `command` (0xa0..0xaf).
    pub fn get(&mut self, command: u8, var: u8, object: &str) -> Result<Value> {
        let body = self.exchange(&[(command, Content::default().u8(var).string(object))])?;
        get_response(&body, command, var)
    }

    pub fn close(&mut self) -> Result<()> {
        let body = self.exchange(&[(CMD_CLOSE, Content::default())])?;
        check_status(&mut Cursor::new(&body), CMD_CLOSE)
    }
}

/// A free TCP port on loopback (bound and released at once).
pub fn free_port() -> Result<u16> {
    let listener =
        TcpListener::bind("127.0.0.1:0").map_err(|e| BridgeError::Connection(e.to_string()))?;
    listener
        .local_addr()
        .map(|a| a.port())
        .map_err(|e| BridgeError::Connection(e.to_string()))
}

/// The `traci` source: SUMO started with `--remote-port`, an E1 induction loop per site lane,
/// their vehicle data subscribed, one step at a time.
pub struct TraciSource {
    pub job: SumoJob,
    pub detectors: Vec<Detector>,
    pub work: PathBuf,
    /// Simulation end (s): the client stops there or when no vehicle is left to come.
    pub end_s: f64,
}

impl CrossingSource for TraciSource {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        let additional = self.work.join("bumpyield.e1.xml");
        write(&additional, &crate::detectors::e1_file(&self.detectors))?;
        let port = free_port()?;
        let extra = [
            OsString::from("-a"),
            additional.into_os_string(),
            OsString::from("--remote-port"),
            OsString::from(port.to_string()),
        ];
        let mut sumo = SumoProcess::start(&self.job, &extra, &self.work.join("sumo-stderr.txt"))?;
        let addr: SocketAddr = ([127, 0, 0, 1], port).into();
        let mut alive = || match sumo.exited() {
            Some(status) => Err(sumo.failure(status.to_string())),
            None => Ok(()),
        };
        let mut conn = Connection::connect(addr, Duration::from_secs(30), &mut alive)?;
        let result = collect(&mut conn, &self.detectors, self.end_s);
        let closed = conn.close();
        match result {
            Err(e) => match sumo.exited() {
                Some(status) if !status.success() => Err(sumo.failure(status.to_string())),
                _ => Err(e),
            },
            Ok(crossings) => {
                closed?;
                sumo.wait()?;
                Ok(crossings)
            }
        }
    }
}

/// Joins a SUMO that someone else started with `--remote-port PORT --num-clients N` (and this
/// run's detectors, [`crate::detectors::e1_file`], in its additional files) as client number
/// `order`: SUMO advances only when every client has stepped.
pub struct TraciClient {
    pub addr: SocketAddr,
    pub order: i32,
    pub detectors: Vec<Detector>,
    pub end_s: f64,
}

impl CrossingSource for TraciClient {
    fn crossings(&mut self) -> Result<Vec<Crossing>> {
        let mut conn = Connection::connect(self.addr, Duration::from_secs(30), &mut || Ok(()))?;
        conn.set_order(self.order)?;
        let result = collect(&mut conn, &self.detectors, self.end_s);
        let closed = conn.close();
        let crossings = result?;
        closed?;
        Ok(crossings)
    }
}

/// TraCI as a [`Stepper`]: the loops' vehicle data and the clock arrive with each step, through
/// the subscriptions made at the start.
struct TraciStepper<'c> {
    conn: &'c mut Connection,
}

impl Stepper for TraciStepper<'_> {
    fn delta_t(&mut self) -> Result<f64> {
        self.conn.get(CMD_GET_SIM, VAR_DELTA_T, "")?.as_f64()
    }

    fn step(&mut self) -> Result<StepData> {
        let mut data = StepData {
            time: f64::NAN,
            min_expected: 1,
            loops: Vec::new(),
        };
        for s in self.conn.step()? {
            if s.response == 0xeb {
                for (var, value) in &s.values {
                    match *var {
                        VAR_TIME => data.time = value.as_f64()?,
                        VAR_MIN_EXPECTED_VEHICLES => data.min_expected = value.as_i32()?,
                        _ => {}
                    }
                }
            } else {
                for (_, value) in &s.values {
                    let vehicles = loop_vehicles(value)?;
                    if !vehicles.is_empty() {
                        data.loops.push((s.object.clone(), vehicles));
                    }
                }
            }
        }
        Ok(data)
    }

    fn vehicle_speed(&mut self, id: &str) -> Result<f64> {
        self.conn.get(CMD_GET_VEHICLE, VAR_SPEED, id)?.as_f64()
    }

    fn vtype(&mut self, id: &str) -> Result<VType> {
        let vclass = self
            .conn
            .get(CMD_GET_VEHICLETYPE, VAR_VEHICLECLASS, id)?
            .as_str()?
            .to_string();
        let mass = self.conn.get(CMD_GET_VEHICLETYPE, VAR_MASS, id)?.as_f64()?;
        let length_m = self
            .conn
            .get(CMD_GET_VEHICLETYPE, VAR_LENGTH, id)?
            .as_f64()?;
        Ok(vtype_with_defaults(id, vclass, mass, length_m))
    }
}

/// Checks the API version, subscribes to the loops and the clock, and collects the crossings.
fn collect(conn: &mut Connection, detectors: &[Detector], end_s: f64) -> Result<Vec<Crossing>> {
    let (api, sumo) = conn.version()?;
    if api != API_VERSION {
        return Err(BridgeError::ApiVersion {
            found: api,
            expected: API_VERSION,
            sumo,
        });
    }
    for d in detectors {
        conn.subscribe(
            CMD_SUBSCRIBE_INDUCTIONLOOP,
            &d.id,
            &[VAR_LAST_STEP_VEHICLE_DATA],
        )?;
    }
    conn.subscribe(0xdb, "", &[VAR_TIME, VAR_MIN_EXPECTED_VEHICLES])?;
    collect_crossings(&mut TraciStepper { conn }, detectors, end_s)
}
