//! TraCI's wire format (big-endian; docs/sumo-notes.md and `traci-capture.txt`): messages of commands,
//! strings, typed values, status and subscription responses, with the bytes named in
//! [`super::constants`]. Decoding never panics: every malformed input is a
//! [`BridgeError::Protocol`] saying what was expected.

use crate::error::{BridgeError, Result};

use super::constants::*;

/// A typed value, one variant per TraCI data type this client reads (the type byte before it
/// is the `TYPE_*` constant named in the variant's doc). Units are those of the variable it
/// carries (SUMO's: m, s, m/s, kg).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `TYPE_UBYTE`: an unsigned byte.
    UByte(u8),
    /// `TYPE_BYTE`: a signed byte.
    Byte(i8),
    /// `TYPE_INTEGER`: a big-endian int32 (counts such as a vehicle number).
    Int(i32),
    /// `TYPE_DOUBLE`: a big-endian IEEE double (times, speeds, lengths, masses).
    Double(f64),
    /// `TYPE_STRING`: an int32 byte length, then UTF-8 (ids, vClasses).
    String(String),
    /// `TYPE_STRINGLIST`: an int32 count, then that many strings.
    StringList(Vec<String>),
    /// `TYPE_COMPOUND`: an int32 count, then that many typed values (`LAST_STEP_VEHICLE_DATA`).
    Compound(Vec<Value>),
    /// `TYPE_DOUBLELIST`: an int32 count, then that many doubles.
    DoubleList(Vec<f64>),
    /// `TYPE_COLOR`: red, green, blue, alpha bytes.
    Color([u8; 4]),
}

impl Value {
    /// The value as a number (a `Double`, or an `Int` widened), else a protocol error.
    pub fn as_f64(&self) -> Result<f64> {
        match self {
            Value::Double(d) => Ok(*d),
            Value::Int(i) => Ok(f64::from(*i)),
            other => Err(protocol("a number", format!("{other:?}"))),
        }
    }
    /// The value as an `Int`, else a protocol error.
    pub fn as_i32(&self) -> Result<i32> {
        match self {
            Value::Int(i) => Ok(*i),
            other => Err(protocol("an integer", format!("{other:?}"))),
        }
    }
    /// The value as a `String`, else a protocol error.
    pub fn as_str(&self) -> Result<&str> {
        match self {
            Value::String(s) => Ok(s),
            other => Err(protocol("a string", format!("{other:?}"))),
        }
    }
}

/// A protocol error: what the client expected and what it found instead.
pub fn protocol(expected: impl Into<String>, found: impl Into<String>) -> BridgeError {
    BridgeError::Protocol {
        expected: expected.into(),
        found: found.into(),
    }
}

/// Builds command contents.
#[derive(Debug, Default, Clone)]
pub struct Content(pub Vec<u8>);

impl Content {
    /// Appends one byte (a variable id, a count, a type byte).
    pub fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
    /// Appends a big-endian int32.
    pub fn i32(mut self, v: i32) -> Self {
        self.0.extend_from_slice(&v.to_be_bytes());
        self
    }
    /// Appends a big-endian double (a time in s, for `CMD_SIMSTEP` and subscriptions).
    pub fn f64(mut self, v: f64) -> Self {
        self.0.extend_from_slice(&v.to_be_bytes());
        self
    }
    /// Appends a TraCI string: its int32 byte length, then its UTF-8 bytes.
    pub fn string(mut self, s: &str) -> Self {
        self.0.extend_from_slice(&(s.len() as i32).to_be_bytes());
        self.0.extend_from_slice(s.as_bytes());
        self
    }
}

/// One message of commands: int32 total length, then each command with its length (one byte,
/// or 0 and an int32 when it does not fit).
pub fn message(commands: &[(u8, Content)]) -> Vec<u8> {
    let mut body = Vec::new();
    for (id, content) in commands {
        let short = 2 + content.0.len();
        if short <= 255 {
            body.push(short as u8);
        } else {
            body.push(0);
            body.extend_from_slice(&((short + 4) as i32).to_be_bytes());
        }
        body.push(*id);
        body.extend_from_slice(&content.0);
    }
    let mut out = ((body.len() + 4) as i32).to_be_bytes().to_vec();
    out.extend_from_slice(&body);
    out
}

