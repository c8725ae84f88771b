//! TraCI's wire format (big-endian; SUMO-NOTES and `traci-capture.txt`): messages of commands,
//! strings, typed values, status and subscription responses. Decoding never panics: every
//! malformed input is a [`BridgeError::Protocol`].

use crate::error::{BridgeError, Result};

pub const CMD_GETVERSION: u8 = 0x00;
pub const CMD_SIMSTEP: u8 = 0x02;
pub const CMD_SETORDER: u8 = 0x03;
pub const CMD_CLOSE: u8 = 0x7f;
pub const CMD_GET_INDUCTIONLOOP: u8 = 0xa0;
pub const CMD_GET_VEHICLE: u8 = 0xa4;
pub const CMD_GET_VEHICLETYPE: u8 = 0xa5;
pub const CMD_GET_SIM: u8 = 0xab;
pub const CMD_SUBSCRIBE_INDUCTIONLOOP: u8 = 0xd0;
pub const VAR_LAST_STEP_VEHICLE_DATA: u8 = 0x17;
pub const VAR_SPEED: u8 = 0x40;
pub const VAR_LENGTH: u8 = 0x44;
pub const VAR_VEHICLECLASS: u8 = 0x49;
pub const VAR_MASS: u8 = 0xc8;
pub const VAR_TIME: u8 = 0x66;
pub const VAR_MIN_EXPECTED_VEHICLES: u8 = 0x7d;
pub const VAR_DELTA_T: u8 = 0x7b;
/// "From now" / "forever" in subscriptions.
pub const INVALID_DOUBLE: f64 = -1073741824.0;

/// A typed value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    UByte(u8),
    Byte(i8),
    Int(i32),
    Double(f64),
    String(String),
    StringList(Vec<String>),
    Compound(Vec<Value>),
    DoubleList(Vec<f64>),
    Color([u8; 4]),
}

impl Value {
    pub fn as_f64(&self) -> Result<f64> {
        match self {
            Value::Double(d) => Ok(*d),
            Value::Int(i) => Ok(f64::from(*i)),
            other => Err(protocol(format!("expected a number, got {other:?}"))),
        }
    }
    pub fn as_i32(&self) -> Result<i32> {
        match self {
            Value::Int(i) => Ok(*i),
            other => Err(protocol(format!("expected an integer, got {other:?}"))),
        }
    }
    pub fn as_str(&self) -> Result<&str> {
        match self {
            Value::String(s) => Ok(s),
            other => Err(protocol(format!("expected a string, got {other:?}"))),
        }
    }
}

pub fn protocol(message: impl Into<String>) -> BridgeError {
    BridgeError::Protocol(message.into())
}

/// Builds command contents.
#[derive(Debug, Default, Clone)]
pub struct Content(pub Vec<u8>);

