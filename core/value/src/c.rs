//! The one converter between the value model and the plugin ABI's C form (`tines_value`,
//! `tines_plugin.h`), used by the host and the SDK alike:
//!
//! - [`to_c`]: a C view of a [`Value`], no copy: strings, tensors and shapes point into the
//!   value; a list needs an array of item views, kept in a [`Scratch`] until the call that
//!   reads the view returns. The host hands inputs and literals to plugins this way, the SDK
//!   its outputs and port defaults.
//! - [`view`]: a [`ValueRef`] of a C value, read in place and checked (NULL pointers, UTF-8,
//!   tensor dtype, shape and alignment, list depth): how the SDK reads its inputs without
//!   copying an image.
//! - [`from_c`]: an owned [`Value`] copied out of a C value, checked as [`view`] checks: what
//!   the host keeps of a plugin's output or default.
//!
//! Type and status codes convert with [`ValueType::to_c`], [`ValueType::from_c`],
//! [`Status::to_c`] and [`Status::from_c`].

use std::marker::PhantomData;
use std::sync::Arc;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use tines_abi as abi;

use crate::{pose_from_parts, Status, Tensor, TensorData, Value, ValueType};

/// Arrays of list-item views that C views of lists point into: keep it alive until the call
/// that reads the views returns.
pub type Scratch = Vec<Box<[abi::tines_value]>>;

/// How deep lists may nest in a value read from C: a list that contains itself, which a
/// broken plugin can build, would otherwise be followed for ever.
pub const MAX_DEPTH: usize = 64;

impl ValueType {
    /// The ABI's code for this type.
    pub fn to_c(self) -> abi::tines_type {
        match self {
            ValueType::Bool => abi::TINES_TYPE_BOOL,
            ValueType::Int => abi::TINES_TYPE_INT,
            ValueType::Float => abi::TINES_TYPE_FLOAT,
            ValueType::String => abi::TINES_TYPE_STRING,
            ValueType::Pose => abi::TINES_TYPE_POSE,
            ValueType::Tensor => abi::TINES_TYPE_TENSOR,
            ValueType::List => abi::TINES_TYPE_LIST,
            ValueType::Any => abi::TINES_TYPE_ANY,
        }
    }

    /// The type an ABI code names; `None` for a code this build does not know.
    pub fn from_c(code: abi::tines_type) -> Option<ValueType> {
        Some(match code {
            abi::TINES_TYPE_BOOL => ValueType::Bool,
            abi::TINES_TYPE_INT => ValueType::Int,
            abi::TINES_TYPE_FLOAT => ValueType::Float,
            abi::TINES_TYPE_STRING => ValueType::String,
            abi::TINES_TYPE_POSE => ValueType::Pose,
            abi::TINES_TYPE_TENSOR => ValueType::Tensor,
            abi::TINES_TYPE_LIST => ValueType::List,
            abi::TINES_TYPE_ANY => ValueType::Any,
            _ => return None,
        })
    }
}

impl Status {
    /// The ABI's code for this status.
    pub fn to_c(self) -> abi::tines_status {
        match self {
            Status::Success => abi::TINES_SUCCESS,
            Status::Failure => abi::TINES_FAILURE,
            Status::Running => abi::TINES_RUNNING,
            Status::Skipped => abi::TINES_SKIPPED,
        }
    }

    /// The status an ABI code names; `None` for a code this build does not know.
    pub fn from_c(code: abi::tines_status) -> Option<Status> {
        Some(match code {
            abi::TINES_SUCCESS => Status::Success,
            abi::TINES_FAILURE => Status::Failure,
            abi::TINES_RUNNING => Status::Running,
            abi::TINES_SKIPPED => Status::Skipped,
            _ => return None,
        })
    }
}

/// A pose in the ABI's layout: position, then the quaternion as (x, y, z, w).
pub fn pose_to_c(p: &Isometry3<f64>) -> abi::tines_pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    abi::tines_pose {
        position: [t.x, t.y, t.z],
        orientation: [q.i, q.j, q.k, q.w],
    }
}

