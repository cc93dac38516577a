//! A ULog writer: PX4's log format as its documentation describes it
//! (<https://docs.px4.io/main/en/dev_log/ulog_file_format.html>): the
//! header, the flag bits, then the definitions (formats, info, parameters)
//! and the data (subscriptions, data, logged strings, parameter changes,
//! sync markers, dropouts). Messages are written whole and in order, so a
//! file cut at any byte after the definitions reads up to the cut.
//! [`px4`] holds the PX4 message definitions omni-sitl logs.

pub mod field;
pub mod px4;

use std::io::Write;
use std::marker::PhantomData;

pub use field::{Field, Message};

/// The file's first seven bytes, then the version byte.
pub const MAGIC: [u8; 7] = *b"ULog\x01\x12\x35";
/// The format version written.
pub const VERSION: u8 = 1;
/// The payload of a sync message.
pub const SYNC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];

/// What can go wrong while writing a ULog file.
#[derive(Debug, thiserror::Error)]
pub enum UlogError {
    /// The file could not be written.
    #[error("cannot write the ULog file: {0}")]
    Io(#[from] std::io::Error),
    /// A definition came after the first subscription ended the definitions.
    #[error("the format of {0} came after the definitions ended")]
    DefinitionsClosed(String),
    /// A subscription to a message whose format was not defined.
    #[error("no format defined for {0}")]
    Undefined(String),
    /// A message longer than a ULog message can be (65535 bytes).
    #[error("{what} is {len} bytes, longer than a ULog message can be")]
    TooLong {
        /// What was too long.
        what: String,
        /// Its length, bytes.
        len: usize,
    },
}

/// A logged string's level, as syslog numbers them (ULog writes the digit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Something failed (`3`).
    Error,
    /// A warning (`4`).
    Warning,
    /// Information (`6`).
    Info,
}

impl Level {
    fn byte(self) -> u8 {
        match self {
            Level::Error => b'3',
            Level::Warning => b'4',
            Level::Info => b'6',
        }
    }
}

/// A subscription: the message id that data of type `M` is written under.
#[derive(Debug)]
pub struct Topic<M> {
    id: u16,
    kind: PhantomData<M>,
}

/// A parameter's or an info item's value (the types ULog's parameters take).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// `int32_t`.
    Int(i32),
    /// `float`.
    Float(f32),
}

/// Writes a ULog file to `W`, message by message.
pub struct Writer<W: Write> {
    w: W,
    /// Formats defined so far (names).
    defined: Vec<String>,
    /// Subscriptions made (the data section has begun once there is one).
    topics: u16,
    buf: Vec<u8>,
}

impl<W: Write> Writer<W> {
    /// Starts a file: the header (its timestamp `start_us`, us) and the flag bits (none set).
    pub fn new(mut w: W, start_us: u64) -> Result<Writer<W>, UlogError> {
        w.write_all(&MAGIC)?;
        w.write_all(&[VERSION])?;
        w.write_all(&start_us.to_le_bytes())?;
        let mut me = Writer {
            w,
            defined: Vec::new(),
            topics: 0,
            buf: Vec::new(),
        };
        me.emit(b'B', "the flag bits", &[0u8; 40])?;
        Ok(me)
    }

    /// One message: its header (size, type) and payload.
    fn emit(&mut self, kind: u8, what: &str, payload: &[u8]) -> Result<(), UlogError> {
        self.buf.clear();
        self.buf.extend_from_slice(&[0, 0, kind]);
        self.buf.extend_from_slice(payload);
        self.send(what)
    }

    /// Sends the message in `buf` (its first three bytes the header, the
    /// size filled in here).
    fn send(&mut self, what: &str) -> Result<(), UlogError> {
        let n = self.buf.len() - 3;
        let len = u16::try_from(n).map_err(|_| UlogError::TooLong {
            what: what.to_string(),
            len: n,
        })?;
        self.buf[..2].copy_from_slice(&len.to_le_bytes());
        self.w.write_all(&self.buf)?;
        Ok(())
    }

    /// Defines `M`'s format and those of the messages nested in it (definitions only).
    pub fn define<M: Message>(&mut self) -> Result<(), UlogError> {
        self.define_as::<M>(M::NAME)
    }

    /// Defines `M`'s fields under another topic's name (PX4 logs one
    /// message type as several topics: `vehicle_attitude_groundtruth`).
    pub fn define_as<M: Message>(&mut self, name: &str) -> Result<(), UlogError> {
        if self.topics > 0 {
            return Err(UlogError::DefinitionsClosed(name.to_string()));
        }
        let mut formats = Vec::new();
        M::formats(&mut formats);
        // The last is M's own (nested ones come first).
        if let Some(own) = formats.last_mut() {
            *own = format!("{name}{}", &own[M::NAME.len()..]);
        }
        for f in formats {
            let name = f.split(':').next().unwrap_or_default().to_string();
            if !self.defined.contains(&name) {
                self.emit(b'F', &name, f.as_bytes())?;
                self.defined.push(name);
            }
        }
        Ok(())
    }

