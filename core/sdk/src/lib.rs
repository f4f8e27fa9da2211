//! # tines-sdk
//!
//! Everything a Rust plugin needs, and nothing of the engine: a plugin sees tines only
//! through the C ABI (`tines-abi`), which this crate wraps.
//!
//! ```ignore
//! use tines_sdk::prelude::*;
//!
//! struct Hello;
//! impl NodeImpl for Hello {
//!     fn create(_: &Init) -> Result<Self, String> { Ok(Hello) }
//!     fn tick(&mut self, ctx: &mut Ctx) -> Status {
//!         tracing::info!(name = ctx.str(0).unwrap_or("?"), "hello");
//!         Status::Success
//!     }
//! }
//!
//! tines_sdk::export_plugin! {
//!     name: "hello",
//!     version: env!("CARGO_PKG_VERSION"),
//!     nodes: [ NodeDecl::new::<Hello>("Hello", Kind::Action, "Says hello.")
//!                  .port(PortDecl::input("name", Type::String, "who").default_str("world")) ],
//!     services: [],
//! }
//! ```
//!
//! What the SDK does for you:
//! - catches panics at the boundary: the node returns FAILURE with the message as reason;
//! - forwards `tracing` events and spans to the host, so they nest under the node's span
//!   (a plugin has its own copy of tracing's globals, which would otherwise drop them);
//! - runs long work on a worker thread ([`Task`]) that `halt` cancels;
//! - wraps the core's service interfaces (`Robot`, `Camera`, `ForceTorque`) both ways.

pub mod ctx;
pub mod decl;
pub mod geometry;
pub mod host;
pub mod services;
pub mod task;
pub mod trace;
pub mod value;

pub use ctx::{Ctx, Init};
pub use decl::{Kind, NodeDecl, NodeImpl, PortDecl, ServiceDecl};
pub use task::Poll;
pub use task::{CancelToken, Task};
pub use value::{OwnedValue, Status, TensorView, Type};

#[doc(hidden)]
pub use tines_abi as abi;

pub mod prelude {
    pub use crate::services::{
        Camera, CameraService, ForceTorque, ForceTorqueService, ForkPose, Frame, FtHealth,
        FtSample, Motion, Robot, RobotService, RobotState,
    };
    pub use crate::{
        Ctx, Init, Kind, NodeDecl, NodeImpl, OwnedValue, Poll, PortDecl, ServiceDecl, Status, Task,
        TensorView, Type,
    };
    pub use nalgebra::Isometry3;
}

/// Declares the plugin's enum names, usable in int ports (`color: Red`), Switch cases and
/// scripts, as BehaviorTree.CPP's `registerScriptingEnum`:
/// `export_enums!(("Red", 1), ("Green", 2));` beside `export_plugin!`.
#[macro_export]
macro_rules! export_enums {
    ($(($name:expr, $value:expr)),* $(,)?) => {
        /// The plugin's enum table (see `tines_plugin.h`, `tines_plugin_enums`).
        #[allow(missing_docs)]
        // The host calls it through the C ABI with a valid count pointer (or NULL).
        #[allow(clippy::not_unsafe_ptr_arg_deref)]
        #[no_mangle]
        pub extern "C" fn tines_plugin_enums(count: *mut usize) -> *const $crate::abi::tines_enum_value {
            static TABLE: ::std::sync::OnceLock<$crate::decl::EnumTable> = ::std::sync::OnceLock::new();
            let t = TABLE.get_or_init(|| $crate::decl::EnumTable::build(&[$(($name, $value)),*]));
            if !count.is_null() {
                // SAFETY: the host passes a pointer to a count of its own, valid for this call.
                unsafe { *count = t.len() };
            }
            t.as_ptr()
        }
    };
}

/// Declares the plugin's entry symbol. Give every node type and service type once.
#[macro_export]
macro_rules! export_plugin {
    (name: $name:expr, version: $version:expr, nodes: [$($node:expr),* $(,)?], services: [$($svc:expr),* $(,)?] $(,)?) => {
        /// The plugin entry symbol: returns its descriptor (see `tines_plugin.h`).
        #[allow(missing_docs)]
        #[no_mangle]
        pub extern "C" fn tines_plugin_entry() -> *const $crate::abi::tines_plugin_descriptor {
            static DESCRIPTOR: ::std::sync::OnceLock<$crate::decl::Descriptor> = ::std::sync::OnceLock::new();
            DESCRIPTOR
                .get_or_init(|| $crate::decl::Descriptor::build($name, $version, vec![$($node),*], vec![$($svc),*]))
                .as_ptr()
        }
    };
}
