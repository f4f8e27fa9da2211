//! The protocol between the host and a plugin's process: length-prefixed frames over
//! the child's stdin and stdout, little-endian integers, strings as length and bytes,
//! and values whose tensor data lies in the shared region (only offsets cross the pipe).
//!
//! Requests (host to child) and replies (child to host), one reply per request except
//! `DESTROY`:
//!
//! | request | fields                                        | reply                       |
//! |---------|-----------------------------------------------|-----------------------------|
//! | LOAD    | plugin path                                   | LOADED (specs) or ERROR     |
//! | CREATE  | id, node type index, path, base dir, literals | CREATED or ERROR            |
//! | TICK    | id, now, output offset, inputs                | DONE (status, outputs)      |
//! | HALT    | id, now, output offset, inputs                | DONE                        |
//! | DESTROY | id                                            | none                        |
//! | CREATE_SERVICE | id, service type index, name, config JSON, base dir, start | CREATED or ERROR |
//! | DESTROY_SERVICE | id                                   | none                        |
//!
//! Calls into a provided service's functions do not use this pipe: they go over a pipe
//! pair of their own (see `services`), so that they are answered while a tick hangs.
//!
//! Every reply starts with the log records the plugin emitted since the last reply.

use std::io::{Read, Write};

use tines_abi as abi;
use tines_value::c::{self as convert, ValueRef};

use super::shm::Shm;

pub(crate) const LOAD: u8 = 1;
pub(crate) const CREATE: u8 = 2;
pub(crate) const TICK: u8 = 3;
pub(crate) const HALT: u8 = 4;
pub(crate) const DESTROY: u8 = 5;
pub(crate) const CREATE_SERVICE: u8 = 6;
pub(crate) const DESTROY_SERVICE: u8 = 7;

pub(crate) const LOADED: u8 = 1;
pub(crate) const ERROR: u8 = 2;
pub(crate) const CREATED: u8 = 3;
pub(crate) const DONE: u8 = 4;

/// Longest frame either side accepts; tensors do not count, they are in shared memory.
const MAX_FRAME: usize = 256 << 20;
/// Tensor data is placed at offsets aligned to this.
const ALIGN: usize = 64;

pub(crate) fn write_frame(w: &mut impl Write, body: &[u8]) -> std::io::Result<()> {
    let mut frame = Vec::with_capacity(body.len() + 4);
    frame.extend_from_slice(&(body.len() as u32).to_le_bytes());
    frame.extend_from_slice(body);
    w.write_all(&frame)?;
    w.flush()
}

pub(crate) fn read_frame(r: &mut impl Read) -> std::io::Result<Vec<u8>> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len)?;
    let len = frame_len(len)?;
    let mut body = vec![0u8; len];
    r.read_exact(&mut body)?;
    Ok(body)
}

pub(crate) fn frame_len(prefix: [u8; 4]) -> std::io::Result<usize> {
    let len = u32::from_le_bytes(prefix) as usize;
    if len > MAX_FRAME {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("a frame of {len} bytes, more than {MAX_FRAME}"),
        ));
    }
    Ok(len)
}

/// A message being written.
pub(crate) struct Out {
    pub buf: Vec<u8>,
}

impl Out {
    pub fn new(tag: u8) -> Out {
        Out { buf: vec![tag] }
    }

    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn str(&mut self, s: &str) -> &mut Self {
        self.bytes(s.as_bytes())
    }

    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
        self
    }

    /// No value (an unbound port, an entry not yet written).
    pub fn none(&mut self) -> &mut Self {
        self.u8(0)
    }

    /// A value; tensor data is copied into `shm` at `*cursor`, which moves past it.
    ///
    /// # Safety
    /// As [`convert::view`]: `v` and what it points at must be readable for the call (it
    /// is checked as the host checks any plugin's value).
    pub unsafe fn value(
        &mut self,
        v: &abi::tines_value,
        shm: &Shm,
        cursor: &mut usize,
    ) -> Result<(), String> {
        // SAFETY: the caller's contract, passed on.
        let v = unsafe { convert::view(v) }?;
        self.value_ref(v, shm, cursor)
    }

    /// A value already viewed (and so checked); tensor data goes to `shm` as for [`Out::value`].
    pub fn value_ref(
        &mut self,
        v: ValueRef<'_>,
        shm: &Shm,
        cursor: &mut usize,
    ) -> Result<(), String> {
        match v {
            ValueRef::Bool(b) => {
                self.u8(1).u8(b as u8);
            }
            ValueRef::Int(i) => {
                self.u8(2).u64(i as u64);
            }
            ValueRef::Float(f) => {
                self.u8(3).f64(f);
            }
            ValueRef::Str(s) => {
                self.u8(4).str(s);
            }
            ValueRef::Pose(p) => {
                let p = convert::pose_to_c(&p);
                self.u8(5);
                for x in p.position.iter().chain(p.orientation.iter()) {
                    self.f64(*x);
                }
            }
            ValueRef::Tensor(t) => {
                let bytes = t.as_bytes();
                let offset = cursor.div_ceil(ALIGN) * ALIGN;
                shm.ensure(offset + bytes.len())?;
                if !bytes.is_empty() {
                    // SAFETY: `ensure` grew the region to hold `[offset, offset + len)`, and
                    // the tensor's bytes, a view of the plugin's memory, do not overlap it.
                    unsafe {
                        std::ptr::copy_nonoverlapping(bytes.as_ptr(), shm.ptr(offset), bytes.len())
                    };
                }
                *cursor = offset + bytes.len();
                let raw = t.raw();
                self.u8(6).u32(raw.dtype).u32(t.shape().len() as u32);
                for d in t.shape() {
                    self.u64(*d as u64);
                }
                self.u64(offset as u64).u64(t.len() as u64);
            }
            ValueRef::List(l) => {
                self.u8(7).u32(l.len() as u32);
                for item in l.iter() {
                    self.value_ref(item?, shm, cursor)?;
                }
            }
        }
        Ok(())
    }
}

