//! One TraCI connection: messages out, answers in, and the control commands (getVersion,
//! setOrder, simulationStep, close) plus the generic GET and variable subscription.

use super::codec::*;
use super::constants::*;
use crate::error::{BridgeError, Result};
use crate::Cancel;
use std::io::{BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

/// One TraCI connection. Answers are read through a buffer (one read for an answer's length
/// and body rather than two).
pub struct Connection {
    addr: SocketAddr,
    stream: TcpStream,
    answers: BufReader<TcpStream>,
}

impl Connection {
    /// Connects to `addr`, polling every 30 ms until `timeout` (SUMO needs a moment to listen);
    /// `alive` says whether to keep trying (e.g. the SUMO child still runs), and `cancel` stops.
    pub fn connect(
        addr: SocketAddr,
        timeout: Duration,
        cancel: &Cancel,
        alive: &mut dyn FnMut() -> Result<()>,
    ) -> Result<Self> {
        let start = Instant::now();
        loop {
            cancel.check()?;
            match TcpStream::connect_timeout(&addr, Duration::from_millis(200)) {
                Ok(stream) => {
                    stream.set_nodelay(true).ok();
                    let answers = stream
                        .try_clone()
                        .map_err(|source| BridgeError::Connection { addr, source })?;
                    return Ok(Self {
                        addr,
                        stream,
                        answers: BufReader::with_capacity(1 << 16, answers),
                    });
                }
                Err(source) if start.elapsed() > timeout => {
                    return Err(BridgeError::Connection { addr, source })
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
        let addr = self.addr;
        let io = |source| BridgeError::Connection { addr, source };
        self.stream.write_all(&message(commands)).map_err(io)?;
        let mut length = [0u8; 4];
        self.answers.read_exact(&mut length).map_err(io)?;
        let length = i32::from_be_bytes(length);
        let body_len = usize::try_from(length - 4)
            .map_err(|_| protocol("a message length of 4 or more", length.to_string()))?;
        if body_len > 256 << 20 {
            return Err(protocol(
                "a message of at most 256 MiB",
                format!("{body_len} bytes"),
            ));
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

    /// Subscribes to variables of object `id` (`CMD_SUBSCRIBE_*_VARIABLE` of its kind), from
    /// now on.
    pub fn subscribe(&mut self, command: u8, id: &str, vars: &[u8]) -> Result<()> {
        let mut content = Content::default()
            .f64(INVALID_DOUBLE_VALUE)
            .f64(INVALID_DOUBLE_VALUE)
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

    /// GET `var` of `object` with command `command` (`CMD_GET_*_VARIABLE`).
    pub fn get(&mut self, command: u8, var: u8, object: &str) -> Result<Value> {
        let body = self.exchange(&[(command, Content::default().u8(var).string(object))])?;
        get_response(&body, command, var)
    }

    pub fn close(&mut self) -> Result<()> {
        let body = self.exchange(&[(CMD_CLOSE, Content::default())])?;
        check_status(&mut Cursor::new(&body), CMD_CLOSE)
    }
}
