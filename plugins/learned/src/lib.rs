//! # tines-learned
//!
//! Learned-model nodes for tines, run through ONNX Runtime (the `ort` crate, with the
//! library loaded at run time; see [`runtime`] and `tools/setup-onnxruntime`).
//!
//! - `Classify`: HapticVisualNet, vertical or angled skewer from the probe's image and
//!   force window ([`classify`]).
//! - `DetectOnnx`: food boxes in the overhead frame, outputs as the skills' `Detect`
//!   ([`detect`]).
//! - `SkeweringPoseOnnx`: SkeweringPoseNet, keypoint heatmap and axis angle from a crop
//!   around the item, outputs as the skills' `SkeweringPose` ([`pose`]).
//! - `ServoNet`: wrist-camera servoing from two heatmaps (tine midpoint, food), ports,
//!   outputs and motion as the skills' `Servo` ([`servo`]).
//! - `Spanet`: SPANet, success scores of its 6 primitives from the item's pre-contact
//!   image, and the best one ([`spanet`]).
//!
//! Every model is loaded and checked against its node's contract when the tree loads, so
//! a missing file, a missing ONNX Runtime or a model of the wrong shape stops the tree
//! before its first tick, with a message naming the file and the offending tensor.

pub mod classify;
pub mod detect;
pub mod frame;
pub mod inference;
pub mod model;
pub mod pose;
pub mod runtime;
pub mod servo;
pub mod spanet;

tines_sdk::export_plugin! {
    name: "learned",
    version: env!("CARGO_PKG_VERSION"),
    nodes: [classify::Classify::decl(), detect::DetectOnnx::decl(), pose::SkeweringPoseOnnx::decl(), servo::ServoNet::decl(), spanet::Spanet::decl()],
    services: [],
}
