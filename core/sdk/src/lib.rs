//! # tines-sdk
//!
//! Everything a Rust plugin needs, and nothing of the engine: a plugin sees tines only
//! through the C ABI (`tines-abi`), which this crate wraps.
//!
//! ```ignore
//! use tines_sdk::prelude::*;
//!
//! #[derive(Clone, Copy)]
//! struct HelloPorts {
//!     name: Input<String>,
//!     greeting: Output<String>,
//! }
//!
//! struct Hello {
//!     p: HelloPorts,
//! }
//!
//! impl Node for Hello {
//!     type Ports = HelloPorts;
//!     fn declare(d: &mut Declare) -> HelloPorts {
//!         HelloPorts {
//!             name: d.input::<String>("name").default("world").doc("who"),
//!             greeting: d.output::<String>("greeting").doc("what was said"),
//!         }
//!     }
//!     fn create(_: &Init, p: HelloPorts) -> Result<Self, NodeError> {
//!         Ok(Hello { p })
//!     }
//!     fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
//!         let name = ctx.get(self.p.name)?;
//!         if name.is_empty() {
//!             fail!("nobody to greet");
//!         }
//!         ctx.set(self.p.greeting, format!("hello, {name}"))?;
//!         Ok(Status::Success)
//!     }
//! }
//!
//! tines_sdk::export_plugin! {
//!     name: "hello",
//!     version: env!("CARGO_PKG_VERSION"),
//!     nodes: [NodeDecl::of::<Hello>("Hello", Kind::Action, "Says hello.")],
//!     services: [],
//! }
//! ```
//!
//! What the SDK does for you:
//! - ports declared once ([`ports`]), read and written by typed handle;
//! - turns a tick's error ([`NodeError`]) or panic into FAILURE with the message as reason;
//! - runs the plugin's `init` and `shutdown` hooks (see [`export_plugin!`]);
//! - checks a service's interface name, version and table size through the host;
//! - forwards `tracing` events and spans to the host, so they nest under the node's span
//!   (a plugin has its own copy of tracing's globals, which would otherwise drop them);
//! - runs long work on a worker thread ([`Task`]) that `halt` cancels;
//! - wraps the core's service interfaces (`Robot`, `Camera`, `ForceTorque`) both ways.

#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod ctx;
pub mod decl;
pub mod error;
pub mod geometry;
pub mod host;
pub mod ports;
pub mod services;
pub mod task;
pub mod trace;
pub mod value;

pub use ctx::{Ctx, Event, Init};
pub use decl::{Kind, Node, NodeDecl, ServiceDecl};
pub use error::{Context, NodeError};
pub use ports::{Declare, InOut, Input, OptionalInput, Output, Pose};
pub use task::Poll;
pub use task::{CancelToken, Task};
pub use value::{OwnedValue, Status, TensorView, Type, Value, ValueRef};

#[doc(hidden)]
pub use tines_abi as abi;

pub mod prelude {
    pub use crate::ports::{Declare, InOut, Input, OptionalInput, Output, Pose};
    pub use crate::services::{
        Camera, CameraService, ForceTorque, ForceTorqueService, Frame, FtHealth, FtSample, Motion,
        Robot, RobotService, RobotState, ToolPose, Twist,
    };
    pub use crate::{fail, Context, Node, NodeError};
    pub use crate::{
        Ctx, Init, Kind, NodeDecl, OwnedValue, Poll, ServiceDecl, Status, Task, TensorView, Type,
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

/// Declares the plugin's entry symbol. Give every node type and service type once, and
/// optionally the plugin's own hooks: `init: fn() -> Result<(), NodeError>` (runs once
/// when the host loads the plugin, before any node or service is created; an error refuses
/// the plugin) and `shutdown: fn()` (runs once before the library is unloaded).
///
/// ```ignore
/// tines_sdk::export_plugin! {
///     name: "hello",
///     version: env!("CARGO_PKG_VERSION"),
///     init: start_runtime,
///     shutdown: stop_runtime,
///     nodes: [NodeDecl::of::<Hello>("Hello", Kind::Action, "Says hello.")],
///     services: [],
/// }
/// ```
#[macro_export]
macro_rules! export_plugin {
    (name: $name:expr, version: $version:expr, $(init: $init:expr,)? $(shutdown: $shutdown:expr,)? nodes: [$($node:expr),* $(,)?], services: [$($svc:expr),* $(,)?] $(,)?) => {
        /// The plugin entry symbol: returns its descriptor (see `tines_plugin.h`).
        #[allow(missing_docs)]
        #[no_mangle]
        pub extern "C" fn tines_plugin_entry() -> *const $crate::abi::tines_plugin_descriptor {
            static DESCRIPTOR: ::std::sync::OnceLock<$crate::decl::Descriptor> = ::std::sync::OnceLock::new();
            #[allow(unused_mut)]
            let mut hooks = $crate::decl::Hooks::default();
            $(hooks.init = Some($init);)?
            $(hooks.shutdown = Some($shutdown);)?
            DESCRIPTOR
                .get_or_init(|| $crate::decl::Descriptor::build_with_hooks($name, $version, hooks, vec![$($node),*], vec![$($svc),*]))
                .as_ptr()
        }
    };
}
