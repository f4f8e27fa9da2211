//! An ONNX model's signature (graph inputs and outputs with element types and shapes, and
//! its metadata) read straight from the file's protobuf, without ONNX Runtime: checking a
//! model's contract this way costs microseconds, against tens of milliseconds to load the
//! runtime and build a session, so `tines validate` checks trees without either.
//!
//! Only the fields the contract needs are decoded (onnx.proto: ModelProto.graph = 7,
//! metadata_props = 14; GraphProto.initializer = 5, input = 11, output = 12;
//! ValueInfoProto.name = 1, type = 2; TypeProto.tensor_type = 1; Tensor.elem_type = 1,
//! shape = 2; TensorShapeProto.dim = 1; Dimension.dim_value = 1, dim_param = 2;
//! TensorProto.name = 8; StringStringEntryProto.key = 1, value = 2). Everything else is
//! skipped by its wire type, so files from any exporter read alike.

use std::collections::HashSet;

/// ONNX's element type number for float32 (TensorProto.DataType.FLOAT).
pub const FLOAT: i32 = 1;

/// An element type's name, as ONNX Runtime's messages give it.
pub fn elem_name(t: i32) -> String {
    let name = match t {
        1 => "Float32",
        2 => "Uint8",
        3 => "Int8",
        4 => "Uint16",
        5 => "Int16",
        6 => "Int32",
        7 => "Int64",
        8 => "String",
        9 => "Bool",
        10 => "Float16",
        11 => "Float64",
        12 => "Uint32",
        13 => "Uint64",
        16 => "Bfloat16",
        _ => return format!("element type {t}"),
    };
    name.into()
}

/// One graph input or output.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tensor {
    pub name: String,
    /// TensorProto.DataType; 0 when the value is not a tensor or says nothing.
    pub elem_type: i32,
    /// Sizes as ONNX Runtime reports them: -1 for a symbolic or unknown axis. `None`
    /// when the file gives no shape.
    pub shape: Option<Vec<i64>>,
}

/// What a model file declares.
#[derive(Clone, Debug, Default)]
pub struct Signature {
    /// The inputs a caller feeds (initializers listed as inputs are left out, as ONNX
    /// Runtime does).
    pub inputs: Vec<Tensor>,
    pub outputs: Vec<Tensor>,
    pub metadata: Vec<(String, String)>,
}

/// A protobuf message being read: its bytes and a cursor.
struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

/// A field's payload.
enum Field<'a> {
    Varint(u64),
    Bytes(&'a [u8]),
    Other,
}

impl<'a> Reader<'a> {
    fn new(buf: &'a [u8]) -> Self {
        Reader { buf, at: 0 }
    }

    fn varint(&mut self) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = *self.buf.get(self.at).ok_or("truncated varint")?;
            self.at += 1;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err("varint longer than 10 bytes".into())
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or("a field runs past the end of its message (truncated file?)")?;
        let s = &self.buf[self.at..end];
        self.at = end;
        Ok(s)
    }

    /// The next (field number, payload), or `None` at the end of the message.
    fn next(&mut self) -> Result<Option<(u64, Field<'a>)>, String> {
        if self.at >= self.buf.len() {
            return Ok(None);
        }
        let key = self.varint()?;
        let field = key >> 3;
        let payload = match key & 7 {
            0 => Field::Varint(self.varint()?),
            1 => {
                self.take(8)?;
                Field::Other
            }
            2 => {
                let n = usize::try_from(self.varint()?).map_err(|_| "length too large")?;
                Field::Bytes(self.take(n)?)
            }
            5 => {
                self.take(4)?;
                Field::Other
            }
            w => {
                return Err(format!(
                    "unsupported protobuf wire type {w} (not an ONNX file?)"
                ))
            }
        };
        Ok(Some((field, payload)))
    }
}

fn text(b: &[u8]) -> Result<String, String> {
    String::from_utf8(b.to_vec()).map_err(|_| "a name is not UTF-8".to_string())
}