/// A pose from the ABI's layout, its quaternion normalised without a check: for poses a
/// service already validated. Values use [`pose_from_parts`], which refuses a zero
/// quaternion.
pub fn pose_from_c(p: &abi::tines_pose) -> Isometry3<f64> {
    let [x, y, z, w] = p.orientation;
    Isometry3::from_parts(
        Translation3::new(p.position[0], p.position[1], p.position[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// The C view of a tensor: shape and data point into `t`.
pub fn tensor_to_c(t: &Tensor) -> abi::tines_tensor {
    let (dtype, data, len) = match &t.data {
        TensorData::F32(d) => (abi::TINES_DTYPE_F32, d.as_ptr().cast(), d.len()),
        TensorData::U8(d) => (abi::TINES_DTYPE_U8, d.as_ptr().cast(), d.len()),
    };
    abi::tines_tensor {
        dtype,
        shape: t.shape.as_ptr(),
        ndim: t.shape.len(),
        data,
        len,
    }
}

/// A C view of `v`, valid while `v` and `scratch` are neither dropped nor changed: strings,
/// tensors and shapes point into `v`, a list's item views into an array pushed on `scratch`.
pub fn to_c(v: &Value, scratch: &mut Scratch) -> abi::tines_value {
    let mut out = abi::tines_value::zeroed();
    out.ty = v.ty().to_c();
    match v {
        Value::Bool(b) => out.as_.b = *b,
        Value::Int(i) => out.as_.i = *i,
        Value::Float(f) => out.as_.f = *f,
        Value::String(s) => out.as_.s = abi::tines_str::borrow(s),
        Value::Pose(p) => out.as_.pose = pose_to_c(p),
        Value::Tensor(t) => out.as_.tensor = tensor_to_c(t),
        Value::List(items) => {
            let arr: Box<[abi::tines_value]> = items.iter().map(|i| to_c(i, scratch)).collect();
            out.as_.list = abi::tines_list {
                items: arr.as_ptr(),
                len: arr.len(),
            };
            // Moving the box moves only its pointer: the items stay where `out` points.
            scratch.push(arr);
        }
    }
    out
}

/// An owned copy of a C value, checked as [`view`] checks it.
///
/// # Safety
/// As [`view`]: `v` and what it points at must be readable for the call.
pub unsafe fn from_c(v: &abi::tines_value) -> Result<Value, String> {
    // SAFETY: the caller's contract, passed on.
    unsafe { view(v) }?.to_value()
}

/// A view of a C value, read in place for `'a`. Checks what can be checked without
/// trusting the pointers further than the contract: a known type code, no NULL pointer
/// with a length, UTF-8 strings, a known tensor dtype, a shape that holds exactly the
/// data's length, aligned shape and data, a pose whose quaternion has a direction.
///
/// # Safety
/// `v` and everything it points at (string bytes, tensor shape and data, list items,
/// recursively) must be readable, as its lengths say, and unchanged for `'a`.
pub unsafe fn view<'a>(v: &abi::tines_value) -> Result<ValueRef<'a>, String> {
    // SAFETY: the caller's contract, passed on.
    unsafe { view_at(v, 0) }
}

/// # Safety
/// As [`view`].
unsafe fn view_at<'a>(v: &abi::tines_value, depth: usize) -> Result<ValueRef<'a>, String> {
    // SAFETY: the caller's contract: `v` is readable and `ty` says which union member is
    // live (an unknown code reads nothing); each pointer is checked for NULL against its
    // length before a slice is made of it, and tensors are checked by `TensorView::checked`.
    unsafe {
        Ok(match v.ty {
            // Read as a byte: a C plugin may leave any value in it, and a Rust bool must be
            // 0 or 1.
            abi::TINES_TYPE_BOOL => {
                ValueRef::Bool(std::ptr::addr_of!(v.as_).cast::<u8>().read() != 0)
            }
            abi::TINES_TYPE_INT => ValueRef::Int(v.as_.i),
            abi::TINES_TYPE_FLOAT => ValueRef::Float(v.as_.f),
            abi::TINES_TYPE_STRING => {
                let s = v.as_.s;
                if s.ptr.is_null() && s.len > 0 {
                    return Err(format!("string is NULL with length {}", s.len));
                }
                ValueRef::Str(std::str::from_utf8(s.as_bytes()).map_err(|_| "string is not UTF-8")?)
            }
            abi::TINES_TYPE_POSE => {
                let p = v.as_.pose;
                ValueRef::Pose(pose_from_parts(p.position, p.orientation)?)
            }
            abi::TINES_TYPE_TENSOR => ValueRef::Tensor(TensorView::checked(v.as_.tensor)?),
            abi::TINES_TYPE_LIST => {
                let l = v.as_.list;
                if l.len > 0 && l.items.is_null() {
                    return Err(format!("list items are NULL with length {}", l.len));
                }
                if depth >= MAX_DEPTH {
                    return Err(format!("lists nested more than {MAX_DEPTH} deep"));
                }
                let items = if l.len == 0 {
                    &[][..]
                } else {
                    std::slice::from_raw_parts(l.items, l.len)
                };
                ValueRef::List(ListView {
                    items,
                    depth: depth + 1,
                })
            }
            other => return Err(format!("unknown value type code {other}")),
        })
    }
}

/// A value read in place from its C form, borrowed for `'a`: no string, tensor or list is
/// copied. Made by [`view`].
#[derive(Clone, Copy, Debug)]
pub enum ValueRef<'a> {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(&'a str),
    Pose(Isometry3<f64>),
    Tensor(TensorView<'a>),
    List(ListView<'a>),
}

impl<'a> ValueRef<'a> {
    pub fn ty(&self) -> ValueType {
        match self {
            ValueRef::Bool(_) => ValueType::Bool,
            ValueRef::Int(_) => ValueType::Int,
            ValueRef::Float(_) => ValueType::Float,
            ValueRef::Str(_) => ValueType::String,
            ValueRef::Pose(_) => ValueType::Pose,
            ValueRef::Tensor(_) => ValueType::Tensor,
            ValueRef::List(_) => ValueType::List,
        }
    }

    /// The name of the type it holds, for messages.
    pub fn type_name(&self) -> &'static str {
        self.ty().name()
    }

    /// Numbers of either kind, as a float.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            ValueRef::Float(f) => Some(f),
            ValueRef::Int(i) => Some(i as f64),
            _ => None,
        }
    }

    /// The items of a list, as views; `None` for another type or a list with a bad item.
    pub fn list_items(&self) -> Option<Vec<ValueRef<'a>>> {
        match self {
            ValueRef::List(l) => l.iter().collect::<Result<_, _>>().ok(),
            _ => None,
        }
    }

    /// An owned copy.
    pub fn to_value(&self) -> Result<Value, String> {
        Ok(match *self {
            ValueRef::Bool(b) => Value::Bool(b),
            ValueRef::Int(i) => Value::Int(i),
            ValueRef::Float(f) => Value::Float(f),
            ValueRef::Str(s) => Value::string(s),
            ValueRef::Pose(p) => Value::Pose(p),
            ValueRef::Tensor(t) => Value::Tensor(Arc::new(t.to_tensor()?)),
            ValueRef::List(l) => Value::List(Arc::new(
                l.iter().map(|i| i?.to_value()).collect::<Result<_, _>>()?,
            )),
        })
    }
}

