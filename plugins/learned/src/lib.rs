//! # tines-learned
//!
//! Learned-model nodes for tines, run through ONNX Runtime (the `ort` crate, with the
//! library loaded at run time; see [`runtime`] and `tools/setup-onnxruntime`).
//!
//! - `Classify`: HapticVisualNet, vertical or angled skewer from the probe's image and
//!   force window ([`classify`]).
//!
//! Every model is loaded and checked against its node's contract when the tree loads, so
//! a missing file, a missing ONNX Runtime or a model of the wrong shape stops the tree
//! before its first tick, with a message naming the file and the offending tensor.

pub mod classify;
pub mod model;
pub mod runtime;


tines_sdk::export_plugin! {
    name: "learned",
    version: env!("CARGO_PKG_VERSION"),
    nodes: [classify::Classify::decl()],
    services: [],
}