/// Storage behind decoded values: the views point into it (and into the shared region)
/// until it is dropped.
#[derive(Default)]
pub(crate) struct Arena {
    bytes: Vec<Box<[u8]>>,
    shapes: Vec<Box<[usize]>>,
    lists: Vec<Box<[abi::tines_value]>>,
}

/// A message being read.
pub(crate) struct In<'a> {
    b: &'a [u8],
    at: usize,
}

fn short() -> String {
    "message ends early".into()
}

impl<'a> In<'a> {
    pub fn new(b: &'a [u8]) -> Self {
        In { b, at: 0 }
    }

    /// How many bytes have been read.
    pub fn at(&self) -> usize {
        self.at
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).ok_or_else(short)?;
        let s = self.b.get(self.at..end).ok_or_else(short)?;
        self.at = end;
        Ok(s)
    }

    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().map_err(|_| short())?,
        ))
    }

    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().map_err(|_| short())?,
        ))
    }

    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }

    pub fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = self.u32()? as usize;
        self.take(n)
    }

    pub fn str(&mut self) -> Result<String, String> {
        String::from_utf8(self.bytes()?.to_vec()).map_err(|_| "string is not UTF-8".into())
    }

    /// A value as an ABI view into `arena` and `shm`; `None` for no value.
    pub fn value(
        &mut self,
        shm: &Shm,
        arena: &mut Arena,
    ) -> Result<Option<abi::tines_value>, String> {
        let mut out = abi::tines_value::zeroed();
        match self.u8()? {
            0 => return Ok(None),
            1 => {
                out.ty = abi::TINES_TYPE_BOOL;
                out.as_.b = self.u8()? != 0;
            }
            2 => {
                out.ty = abi::TINES_TYPE_INT;
                out.as_.i = self.u64()? as i64;
            }
            3 => {
                out.ty = abi::TINES_TYPE_FLOAT;
                out.as_.f = self.f64()?;
            }
            4 => {
                let b: Box<[u8]> = self.bytes()?.into();
                out.ty = abi::TINES_TYPE_STRING;
                out.as_.s = abi::tines_str {
                    ptr: b.as_ptr(),
                    len: b.len(),
                };
                arena.bytes.push(b);
            }
            5 => {
                let mut x = [0f64; 7];
                for v in &mut x {
                    *v = self.f64()?;
                }
                out.ty = abi::TINES_TYPE_POSE;
                out.as_.pose = abi::tines_pose {
                    position: [x[0], x[1], x[2]],
                    orientation: [x[3], x[4], x[5], x[6]],
                };
            }
            6 => {
                let dtype = self.u32()?;
                let ndim = self.u32()? as usize;
                if ndim > 64 {
                    return Err(format!("tensor of {ndim} dimensions"));
                }
                let shape: Box<[usize]> = (0..ndim)
                    .map(|_| self.u64().map(|d| d as usize))
                    .collect::<Result<_, _>>()?;
                let offset = self.u64()? as usize;
                let len = self.u64()? as usize;
                let elem = if dtype == abi::TINES_DTYPE_F32 { 4 } else { 1 };
                shm.check(offset, len.checked_mul(elem).ok_or("tensor too long")?)?;
                out.ty = abi::TINES_TYPE_TENSOR;
                out.as_.tensor = abi::tines_tensor {
                    dtype,
                    shape: shape.as_ptr(),
                    ndim,
                    data: shm.ptr(offset).cast_const().cast(),
                    len,
                };
                arena.shapes.push(shape);
            }
            7 => {
                let n = self.u32()? as usize;
                let items: Box<[abi::tines_value]> = (0..n)
                    .map(|_| {
                        self.value(shm, arena)?
                            .ok_or_else(|| "a list item is missing".to_string())
                    })
                    .collect::<Result<_, _>>()?;
                out.ty = abi::TINES_TYPE_LIST;
                out.as_.list = abi::tines_list {
                    items: items.as_ptr(),
                    len: items.len(),
                };
                arena.lists.push(items);
            }
            other => return Err(format!("unknown value tag {other}")),
        }
        Ok(Some(out))
    }
}

/// Set in a [`LogRecord`]'s `level` when it is a typed event (`host->event`): its
/// `message` is the event's name and `fields` the JSON object of its fields.
pub(crate) const TYPED_EVENT: u32 = 1 << 16;

/// One log record the plugin emitted, carried back with the next reply.
pub(crate) struct LogRecord {
    pub level: u32,
    pub target: String,
    pub message: String,
    pub fields: String,
}