/// The items of a C list, viewed one by one as they are read.
#[derive(Clone, Copy, Debug)]
pub struct ListView<'a> {
    items: &'a [abi::tines_value],
    /// How deep this list sits, for [`MAX_DEPTH`].
    depth: usize,
}

impl<'a> ListView<'a> {
    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Item `i`, checked as [`view`] checks; `None` past the end.
    pub fn get(&self, i: usize) -> Option<Result<ValueRef<'a>, String>> {
        let depth = self.depth;
        // SAFETY: the list was made by `view`, whose contract covers its items for `'a`.
        self.items.get(i).map(|v| unsafe { view_at(v, depth) })
    }

    pub fn iter(&self) -> impl Iterator<Item = Result<ValueRef<'a>, String>> + 'a {
        let depth = self.depth;
        // SAFETY: as `get`.
        self.items.iter().map(move |v| unsafe { view_at(v, depth) })
    }
}

/// A tensor read in place, borrowed for `'a`: no copy is made.
#[derive(Clone, Copy, Debug)]
pub struct TensorView<'a> {
    raw: abi::tines_tensor,
    _life: PhantomData<&'a ()>,
}

fn element_size(dtype: abi::tines_dtype) -> Option<usize> {
    match dtype {
        abi::TINES_DTYPE_F32 => Some(std::mem::size_of::<f32>()),
        abi::TINES_DTYPE_U8 => Some(1),
        _ => None,
    }
}

