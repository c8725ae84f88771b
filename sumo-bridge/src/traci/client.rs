//! One TraCI connection: messages out, answers in, and the control commands (getVersion,
//! setOrder, simulationStep, close) plus the generic GET and variable subscription.

use super::codec::*;
use super::constants::*;
use crate::error::{BridgeError, Result};
use crate::sumo::SumoProcess;
use crate::Cancel;
use std::io::{BufReader, ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

/// How long a TraCI client waits for SUMO before it gives up with [`BridgeError::Timeout`]: a
/// hung SUMO, or a foreign server on the port, is an error after a bounded wait rather than a
/// hang. Cancellation and (for a SUMO this process started) SUMO's exit are noticed within
/// [`POLL`] whatever the wait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeouts {
    /// Until SUMO accepts the connection and answers its first command. SUMO listens at once
    /// but waits for all of its `--num-clients` before it loads the network and the first
    /// routes, and answers only then: a large city's network takes tens of seconds to load, and
    /// a joined SUMO waits for the other clients to show up. Default 300 s.
    pub startup: Duration,
    /// For every later answer. A step of a busy city takes well under a second, but with
    /// `--num-clients` an answer also waits for every other client's step, and a slow
    /// controller can take its time. Default 60 s: sixty times the slowest step seen, and still
    /// a short wait for someone watching a hung run.
    pub answer: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self {
            startup: Duration::from_secs(300),
            answer: Duration::from_secs(60),
        }
    }
}

/// How often a wait for an answer looks at the cancellation token (and at SUMO).
pub const POLL: Duration = Duration::from_millis(50);

/// One TraCI connection. Answers are read through a buffer (one read for an answer's length
/// and body rather than two), each within its [`Timeouts`].
pub struct Connection {
    addr: SocketAddr,
    stream: TcpStream,
    answers: BufReader<TcpStream>,
    timeouts: Timeouts,
    cancel: Cancel,
    /// Whether SUMO has answered yet (the first answer may take [`Timeouts::startup`]).
    answered: bool,
    /// The SUMO child on the other end, if this process started it: its exit ends any wait
    /// for an answer, and it is ended with the connection.
    sumo: Option<SumoProcess>,
}

impl Connection {
    /// Connects to `addr`, polling every 30 ms for up to `timeouts.startup` (SUMO needs a
    /// moment to listen); `alive` says whether to keep trying (e.g. the SUMO child still runs),
    /// and `cancel` stops the attempt and, later, any wait for an answer.
    pub fn connect(
        addr: SocketAddr,
        timeouts: Timeouts,
        cancel: &Cancel,
        alive: &mut dyn FnMut() -> Result<()>,
    ) -> Result<Self> {
        let start = Instant::now();
        let error = |source| BridgeError::Connection { addr, source };
        loop {
            cancel.check()?;
            match TcpStream::connect_timeout(&addr, Duration::from_millis(200)) {
                Ok(stream) => {
                    stream.set_nodelay(true).ok();
                    stream.set_read_timeout(Some(POLL)).map_err(error)?;
                    stream
                        .set_write_timeout(Some(timeouts.answer))
                        .map_err(error)?;
                    let answers = stream.try_clone().map_err(error)?;
                    return Ok(Self {
                        addr,
                        stream,
                        answers: BufReader::with_capacity(1 << 16, answers),
                        timeouts,
                        cancel: cancel.clone(),
                        answered: false,
                        sumo: None,
                    });
                }
                Err(last) if start.elapsed() > timeouts.startup => {
                    return Err(BridgeError::Timeout {
                        from: format!("the TraCI server at {addr}"),
                        waiting_for: format!(
                            "it to accept the connection; the last attempt: {last}"
                        ),
                        waited: timeouts.startup,
                    })
                }
                Err(_) => {
                    alive()?;
                    std::thread::sleep(Duration::from_millis(30));
                }
            }
        }
    }

