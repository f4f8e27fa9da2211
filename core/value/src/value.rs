//! Blackboard values and their types.
//!
//! Entries are typed so that a tree which wires a pose into a float port fails when it
//! loads, not halfway through a plate. Large values (tensors, lists) sit behind `Arc` so
//! that reading a port, or handing an image to a plugin, never copies pixels.

use std::fmt;
use std::sync::Arc;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// The type of a port or blackboard entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ValueType {
    Bool,
    Int,
    Float,
    String,
    Pose,
    Tensor,
    List,
    /// Accepts any type; the entry's type comes from whoever else binds it.
    Any,
}

impl ValueType {
    pub fn name(self) -> &'static str {
        match self {
            ValueType::Bool => "bool",
            ValueType::Int => "int",
            ValueType::Float => "float",
            ValueType::String => "string",
            ValueType::Pose => "pose",
            ValueType::Tensor => "tensor",
            ValueType::List => "list",
            ValueType::Any => "any",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "bool" => ValueType::Bool,
            "int" => ValueType::Int,
            "float" => ValueType::Float,
            "string" => ValueType::String,
            "pose" => ValueType::Pose,
            "tensor" => ValueType::Tensor,
            "list" => ValueType::List,
            "any" => ValueType::Any,
            _ => return None,
        })
    }

    /// Whether a value of type `self` may be stored where `want` is expected.
    /// Ints widen to floats, as a lab writing `speed: 1` means 1.0.
    pub fn fits(self, want: ValueType) -> bool {
        self == want
            || want == ValueType::Any
            || self == ValueType::Any
            || (self == ValueType::Int && want == ValueType::Float)
    }
}

impl fmt::Display for ValueType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Element data of a tensor.
#[derive(Clone, Debug, PartialEq)]
pub enum TensorData {
    F32(Vec<f32>),
    U8(Vec<u8>),
}

/// A dense row-major tensor: images are H×W×C, force windows are [N].
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: TensorData,
}

impl Tensor {
    pub fn f32(shape: Vec<usize>, data: Vec<f32>) -> Result<Self, String> {
        Self::check(&shape, data.len())?;
        Ok(Tensor {
            shape,
            data: TensorData::F32(data),
        })
    }

    pub fn u8(shape: Vec<usize>, data: Vec<u8>) -> Result<Self, String> {
        Self::check(&shape, data.len())?;
        Ok(Tensor {
            shape,
            data: TensorData::U8(data),
        })
    }

    fn check(shape: &[usize], len: usize) -> Result<(), String> {
        let n = shape
            .iter()
            .try_fold(1usize, |n, d| n.checked_mul(*d))
            .ok_or_else(|| format!("tensor shape {shape:?} overflows"))?;
        if n == len {
            Ok(())
        } else {
            Err(format!(
                "tensor shape {shape:?} holds {n} elements but {len} were given"
            ))
        }
    }

