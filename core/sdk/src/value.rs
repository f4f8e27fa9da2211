//! Statuses, types and values: the one model of `tines-value`, which the engine and the
//! host use too, and its views of what the host hands over (read in place, no copy).
//!
//! A plugin writes a [`Value`] (`OwnedValue` is its older name here) and reads a
//! [`ValueRef`] or a typed port (see [`crate::ports`]); [`tines_value::c`] is the one
//! converter between them and the C ABI, the host's as well as the SDK's.

pub use tines_value::c::{ListView, TensorView, ValueRef};
pub use tines_value::{Status, Tensor, TensorData, Value, ValueType as Type};

/// What a plugin writes to an output port: the engine's [`Value`] itself.
pub type OwnedValue = Value;

pub use tines_value::c::{pose_from_c as pose_from_abi, pose_to_c as pose_to_abi};
pub(crate) use tines_value::c::{to_c as to_abi, view};