    /// An information item: a string (`char[len] key`).
    pub fn info_str(&mut self, key: &str, value: &str) -> Result<(), UlogError> {
        let key = format!("char[{}] {key}", value.len());
        self.key_value(b'I', &key, value.as_bytes())
    }

    /// An information item: a 32-bit unsigned number (`uint32_t key`).
    pub fn info_u32(&mut self, key: &str, value: u32) -> Result<(), UlogError> {
        self.key_value(b'I', &format!("uint32_t {key}"), &value.to_le_bytes())
    }

    /// A parameter's value: in the definitions its initial value, in the
    /// data section a change (at the time of the data before it).
    pub fn param(&mut self, name: &str, value: Value) -> Result<(), UlogError> {
        let (key, bytes) = match value {
            Value::Int(v) => (format!("int32_t {name}"), v.to_le_bytes()),
            Value::Float(v) => (format!("float {name}"), v.to_le_bytes()),
        };
        self.key_value(b'P', &key, &bytes)
    }

    fn key_value(&mut self, kind: u8, key: &str, value: &[u8]) -> Result<(), UlogError> {
        let key_len = u8::try_from(key.len()).map_err(|_| UlogError::TooLong {
            what: format!("the key {key}"),
            len: key.len(),
        })?;
        let mut payload = Vec::with_capacity(1 + key.len() + value.len());
        payload.push(key_len);
        payload.extend_from_slice(key.as_bytes());
        payload.extend_from_slice(value);
        self.emit(kind, key, &payload)
    }

    /// Subscribes to `M` as instance `multi_id`; the first subscription
    /// ends the definitions.
    pub fn subscribe<M: Message>(&mut self, multi_id: u8) -> Result<Topic<M>, UlogError> {
        self.subscribe_as::<M>(M::NAME, multi_id)
    }

    /// Subscribes to the topic `name`, defined by [`Writer::define_as`] with `M`'s fields.
    pub fn subscribe_as<M: Message>(
        &mut self,
        name: &str,
        multi_id: u8,
    ) -> Result<Topic<M>, UlogError> {
        if !self.defined.iter().any(|d| d == name) {
            return Err(UlogError::Undefined(name.to_string()));
        }
        let id = self.topics;
        self.topics = id.checked_add(1).ok_or_else(|| UlogError::TooLong {
            what: "the list of subscriptions".to_string(),
            len: usize::from(id) + 1,
        })?;
        let mut payload = vec![multi_id];
        payload.extend_from_slice(&id.to_le_bytes());
        payload.extend_from_slice(name.as_bytes());
        self.emit(b'A', name, &payload)?;
        Ok(Topic {
            id,
            kind: PhantomData,
        })
    }

    /// One sample of a subscribed message (its timestamp in its first field).
    pub fn write<M: Message>(&mut self, topic: &Topic<M>, m: &M) -> Result<(), UlogError> {
        // Encoded into the writer's own buffer: no allocation per sample.
        self.buf.clear();
        self.buf.extend_from_slice(&[0, 0, b'D']);
        self.buf.extend_from_slice(&topic.id.to_le_bytes());
        m.put(&mut self.buf);
        self.send(M::NAME)
    }

    /// A logged string at time `t_us`, us (cut to what one message holds).
    pub fn log(&mut self, level: Level, t_us: u64, text: &str) -> Result<(), UlogError> {
        let mut payload = vec![level.byte()];
        payload.extend_from_slice(&t_us.to_le_bytes());
        let room = usize::from(u16::MAX) - payload.len();
        let mut end = text.len().min(room);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        payload.extend_from_slice(&text.as_bytes()[..end]);
        self.emit(b'L', "a logged string", &payload)
    }

    /// A sync marker (lets a reader find its way again after corruption).
    pub fn sync(&mut self) -> Result<(), UlogError> {
        self.emit(b'S', "a sync", &SYNC)
    }

    /// A dropout: `ms` of data were lost here.
    pub fn dropout(&mut self, ms: u16) -> Result<(), UlogError> {
        self.emit(b'O', "a dropout", &ms.to_le_bytes())
    }

    /// Pushes what was written to the file.
    pub fn flush(&mut self) -> Result<(), UlogError> {
        Ok(self.w.flush()?)
    }

    /// The underlying writer (for tests).
    pub fn into_inner(self) -> W {
        self.w
    }
}

#[cfg(test)]
mod tests;
