//! # tines-value
//!
//! The one value model of tines, used by the engine, the host and the plugin SDK alike:
//! a node's [`Status`], the [`ValueType`] of a port or blackboard entry, [`Tensor`]s and
//! [`Value`]s, with their names, parsing and display rules.
//!
//! [`c`] is the one converter between this model and the plugin ABI's `tines_value`:
//! borrowed views both ways (an engine value handed to a plugin, a plugin's input read in
//! place) and a checked owned copy of what a plugin wrote. The host and the SDK both use
//! it, so a value type is laid out for C in one place.
//!
//! Adding a value type touches: [`value`] (the variant, its [`ValueType`], name and
//! display), [`c`] (its C form both ways), `tines-abi` with its header (the union member
//! and type code, checked field by field by `tines-abi`'s layout test), the isolated
//! plugins' wire (`tines-host`'s `isolate/wire.rs`, its bytes), the SDK's port type
//! (`tines-sdk`'s `ports.rs`) and, if trees may write it as a YAML literal, the engine's
//! `literal` (`tines-engine`'s `compile.rs`).

#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod c;
mod status;
pub mod value;

pub use status::Status;
pub use value::{pose_from_parts, Tensor, TensorData, Value, ValueType};