    /// The address connected to.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Hands the connection the SUMO child it talks to: every wait for an answer then also
    /// watches it (its exit ends the wait with SUMO's message), and dropping the connection
    /// ends it.
    pub fn own(&mut self, sumo: SumoProcess) {
        self.sumo = Some(sumo);
    }

    /// The SUMO child handed over with [`Connection::own`].
    pub fn sumo(&mut self) -> Option<&mut SumoProcess> {
        self.sumo.as_mut()
    }

    /// Closes the connection and gives back the SUMO child it owned.
    pub fn into_sumo(mut self) -> Option<SumoProcess> {
        self.sumo.take()
    }

    /// `Err` once the SUMO child (if the connection owns one) has exited, or has done nothing
    /// for its `hung_after` while this client waits for its answer.
    fn watch(&mut self) -> Result<()> {
        match self.sumo.as_mut() {
            Some(sumo) => sumo.check_working(),
            None => Ok(()),
        }
    }

    /// Sends one message and returns the answer's body (after its length), which must come
    /// within the wait of [`Timeouts`].
    pub fn exchange(&mut self, commands: &[(u8, Content)]) -> Result<Vec<u8>> {
        let what = commands
            .first()
            .map(|(id, _)| format!("the answer to {}", describe_command(*id)))
            .unwrap_or_else(|| "an answer".into());
        let wait = if self.answered {
            self.timeouts.answer
        } else {
            self.timeouts.startup
        };
        self.stream
            .write_all(&message(commands))
            .map_err(|source| match source.kind() {
                ErrorKind::WouldBlock | ErrorKind::TimedOut => BridgeError::Timeout {
                    from: format!("the TraCI server at {}", self.addr),
                    waiting_for: format!("it to take the command before {what}"),
                    waited: self.timeouts.answer,
                },
                _ => BridgeError::Connection {
                    addr: self.addr,
                    source,
                },
            })?;
        let deadline = Instant::now() + wait;
        let mut length = [0u8; 4];
        self.read_answer(&mut length, deadline, wait, &what)?;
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
        self.read_answer(&mut body, deadline, wait, &what)?;
        self.answered = true;
        Ok(body)
    }

    /// Fills `out` from the connection by `deadline`, looking at the cancellation token and
    /// the SUMO child whenever no byte came for [`POLL`].
    fn read_answer(
        &mut self,
        out: &mut [u8],
        deadline: Instant,
        wait: Duration,
        what: &str,
    ) -> Result<()> {
        let mut filled = 0;
        while filled < out.len() {
            match self.answers.read(&mut out[filled..]) {
                Ok(0) => {
                    self.watch()?; // SUMO's own exit says more than the closed connection
                    return Err(BridgeError::Connection {
                        addr: self.addr,
                        source: std::io::Error::new(
                            ErrorKind::UnexpectedEof,
                            format!("the connection was closed while waiting for {what}"),
                        ),
                    });
                }
                Ok(n) => filled += n,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    self.cancel.check()?;
                    self.watch()?;
                    if Instant::now() >= deadline {
                        return Err(BridgeError::Timeout {
                            from: format!("the TraCI server at {}", self.addr),
                            waiting_for: what.to_string(),
                            waited: wait,
                        });
                    }
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(source) => {
                    self.watch()?;
                    return Err(BridgeError::Connection {
                        addr: self.addr,
                        source,
                    });
                }
            }
        }
        Ok(())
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

    /// `CMD_SETORDER`: this client's place among SUMO's `--num-clients` clients (lower first
    /// within a step); a client joining a shared simulation sends it before anything else.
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

    /// `CMD_CLOSE`: ends this client's part in the simulation (SUMO ends once every client has
    /// closed).
    pub fn close(&mut self) -> Result<()> {
        let body = self.exchange(&[(CMD_CLOSE, Content::default())])?;
        check_status(&mut Cursor::new(&body), CMD_CLOSE)
    }
}