impl Content {
    pub fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
    pub fn i32(mut self, v: i32) -> Self {
        self.0.extend_from_slice(&v.to_be_bytes());
        self
    }
    pub fn f64(mut self, v: f64) -> Self {
        self.0.extend_from_slice(&v.to_be_bytes());
        self
    }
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
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }
    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                protocol(format!(
                    "truncated: needed {n} bytes at offset {}, {} left",
                    self.pos,
                    self.data.len() - self.pos
                ))
            })?;
        let out = &self.data[self.pos..end];
        self.pos = end;
        Ok(out)
    }
    pub fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }
    pub fn i32(&mut self) -> Result<i32> {
        let b = self.take(4)?;
        Ok(i32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }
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
            .ok_or_else(|| protocol(format!("bad count {n}")))
    }
    pub fn string(&mut self) -> Result<String> {
        let n = self.count()?;
        let bytes = self.take(n)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| protocol("string is not UTF-8"))
    }
    pub fn value(&mut self) -> Result<Value> {
        self.value_at_depth(0)
    }
    fn value_at_depth(&mut self, depth: usize) -> Result<Value> {
        if depth > 16 {
            return Err(protocol("compound values nested too deeply"));
        }
        Ok(match self.u8()? {
            0x07 => Value::UByte(self.u8()?),
            0x08 => Value::Byte(self.u8()? as i8),
            0x09 => Value::Int(self.i32()?),
            0x0b => Value::Double(self.f64()?),
            0x0c => Value::String(self.string()?),
            0x0e => {
                let n = self.count()?;
                Value::StringList((0..n).map(|_| self.string()).collect::<Result<_>>()?)
            }
            0x0f => {
                let n = self.count()?;
                Value::Compound(
                    (0..n)
                        .map(|_| self.value_at_depth(depth + 1))
                        .collect::<Result<_>>()?,
                )
            }
            0x10 => {
                let n = self.count()?;
                Value::DoubleList((0..n).map(|_| self.f64()).collect::<Result<_>>()?)
            }
            0x11 => Value::Color([self.u8()?, self.u8()?, self.u8()?, self.u8()?]),
            other => return Err(protocol(format!("unknown value type 0x{other:02x}"))),
        })
    }
    /// One command: (id, content).
    pub fn command(&mut self) -> Result<(u8, &'a [u8])> {
        let start = self.pos;
        let short = self.u8()? as usize;
        let length = if short == 0 { self.count()? } else { short };
        let header = self.pos - start;
        if length < header + 1 {
            return Err(protocol(format!(
                "command length {length} shorter than its header"
            )));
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
        return Err(protocol(format!(
            "status for command 0x{id:02x}, expected 0x{expected:02x}"
        )));
    }
    match result {
        0x00 => Ok(()),
        0x01 => Err(BridgeError::Command {
            command: id,
            message: format!("not implemented: {description}"),
        }),
        _ => Err(BridgeError::Command {
            command: id,
            message: description,
        }),
    }
}

/// One variable subscription response: object id and (variable, value) pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Subscription {
    pub response: u8,
    pub object: String,
    pub values: Vec<(u8, Value)>,
}

pub fn subscription(response: u8, content: &[u8]) -> Result<Subscription> {
    let mut c = Cursor::new(content);
    let object = c.string()?;
    let n = c.u8()?;
    let mut values = Vec::new();
    for _ in 0..n {
        let var = c.u8()?;
        let status = c.u8()?;
        let value = c.value()?;
        if status != 0 {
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
        if (0xe0..=0xef).contains(&id) {
            out.push(subscription(id, content)?);
        }
    }
    Ok(out)
}

/// A GET response: status, then [len][id + 0x10][var][object][typed value].
pub fn get_response(body: &[u8], command: u8, var: u8) -> Result<Value> {
    let mut c = Cursor::new(body);
    check_status(&mut c, command)?;
    let (id, content) = c.command()?;
    if id != command.wrapping_add(0x10) {
        return Err(protocol(format!(
            "response 0x{id:02x} to GET 0x{command:02x}"
        )));
    }
    let mut r = Cursor::new(content);
    let got = r.u8()?;
    let _object = r.string()?;
    if got != var {
        return Err(protocol(format!(
            "response for variable 0x{got:02x}, asked 0x{var:02x}"
        )));
    }
    r.value()
}

/// One vehicle of an induction loop's LAST_STEP_VEHICLE_DATA (0x17).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopVehicle {
    pub id: String,
    pub length_m: f64,
    pub entry_s: f64,
    /// −1 while the vehicle is still on the loop.
    pub leave_s: f64,
    pub vtype: String,
}

/// Decodes 0x17: compound of 1 + 5n items: int n, then per vehicle id, length, entry, leave, type.
pub fn loop_vehicles(value: &Value) -> Result<Vec<LoopVehicle>> {
    let Value::Compound(items) = value else {
        return Err(protocol("vehicle data is not a compound"));
    };
    let n = items
        .first()
        .ok_or_else(|| protocol("empty vehicle data"))?
        .as_i32()?;
    let n = usize::try_from(n).map_err(|_| protocol("negative vehicle count"))?;
    if items.len() != 1 + 5 * n {
        return Err(protocol(format!(
            "vehicle data of {} items for {n} vehicles",
            items.len()
        )));
    }
    items[1..]
        .chunks(5)
        .map(|v| {
            Ok(LoopVehicle {
                id: v[0].as_str()?.to_string(),
                length_m: v[1].as_f64()?,
                entry_s: v[2].as_f64()?,
                leave_s: v[3].as_f64()?,
                vtype: v[4].as_str()?.to_string(),
            })
        })
        .collect()
}