fn value_info(b: &[u8]) -> Result<Tensor, String> {
    let mut t = Tensor {
        name: String::new(),
        elem_type: 0,
        shape: None,
    };
    let mut r = Reader::new(b);
    while let Some((f, p)) = r.next()? {
        match (f, p) {
            (1, Field::Bytes(n)) => t.name = text(n)?,
            (2, Field::Bytes(ty)) => {
                let mut r = Reader::new(ty);
                while let Some((f, p)) = r.next()? {
                    if let (1, Field::Bytes(tensor)) = (f, p) {
                        tensor_type(tensor, &mut t)?;
                    }
                }
            }
            _ => {}
        }
    }
    Ok(t)
}

fn tensor_type(b: &[u8], t: &mut Tensor) -> Result<(), String> {
    let mut r = Reader::new(b);
    while let Some((f, p)) = r.next()? {
        match (f, p) {
            (1, Field::Varint(e)) => t.elem_type = e as i32,
            (2, Field::Bytes(shape)) => {
                let mut dims = Vec::new();
                let mut r = Reader::new(shape);
                while let Some((f, p)) = r.next()? {
                    if let (1, Field::Bytes(dim)) = (f, p) {
                        let mut size = -1;
                        let mut r = Reader::new(dim);
                        while let Some((f, p)) = r.next()? {
                            if let (1, Field::Varint(v)) = (f, p) {
                                size = v as i64;
                            }
                        }
                        dims.push(size);
                    }
                }
                t.shape = Some(dims);
            }
            _ => {}
        }
    }
    Ok(())
}

/// Reads the signature of the model in `bytes` (the whole file).
pub fn read(bytes: &[u8]) -> Result<Signature, String> {
    let mut sig = Signature::default();
    let mut graph = None;
    let mut r = Reader::new(bytes);
    while let Some((f, p)) = r.next()? {
        match (f, p) {
            (7, Field::Bytes(g)) => graph = Some(g),
            (14, Field::Bytes(entry)) => {
                let (mut k, mut v) = (String::new(), String::new());
                let mut r = Reader::new(entry);
                while let Some((f, p)) = r.next()? {
                    match (f, p) {
                        (1, Field::Bytes(b)) => k = text(b)?,
                        (2, Field::Bytes(b)) => v = text(b)?,
                        _ => {}
                    }
                }
                sig.metadata.push((k, v));
            }
            _ => {}
        }
    }
    let graph = graph.ok_or("no graph (not an ONNX model file?)")?;
    let mut initializers = HashSet::new();
    let mut inputs = Vec::new();
    let mut r = Reader::new(graph);
    while let Some((f, p)) = r.next()? {
        match (f, p) {
            (5, Field::Bytes(init)) => {
                let mut r = Reader::new(init);
                while let Some((f, p)) = r.next()? {
                    if let (8, Field::Bytes(n)) = (f, p) {
                        initializers.insert(text(n)?);
                    }
                }
            }
            (11, Field::Bytes(v)) => inputs.push(value_info(v)?),
            (12, Field::Bytes(v)) => sig.outputs.push(value_info(v)?),
            _ => {}
        }
    }
    sig.inputs = inputs
        .into_iter()
        .filter(|i| !initializers.contains(&i.name))
        .collect();
    Ok(sig)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_and_foreign_bytes_are_errors_not_panics() {
        let model = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/test/hapticvis_tiny.onnx"
        ))
        .unwrap();
        assert!(read(&model).is_ok());
        for cut in [1, 7, 100, model.len() / 2, model.len() - 1] {
            // Some cuts land on a field boundary and parse; none may panic.
            let _ = read(&model[..cut]);
        }
        assert!(read(b"").is_err());
        assert!(read(b"not an onnx file at all\x07\x07").is_err());
        assert!(read(&[0xff; 16]).is_err());
    }
}
