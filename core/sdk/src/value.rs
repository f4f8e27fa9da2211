//! Statuses, types and zero-copy views of values handed over by the host.

use std::marker::PhantomData;

use tines_abi as abi;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Success,
    Failure,
    Running,
}

impl Status {
    pub(crate) fn to_abi(self) -> abi::tines_status {
        match self {
            Status::Success => abi::TINES_SUCCESS,
            Status::Failure => abi::TINES_FAILURE,
            Status::Running => abi::TINES_RUNNING,
        }
    }
}

/// Port and entry types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Type {
    Bool,
    Int,
    Float,
    String,
    Pose,
    Tensor,
    List,
    Any,
}

impl Type {
    /// The name trees and messages use.
    pub fn name(self) -> &'static str {
        match self {
            Type::Bool => "bool",
            Type::Int => "int",
            Type::Float => "float",
            Type::String => "string",
            Type::Pose => "pose",
            Type::Tensor => "tensor",
            Type::List => "list",
            Type::Any => "any",
        }
    }

    pub(crate) fn to_abi(self) -> abi::tines_type {
        match self {
            Type::Bool => abi::TINES_TYPE_BOOL,
            Type::Int => abi::TINES_TYPE_INT,
            Type::Float => abi::TINES_TYPE_FLOAT,
            Type::String => abi::TINES_TYPE_STRING,
            Type::Pose => abi::TINES_TYPE_POSE,
            Type::Tensor => abi::TINES_TYPE_TENSOR,
            Type::List => abi::TINES_TYPE_LIST,
            Type::Any => abi::TINES_TYPE_ANY,
        }
    }
}

/// A tensor owned by the host, borrowed for the length of one call: no copy is made.
#[derive(Clone, Copy, Debug)]
pub struct TensorView<'a> {
    raw: abi::tines_tensor,
    _life: PhantomData<&'a ()>,
}

impl<'a> TensorView<'a> {
    /// # Safety
    /// `raw` must describe memory valid for `'a`.
    pub(crate) unsafe fn new(raw: abi::tines_tensor) -> Self {
        TensorView {
            raw,
            _life: PhantomData,
        }
    }

    pub fn shape(&self) -> &'a [usize] {
        if self.raw.shape.is_null() {
            &[]
        } else {
            // SAFETY: the host guarantees shape holds ndim entries for the call.
            unsafe { std::slice::from_raw_parts(self.raw.shape, self.raw.ndim) }
        }
    }

    pub fn as_f32(&self) -> Option<&'a [f32]> {
        (self.raw.dtype == abi::TINES_DTYPE_F32).then(|| {
            if self.raw.len == 0 {
                &[][..]
            } else {
                // SAFETY: dtype and len describe the data, valid for the call.
                unsafe { std::slice::from_raw_parts(self.raw.data as *const f32, self.raw.len) }
            }
        })
    }

    pub fn as_u8(&self) -> Option<&'a [u8]> {
        (self.raw.dtype == abi::TINES_DTYPE_U8).then(|| {
            if self.raw.len == 0 {
                &[][..]
            } else {
                // SAFETY: as above.
                unsafe { std::slice::from_raw_parts(self.raw.data as *const u8, self.raw.len) }
            }
        })
    }

    pub fn raw(&self) -> abi::tines_tensor {
        self.raw
    }
}

/// An owned value a plugin writes to an output port.
#[derive(Clone, Debug, PartialEq)]
pub enum OwnedValue {
    Bool(bool),
    Int(i64),
    Float(f64),
    String(String),
    Pose(nalgebra::Isometry3<f64>),
    TensorF32 { shape: Vec<usize>, data: Vec<f32> },
    TensorU8 { shape: Vec<usize>, data: Vec<u8> },
    List(Vec<OwnedValue>),
}

impl OwnedValue {
    /// A list of floats, e.g. a point or a detection box.
    pub fn floats(v: &[f64]) -> Self {
        OwnedValue::List(v.iter().map(|x| OwnedValue::Float(*x)).collect())
    }
}

impl From<bool> for OwnedValue {
    fn from(v: bool) -> Self {
        OwnedValue::Bool(v)
    }
}
impl From<i64> for OwnedValue {
    fn from(v: i64) -> Self {
        OwnedValue::Int(v)
    }
}
impl From<f64> for OwnedValue {
    fn from(v: f64) -> Self {
        OwnedValue::Float(v)
    }
}
impl From<&str> for OwnedValue {
    fn from(v: &str) -> Self {
        OwnedValue::String(v.to_owned())
    }
}
impl From<String> for OwnedValue {
    fn from(v: String) -> Self {
        OwnedValue::String(v)
    }
}
impl From<nalgebra::Isometry3<f64>> for OwnedValue {
    fn from(v: nalgebra::Isometry3<f64>) -> Self {
        OwnedValue::Pose(v)
    }
}