impl<'a> TensorView<'a> {
    /// A view of `raw` without checks, for tensors of a trusted source (a camera frame the
    /// host hands over).
    ///
    /// # Safety
    /// `raw` must describe memory valid and unchanged for `'a`: `ndim` aligned sizes at
    /// `shape` (NULL only when `ndim` is 0), `len` aligned elements of `dtype` at `data` (NULL
    /// only when `len` is 0).
    pub unsafe fn new(raw: abi::tines_tensor) -> Self {
        TensorView {
            raw,
            _life: PhantomData,
        }
    }

    /// A view of `raw` after checking what does not need its memory to be trusted: a known
    /// dtype, no NULL with a length, aligned pointers, a shape that holds `len` elements.
    ///
    /// # Safety
    /// Non-NULL `shape` and `data` must be readable for `ndim` sizes and `len` elements and
    /// unchanged for `'a`.
    pub unsafe fn checked(raw: abi::tines_tensor) -> Result<Self, String> {
        let elem = element_size(raw.dtype)
            .ok_or_else(|| format!("unknown tensor dtype code {}", raw.dtype))?;
        if raw.ndim > 0 && raw.shape.is_null() {
            return Err(format!("tensor shape is NULL with {} dimensions", raw.ndim));
        }
        if raw.len > 0 && raw.data.is_null() {
            return Err("tensor data is NULL".into());
        }
        if !raw.shape.is_aligned() || (raw.len > 0 && !(raw.data as usize).is_multiple_of(elem)) {
            return Err("tensor shape or data is not aligned for its type".into());
        }
        // SAFETY: the caller's contract; the pointers were checked above.
        let view = unsafe { TensorView::new(raw) };
        let n = view
            .shape()
            .iter()
            .try_fold(1usize, |n, d| n.checked_mul(*d))
            .ok_or_else(|| format!("tensor shape {:?} overflows", view.shape()))?;
        if n != raw.len {
            return Err(format!(
                "tensor shape {:?} holds {n} elements but {} were given",
                view.shape(),
                raw.len
            ));
        }
        Ok(view)
    }

