//! Engine values to ABI views (no copy) and ABI values to engine values (one copy).

use std::sync::Arc;

use tines_abi as abi;
use tines_engine::value::pose_from_parts;
use tines_engine::{Tensor, TensorData, Value};

/// A view of `v` for the plugin. Strings, tensors and shapes point into `v`; lists need
/// an array of views, which is kept in `scratch` until the call returns.
pub(crate) fn value_to_abi(
    v: &Value,
    scratch: &mut Vec<Box<[abi::tines_value]>>,
) -> abi::tines_value {
    let mut out = abi::tines_value::zeroed();
    match v {
        Value::Bool(b) => {
            out.ty = abi::TINES_TYPE_BOOL;
            out.as_.b = *b;
        }
        Value::Int(i) => {
            out.ty = abi::TINES_TYPE_INT;
            out.as_.i = *i;
        }
        Value::Float(f) => {
            out.ty = abi::TINES_TYPE_FLOAT;
            out.as_.f = *f;
        }
        Value::String(s) => {
            out.ty = abi::TINES_TYPE_STRING;
            out.as_.s = abi::tines_str::borrow(s);
        }
        Value::Pose(p) => {
            let t = p.translation.vector;
            let q = p.rotation.quaternion();
            out.ty = abi::TINES_TYPE_POSE;
            out.as_.pose = abi::tines_pose {
                position: [t.x, t.y, t.z],
                orientation: [q.i, q.j, q.k, q.w],
            };
        }
        Value::Tensor(t) => {
            let (dtype, data, len) = match &t.data {
                TensorData::F32(d) => (abi::TINES_DTYPE_F32, d.as_ptr().cast(), d.len()),
                TensorData::U8(d) => (abi::TINES_DTYPE_U8, d.as_ptr().cast(), d.len()),
            };
            out.ty = abi::TINES_TYPE_TENSOR;
            out.as_.tensor = abi::tines_tensor {
                dtype,
                shape: t.shape.as_ptr(),
                ndim: t.shape.len(),
                data,
                len,
            };
        }
        Value::List(items) => {
            let arr: Box<[abi::tines_value]> =
                items.iter().map(|i| value_to_abi(i, scratch)).collect();
            out.ty = abi::TINES_TYPE_LIST;
            out.as_.list = abi::tines_list {
                items: arr.as_ptr(),
                len: arr.len(),
            };
            scratch.push(arr);
        }
    }
    out
}

/// Copies a plugin's value into an engine value, checking what can be checked.
///
/// # Safety
/// `v` must be a valid value whose pointers are readable for the call.
pub(crate) unsafe fn value_from_abi(v: &abi::tines_value) -> Result<Value, String> {
    // SAFETY: the caller's contract: the value (and what it points at) was handed over by a plugin
    // and stays valid for the call; `ty` says which union member is live.
    unsafe {
        Ok(match v.ty {
            // Read as a byte: a C plugin may leave any value in it, and a Rust bool must be
            // 0 or 1.
            abi::TINES_TYPE_BOOL => Value::Bool(std::ptr::addr_of!(v.as_).cast::<u8>().read() != 0),
            abi::TINES_TYPE_INT => Value::Int(v.as_.i),
            abi::TINES_TYPE_FLOAT => Value::Float(v.as_.f),
            abi::TINES_TYPE_STRING => {
                if v.as_.s.ptr.is_null() && v.as_.s.len > 0 {
                    return Err(format!("string is NULL with length {}", v.as_.s.len));
                }
                let s = std::str::from_utf8(v.as_.s.as_bytes())
                    .map_err(|_| "string is not UTF-8".to_string())?;
                Value::string(s)
            }
            abi::TINES_TYPE_POSE => {
                let p = v.as_.pose;
                Value::Pose(pose_from_parts(p.position, p.orientation)?)
            }
            abi::TINES_TYPE_TENSOR => {
                let t = v.as_.tensor;
                if t.ndim > 0 && t.shape.is_null() {
                    return Err(format!("tensor shape is NULL with {} dimensions", t.ndim));
                }
                let shape: Vec<usize> = if t.ndim == 0 {
                    vec![]
                } else {
                    std::slice::from_raw_parts(t.shape, t.ndim).to_vec()
                };
                if t.len > 0 && t.data.is_null() {
                    return Err("tensor data is NULL".into());
                }
                let tensor = match t.dtype {
                    abi::TINES_DTYPE_F32 => Tensor::f32(
                        shape,
                        if t.len == 0 {
                            vec![]
                        } else {
                            std::slice::from_raw_parts(t.data as *const f32, t.len).to_vec()
                        },
                    )?,
                    abi::TINES_DTYPE_U8 => Tensor::u8(
                        shape,
                        if t.len == 0 {
                            vec![]
                        } else {
                            std::slice::from_raw_parts(t.data as *const u8, t.len).to_vec()
                        },
                    )?,
                    other => return Err(format!("unknown tensor dtype code {other}")),
                };
                Value::Tensor(Arc::new(tensor))
            }
            abi::TINES_TYPE_LIST => {
                let l = v.as_.list;
                if l.len > 0 && l.items.is_null() {
                    return Err(format!("list items are NULL with length {}", l.len));
                }
                let items = if l.len == 0 {
                    &[][..]
                } else {
                    std::slice::from_raw_parts(l.items, l.len)
                };
                Value::List(Arc::new(
                    items
                        .iter()
                        .map(|i| value_from_abi(i))
                        .collect::<Result<_, _>>()?,
                ))
            }
            other => return Err(format!("unknown value type code {other}")),
        })
    }
}