/// Lays `v` out as ABI values, keeping the backing storage alive in `keep`.
pub(crate) fn to_abi(v: &OwnedValue, keep: &mut Vec<Box<[abi::tines_value]>>) -> abi::tines_value {
    let mut out = abi::tines_value::zeroed();
    match v {
        OwnedValue::Bool(b) => {
            out.ty = abi::TINES_TYPE_BOOL;
            out.as_.b = *b;
        }
        OwnedValue::Int(i) => {
            out.ty = abi::TINES_TYPE_INT;
            out.as_.i = *i;
        }
        OwnedValue::Float(f) => {
            out.ty = abi::TINES_TYPE_FLOAT;
            out.as_.f = *f;
        }
        OwnedValue::String(s) => {
            out.ty = abi::TINES_TYPE_STRING;
            out.as_.s = abi::tines_str::borrow(s);
        }
        OwnedValue::Pose(p) => {
            out.ty = abi::TINES_TYPE_POSE;
            out.as_.pose = pose_to_abi(p);
        }
        OwnedValue::TensorF32 { shape, data } => {
            out.ty = abi::TINES_TYPE_TENSOR;
            out.as_.tensor = abi::tines_tensor {
                dtype: abi::TINES_DTYPE_F32,
                shape: shape.as_ptr(),
                ndim: shape.len(),
                data: data.as_ptr().cast(),
                len: data.len(),
            };
        }
        OwnedValue::TensorU8 { shape, data } => {
            out.ty = abi::TINES_TYPE_TENSOR;
            out.as_.tensor = abi::tines_tensor {
                dtype: abi::TINES_DTYPE_U8,
                shape: shape.as_ptr(),
                ndim: shape.len(),
                data: data.as_ptr().cast(),
                len: data.len(),
            };
        }
        OwnedValue::List(items) => {
            let arr: Box<[abi::tines_value]> = items.iter().map(|i| to_abi(i, keep)).collect();
            out.ty = abi::TINES_TYPE_LIST;
            out.as_.list = abi::tines_list {
                items: arr.as_ptr(),
                len: arr.len(),
            };
            keep.push(arr);
        }
    }
    out
}

pub fn pose_to_abi(p: &nalgebra::Isometry3<f64>) -> abi::tines_pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    abi::tines_pose {
        position: [t.x, t.y, t.z],
        orientation: [q.i, q.j, q.k, q.w],
    }
}

pub fn pose_from_abi(p: &abi::tines_pose) -> nalgebra::Isometry3<f64> {
    let [x, y, z, w] = p.orientation;
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(p.position[0], p.position[1], p.position[2]),
        q,
    )
}

/// A borrowed view of any input value.
#[derive(Clone, Copy, Debug)]
pub enum ValueRef<'a> {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(&'a str),
    Pose(abi::tines_pose),
    Tensor(TensorView<'a>),
    List(&'a [abi::tines_value]),
}

/// # Safety
/// `v` must be a value the host handed over, valid for `'a`.
pub(crate) unsafe fn view<'a>(v: &abi::tines_value) -> Option<ValueRef<'a>> {
    // SAFETY: the caller's contract: `v` is a value the host handed over, valid for `'a`, whose `ty` says which union member is live.
    unsafe {
        Some(match v.ty {
            abi::TINES_TYPE_BOOL => ValueRef::Bool(v.as_.b),
            abi::TINES_TYPE_INT => ValueRef::Int(v.as_.i),
            abi::TINES_TYPE_FLOAT => ValueRef::Float(v.as_.f),
            abi::TINES_TYPE_STRING => ValueRef::Str(std::str::from_utf8(v.as_.s.as_bytes()).ok()?),
            abi::TINES_TYPE_POSE => ValueRef::Pose(v.as_.pose),
            abi::TINES_TYPE_TENSOR => ValueRef::Tensor(TensorView::new(v.as_.tensor)),
            abi::TINES_TYPE_LIST => {
                let l = v.as_.list;
                ValueRef::List(if l.len == 0 {
                    &[]
                } else {
                    std::slice::from_raw_parts(l.items, l.len)
                })
            }
            _ => return None,
        })
    }
}

impl<'a> ValueRef<'a> {
    /// The name of the type it holds, for messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            ValueRef::Bool(_) => "bool",
            ValueRef::Int(_) => "int",
            ValueRef::Float(_) => "float",
            ValueRef::Str(_) => "string",
            ValueRef::Pose(_) => "pose",
            ValueRef::Tensor(_) => "tensor",
            ValueRef::List(_) => "list",
        }
    }

    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            ValueRef::Float(f) => Some(f),
            ValueRef::Int(i) => Some(i as f64),
            _ => None,
        }
    }

    /// Elements of a list, as views.
    pub fn list_items(&self) -> Vec<ValueRef<'a>> {
        match self {
            // SAFETY: list items were handed over with the list and live as long.
            ValueRef::List(items) => items.iter().filter_map(|i| unsafe { view(i) }).collect(),
            _ => vec![],
        }
    }
}