    pub fn shape(&self) -> &'a [usize] {
        if self.raw.ndim == 0 {
            &[]
        } else {
            // SAFETY: `new`'s contract: shape holds ndim aligned entries for 'a.
            unsafe { std::slice::from_raw_parts(self.raw.shape, self.raw.ndim) }
        }
    }

    /// How many elements it holds.
    pub fn len(&self) -> usize {
        self.raw.len
    }

    pub fn is_empty(&self) -> bool {
        self.raw.len == 0
    }

    pub fn as_f32(&self) -> Option<&'a [f32]> {
        (self.raw.dtype == abi::TINES_DTYPE_F32).then(|| {
            if self.raw.len == 0 {
                &[][..]
            } else {
                // SAFETY: `new`'s contract: dtype and len describe aligned data valid for 'a.
                unsafe { std::slice::from_raw_parts(self.raw.data.cast::<f32>(), self.raw.len) }
            }
        })
    }

    pub fn as_u8(&self) -> Option<&'a [u8]> {
        (self.raw.dtype == abi::TINES_DTYPE_U8).then(|| {
            if self.raw.len == 0 {
                &[][..]
            } else {
                // SAFETY: as `as_f32`.
                unsafe { std::slice::from_raw_parts(self.raw.data.cast::<u8>(), self.raw.len) }
            }
        })
    }

    /// The data's bytes, whatever its dtype (an unknown dtype gives none).
    pub fn as_bytes(&self) -> &'a [u8] {
        let bytes = element_size(self.raw.dtype).map_or(0, |e| e * self.raw.len);
        if bytes == 0 {
            &[]
        } else {
            // SAFETY: as `as_f32`: `len` elements of `dtype` are `bytes` readable bytes.
            unsafe { std::slice::from_raw_parts(self.raw.data.cast::<u8>(), bytes) }
        }
    }

    /// The C form it views.
    pub fn raw(&self) -> abi::tines_tensor {
        self.raw
    }

    /// An owned copy.
    pub fn to_tensor(&self) -> Result<Tensor, String> {
        let shape = self.shape().to_vec();
        match (self.as_f32(), self.as_u8()) {
            (Some(d), _) => Tensor::f32(shape, d.to_vec()),
            (_, Some(d)) => Tensor::u8(shape, d.to_vec()),
            _ => Err(format!("unknown tensor dtype code {}", self.raw.dtype)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(v: &Value) -> Value {
        let mut scratch = Scratch::new();
        let c = to_c(v, &mut scratch);
        // SAFETY: `c` points into `v` and `scratch`, both alive here.
        unsafe { from_c(&c) }.unwrap()
    }

    #[test]
    fn every_type_survives_the_c_form() {
        let pose = pose_from_parts([0.1, -0.2, 0.3], [0.0, 0.0, 0.6, 0.8]).unwrap();
        let values = [
            Value::Bool(true),
            Value::Int(-7),
            Value::Float(0.17),
            Value::string("plate"),
            Value::Pose(pose),
            Tensor::f32(vec![2, 2], vec![1.0, 2.0, 3.0, 4.0])
                .unwrap()
                .into(),
            Tensor::u8(vec![3], vec![1, 2, 255]).unwrap().into(),
            Value::from(vec![
                Value::Int(1),
                Value::floats(&[0.5, 1.5]),
                Value::from(vec![]),
            ]),
        ];
        for v in &values {
            let back = round_trip(v);
            assert_eq!(back.ty(), v.ty());
            assert_eq!(back.to_string(), v.to_string(), "{v}");
        }
    }

    #[test]
    fn a_view_reads_in_place() {
        let t: Value = Tensor::f32(vec![3], vec![1.0, 2.0, 3.0]).unwrap().into();
        let mut scratch = Scratch::new();
        let c = to_c(&t, &mut scratch);
        // SAFETY: `c` points into `t`, alive here.
        let ValueRef::Tensor(view) = (unsafe { view(&c) }).unwrap() else {
            panic!("not a tensor")
        };
        let data = view.as_f32().unwrap();
        assert_eq!(data, &[1.0, 2.0, 3.0]);
        assert_eq!(
            data.as_ptr(),
            t.as_tensor().unwrap().as_f32().unwrap().as_ptr()
        );
        assert_eq!(view.shape(), &[3]);
        assert!(view.as_u8().is_none());
        assert_eq!(view.as_bytes().len(), 12);
    }

    #[test]
    fn codes_match_the_abi_both_ways() {
        for ty in [
            ValueType::Bool,
            ValueType::Int,
            ValueType::Float,
            ValueType::String,
            ValueType::Pose,
            ValueType::Tensor,
            ValueType::List,
            ValueType::Any,
        ] {
            assert_eq!(ValueType::from_c(ty.to_c()), Some(ty));
        }
        assert_eq!(ValueType::from_c(99), None);
        for s in [
            Status::Success,
            Status::Failure,
            Status::Running,
            Status::Skipped,
        ] {
            assert_eq!(Status::from_c(s.to_c()), Some(s));
        }
        assert_eq!(Status::from_c(7), None);
        assert_eq!(Status::Failure.to_c(), abi::TINES_FAILURE);
    }

    fn c_value(ty: abi::tines_type, as_: abi::tines_value_as) -> abi::tines_value {
        abi::tines_value { ty, as_ }
    }

    fn err(v: &abi::tines_value) -> String {
        // SAFETY: the values below point at nothing, or at live locals, as their lengths say.
        unsafe { from_c(v) }.unwrap_err()
    }

    #[test]
    fn broken_c_values_are_refused_with_a_reason() {
        let s = abi::tines_str {
            ptr: std::ptr::null(),
            len: 3,
        };
        assert!(err(&c_value(abi::TINES_TYPE_STRING, abi::tines_value_as { s })).contains("NULL"));
        let bad = [0xffu8, 0xfe];
        let s = abi::tines_str {
            ptr: bad.as_ptr(),
            len: 2,
        };
        assert!(err(&c_value(abi::TINES_TYPE_STRING, abi::tines_value_as { s })).contains("UTF-8"));
        let pose = abi::tines_pose {
            position: [0.0; 3],
            orientation: [0.0; 4],
        };
        assert!(
            err(&c_value(abi::TINES_TYPE_POSE, abi::tines_value_as { pose }))
                .contains("no direction")
        );
        assert!(err(&c_value(42, abi::tines_value_as { i: 0 })).contains("type code 42"));

        let shape = [2usize, 3];
        let data = [0u8; 5];
        let tensor = abi::tines_tensor {
            dtype: abi::TINES_DTYPE_U8,
            shape: shape.as_ptr(),
            ndim: 2,
            data: data.as_ptr().cast(),
            len: 5,
        };
        assert!(err(&c_value(
            abi::TINES_TYPE_TENSOR,
            abi::tines_value_as { tensor }
        ))
        .contains("holds 6 elements but 5"));
        let huge = [usize::MAX, 3];
        let tensor = abi::tines_tensor {
            shape: huge.as_ptr(),
            ..tensor
        };
        assert!(err(&c_value(
            abi::TINES_TYPE_TENSOR,
            abi::tines_value_as { tensor }
        ))
        .contains("overflows"));
        let floats = [0f32; 3];
        let tensor = abi::tines_tensor {
            dtype: abi::TINES_DTYPE_F32,
            shape: shape[..1].as_ptr(),
            ndim: 1,
            // One byte past an f32 boundary.
            data: floats.as_ptr().cast::<u8>().wrapping_add(1).cast(),
            len: 2,
        };
        assert!(err(&c_value(
            abi::TINES_TYPE_TENSOR,
            abi::tines_value_as { tensor }
        ))
        .contains("aligned"));
        let tensor = abi::tines_tensor { dtype: 9, ..tensor };
        assert!(err(&c_value(
            abi::TINES_TYPE_TENSOR,
            abi::tines_value_as { tensor }
        ))
        .contains("dtype code 9"));
        let list = abi::tines_list {
            items: std::ptr::null(),
            len: 1,
        };
        assert!(err(&c_value(abi::TINES_TYPE_LIST, abi::tines_value_as { list })).contains("NULL"));
    }

    #[test]
    fn a_list_that_holds_itself_ends_with_an_error() {
        let mut cell = Box::new(abi::tines_value::zeroed());
        let me: *const abi::tines_value = &*cell;
        cell.ty = abi::TINES_TYPE_LIST;
        cell.as_.list = abi::tines_list { items: me, len: 1 };
        assert!(err(&cell).contains("nested more than"));
    }
}