/// Reads big-endian fields from a byte slice, with errors at the end of the data.
pub struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }
    /// Whether every byte has been read.
    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                protocol(
                    format!("{n} more bytes at offset {}", self.pos),
                    format!("the end of the data after {}", self.data.len() - self.pos),
                )
            })?;
        let out = &self.data[self.pos..end];
        self.pos = end;
        Ok(out)
    }
    /// Reads one byte.
    pub fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }
    /// Reads a big-endian int32.
    pub fn i32(&mut self) -> Result<i32> {
        let b = self.take(4)?;
        Ok(i32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// Reads a big-endian double.
    pub fn f64(&mut self) -> Result<f64> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_be_bytes(a))
    }
    fn count(&mut self) -> Result<usize> {
        let n = self.i32()?;
        usize::try_from(n)
            .ok()
            .filter(|&n| n <= self.data.len())
            .ok_or_else(|| {
                protocol(
                    format!("a count of at most {} items", self.data.len()),
                    n.to_string(),
                )
            })
    }
    /// Reads a TraCI string (int32 byte length, then UTF-8), refusing a length longer than
    /// the data or bytes that are not UTF-8.
    pub fn string(&mut self) -> Result<String> {
        let n = self.count()?;
        let bytes = self.take(n)?;
        String::from_utf8(bytes.to_vec())
            .map_err(|_| protocol("a UTF-8 string", format!("{} other bytes", bytes.len())))
    }
    /// Reads a typed value: its `TYPE_*` byte, then the value; compounds nested at most 16
    /// deep.
    pub fn value(&mut self) -> Result<Value> {
        self.value_at_depth(0)
    }
    fn value_at_depth(&mut self, depth: usize) -> Result<Value> {
        if depth > 16 {
            return Err(protocol(
                "compound values nested at most 16 deep",
                "deeper nesting",
            ));
        }
        Ok(match self.u8()? {
            TYPE_UBYTE => Value::UByte(self.u8()?),
            TYPE_BYTE => Value::Byte(self.u8()? as i8),
            TYPE_INTEGER => Value::Int(self.i32()?),
            TYPE_DOUBLE => Value::Double(self.f64()?),
            TYPE_STRING => Value::String(self.string()?),
            TYPE_STRINGLIST => {
                let n = self.count()?;
                Value::StringList((0..n).map(|_| self.string()).collect::<Result<_>>()?)
            }
            TYPE_COMPOUND => {
                let n = self.count()?;
                Value::Compound(
                    (0..n)
                        .map(|_| self.value_at_depth(depth + 1))
                        .collect::<Result<_>>()?,
                )
            }
            TYPE_DOUBLELIST => {
                let n = self.count()?;
                Value::DoubleList((0..n).map(|_| self.f64()).collect::<Result<_>>()?)
            }
            TYPE_COLOR => Value::Color([self.u8()?, self.u8()?, self.u8()?, self.u8()?]),
            other => {
                return Err(protocol(
                    "a value type (TYPE_UBYTE .. TYPE_COLOR)",
                    format!("type 0x{other:02x}"),
                ))
            }
        })
    }
    /// One command: (id, content).
    pub fn command(&mut self) -> Result<(u8, &'a [u8])> {
        let start = self.pos;
        let short = self.u8()? as usize;
        let length = if short == 0 { self.count()? } else { short };
        let header = self.pos - start;
        if length < header + 1 {
            return Err(protocol(
                format!("a command length of at least {}", header + 1),
                length.to_string(),
            ));
        }
        let id = self.u8()?;
        let content = self.take(length - header - 1)?;
        Ok((id, content))
    }
}

/// A status response: OK, or the command's error.
pub fn check_status(cursor: &mut Cursor<'_>, expected: u8) -> Result<()> {
    let (id, content) = cursor.command()?;
    let mut c = Cursor::new(content);
    let result = c.u8()?;
    let description = c.string()?;
    if id != expected {
        return Err(protocol(
            format!("the status of {}", describe_command(expected)),
            format!("a status of {}", describe_command(id)),
        ));
    }
    match result {
        RTYPE_OK => Ok(()),
        RTYPE_NOTIMPLEMENTED => Err(BridgeError::Command {
            command: id,
            message: format!("not implemented: {description}"),
        }),
        RTYPE_ERR => Err(BridgeError::Command {
            command: id,
            message: description,
        }),
        other => Err(protocol(
            "a result of RTYPE_OK, RTYPE_NOTIMPLEMENTED or RTYPE_ERR",
            format!("result 0x{other:02x}"),
        )),
    }
}

/// One variable subscription response: object id and (variable, value) pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Subscription {
    /// The response id (`RESPONSE_SUBSCRIBE_*_VARIABLE`): which domain the object is in.
    pub response: u8,
    /// The object's id (a loop's, a vehicle's; empty for the simulation).
    pub object: String,
    /// Each subscribed variable's id (`LAST_STEP_VEHICLE_DATA`, `VAR_TIME`, ...) and value.
    pub values: Vec<(u8, Value)>,
}

/// Decodes one variable subscription response's content (after its response id): object id,
/// a count, then per variable its id, a status and a typed value; a variable whose status is
/// not `RTYPE_OK` is a [`BridgeError::Command`] naming it and the object.
pub fn subscription(response: u8, content: &[u8]) -> Result<Subscription> {
    let mut c = Cursor::new(content);
    let object = c.string()?;
    let n = c.u8()?;
    let mut values = Vec::new();
    for _ in 0..n {
        let var = c.u8()?;
        let status = c.u8()?;
        let value = c.value()?;
        if status != RTYPE_OK {
            let reason = value.as_str().unwrap_or("unknown").to_string();
            return Err(BridgeError::Command {
                command: response,
                message: format!("variable 0x{var:02x} of `{object}`: {reason}"),
            });
        }
        values.push((var, value));
    }
    Ok(Subscription {
        response,
        object,
        values,
    })
}

/// A simulation step's response: status, then int32 n and n subscription responses (context
/// subscriptions are skipped: this client uses variable subscriptions only).
pub fn step_response(body: &[u8]) -> Result<Vec<Subscription>> {
    let mut c = Cursor::new(body);
    check_status(&mut c, CMD_SIMSTEP)?;
    let n = c.count()?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let (id, content) = c.command()?;
        if is_variable_subscription_response(id) {
            out.push(subscription(id, content)?);
        }
    }
    Ok(out)
}

/// A GET response: status, then `[len][response id][var][object][typed value]`.
pub fn get_response(body: &[u8], command: u8, var: u8) -> Result<Value> {
    let mut c = Cursor::new(body);
    check_status(&mut c, command)?;
    let (id, content) = c.command()?;
    if id != response_to(command) {
        return Err(protocol(
            format!(
                "{} to {}",
                describe_command(response_to(command)),
                describe_command(command)
            ),
            format!("response {}", describe_command(id)),
        ));
    }
    let mut r = Cursor::new(content);
    let got = r.u8()?;
    let _object = r.string()?;
    if got != var {
        return Err(protocol(
            format!("the value of variable 0x{var:02x}"),
            format!("variable 0x{got:02x}"),
        ));
    }
    r.value()
}