    pub fn len(&self) -> usize {
        match &self.data {
            TensorData::F32(v) => v.len(),
            TensorData::U8(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn as_f32(&self) -> Option<&[f32]> {
        match &self.data {
            TensorData::F32(v) => Some(v),
            TensorData::U8(_) => None,
        }
    }

    pub fn as_u8(&self) -> Option<&[u8]> {
        match &self.data {
            TensorData::U8(v) => Some(v),
            TensorData::F32(_) => None,
        }
    }
}

/// A blackboard value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    String(Arc<str>),
    Pose(Isometry3<f64>),
    Tensor(Arc<Tensor>),
    List(Arc<Vec<Value>>),
}

impl Value {
    pub fn ty(&self) -> ValueType {
        match self {
            Value::Bool(_) => ValueType::Bool,
            Value::Int(_) => ValueType::Int,
            Value::Float(_) => ValueType::Float,
            Value::String(_) => ValueType::String,
            Value::Pose(_) => ValueType::Pose,
            Value::Tensor(_) => ValueType::Tensor,
            Value::List(_) => ValueType::List,
        }
    }

    pub fn string(s: impl Into<Arc<str>>) -> Self {
        Value::String(s.into())
    }

    /// A list of floats, e.g. a point or a detection box.
    pub fn floats(v: &[f64]) -> Self {
        Value::List(Arc::new(v.iter().map(|x| Value::Float(*x)).collect()))
    }

    /// Converts to `want` where that loses nothing a user would care about (int → float).
    pub fn coerce(self, want: ValueType) -> Result<Value, Value> {
        match (self, want) {
            (Value::Int(i), ValueType::Float) => Ok(Value::Float(i as f64)),
            (v, w) if w == ValueType::Any || v.ty() == w => Ok(v),
            (v, _) => Err(v),
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Value::Bool(b) => Some(*b),
            _ => None,
        }
    }

    pub fn as_int(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// Numbers of either kind, as a float.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Float(f) => Some(*f),
            Value::Int(i) => Some(*i as f64),
            _ => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    pub fn as_pose(&self) -> Option<&Isometry3<f64>> {
        match self {
            Value::Pose(p) => Some(p),
            _ => None,
        }
    }

    pub fn as_tensor(&self) -> Option<&Arc<Tensor>> {
        match self {
            Value::Tensor(t) => Some(t),
            _ => None,
        }
    }

    pub fn as_list(&self) -> Option<&Arc<Vec<Value>>> {
        match self {
            Value::List(l) => Some(l),
            _ => None,
        }
    }
}

impl From<bool> for Value {
    fn from(v: bool) -> Self {
        Value::Bool(v)
    }
}
impl From<i64> for Value {
    fn from(v: i64) -> Self {
        Value::Int(v)
    }
}
impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Float(v)
    }
}
impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::String(v.into())
    }
}
impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::String(v.into())
    }
}
impl From<Isometry3<f64>> for Value {
    fn from(v: Isometry3<f64>) -> Self {
        Value::Pose(v)
    }
}
impl From<Tensor> for Value {
    fn from(v: Tensor) -> Self {
        Value::Tensor(Arc::new(v))
    }
}
impl From<Vec<Value>> for Value {
    fn from(v: Vec<Value>) -> Self {
        Value::List(Arc::new(v))
    }
}

/// Builds a pose from a position and a quaternion given as (x, y, z, w); the quaternion
/// is normalised, and a zero quaternion is refused.
pub fn pose_from_parts(position: [f64; 3], quat_xyzw: [f64; 4]) -> Result<Isometry3<f64>, String> {
    let [x, y, z, w] = quat_xyzw;
    let q = Quaternion::new(w, x, y, z);
    let norm = q.norm();
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(format!(
            "quaternion {quat_xyzw:?} has no direction (norm {norm})"
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{x}"),
            Value::String(s) => write!(f, "{s:?}"),
            Value::Pose(p) => {
                let t = p.translation.vector;
                let q = p.rotation.quaternion();
                write!(
                    f,
                    "pose(xyz=[{:.4}, {:.4}, {:.4}], q=[{:.4}, {:.4}, {:.4}, {:.4}])",
                    t.x, t.y, t.z, q.i, q.j, q.k, q.w
                )
            }
            // Small tensors (force windows) print their values; images only their shape.
            Value::Tensor(t) if t.len() <= 32 => {
                write!(f, "tensor{:?} [", t.shape)?;
                match &t.data {
                    TensorData::F32(v) => v.iter().enumerate().try_for_each(|(i, x)| {
                        write!(f, "{}{x:.3}", if i > 0 { ", " } else { "" })
                    })?,
                    TensorData::U8(v) => v
                        .iter()
                        .enumerate()
                        .try_for_each(|(i, x)| write!(f, "{}{x}", if i > 0 { ", " } else { "" }))?,
                }
                f.write_str("]")
            }
            Value::Tensor(t) => write!(f, "tensor{:?}", t.shape),
            Value::List(l) => {
                f.write_str("[")?;
                for (i, v) in l.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{v}")?;
                }
                f.write_str("]")
            }
        }
    }
}
