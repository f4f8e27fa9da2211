//! # tines-abi
//!
//! The plugin ABI as `#[repr(C)]` Rust types, one for one with
//! `include/tines_plugin.h`, which is the reference. The host (`tines-host`) and the
//! Rust SDK (`tines-sdk`) both use these; plugin authors use the SDK instead.
//!
//! A C ABI, not a Rust one, because robot and sensor SDKs are mostly C and C++, and
//! because Rust has no stable ABI: a plugin built by another compiler version must
//! still load. Layout is checked by a test that compiles the header.

#![allow(non_camel_case_types)]
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

use std::ffi::c_void;

pub const TINES_ABI_VERSION: u32 = 2;
pub const TINES_ENTRY_SYMBOL: &[u8] = b"tines_plugin_entry";

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct tines_str {
    pub ptr: *const u8,
    pub len: usize,
}

impl tines_str {
    pub const EMPTY: tines_str = tines_str {
        ptr: std::ptr::null(),
        len: 0,
    };

    pub const fn from_static(s: &'static str) -> Self {
        tines_str {
            ptr: s.as_ptr(),
            len: s.len(),
        }
    }

    pub fn borrow(s: &str) -> Self {
        tines_str {
            ptr: s.as_ptr(),
            len: s.len(),
        }
    }

    /// # Safety
    /// `ptr` must point at `len` readable bytes that outlive `'a`.
    pub unsafe fn as_bytes<'a>(&self) -> &'a [u8] {
        // SAFETY: the caller's contract: `ptr` points at `len` readable bytes that outlive `'a`
        // (checked non-NULL above).
        unsafe {
            if self.ptr.is_null() || self.len == 0 {
                &[]
            } else {
                std::slice::from_raw_parts(self.ptr, self.len)
            }
        }
    }

    /// Lossy UTF-8 view.
    ///
    /// # Safety
    /// As [`tines_str::as_bytes`].
    pub unsafe fn to_string_lossy(&self) -> String {
        // SAFETY: as `as_bytes`, the caller's contract.
        unsafe { String::from_utf8_lossy(self.as_bytes()).into_owned() }
    }
}

// SAFETY: a tines_str is a view; the ABI's lifetime rules say who may read it when.
unsafe impl Send for tines_str {}
// SAFETY: a plain C view or table: the ABI's rules (tines_plugin.h) say who may read what it points
// at and when; it owns nothing, so moving or sharing it across threads shares only read-only
// addresses.
unsafe impl Sync for tines_str {}

pub type tines_status = u32;
pub const TINES_SUCCESS: tines_status = 0;
pub const TINES_FAILURE: tines_status = 1;
pub const TINES_RUNNING: tines_status = 2;
/// Set by preconditions and decorators; a leaf returning it fails with a reason.
pub const TINES_SKIPPED: tines_status = 3;

pub type tines_type = u32;
pub const TINES_TYPE_BOOL: tines_type = 0;
pub const TINES_TYPE_INT: tines_type = 1;
pub const TINES_TYPE_FLOAT: tines_type = 2;
pub const TINES_TYPE_STRING: tines_type = 3;
pub const TINES_TYPE_POSE: tines_type = 4;
pub const TINES_TYPE_TENSOR: tines_type = 5;
pub const TINES_TYPE_LIST: tines_type = 6;
pub const TINES_TYPE_ANY: tines_type = 7;

pub type tines_dir = u32;
pub const TINES_DIR_IN: tines_dir = 0;
pub const TINES_DIR_OUT: tines_dir = 1;
pub const TINES_DIR_INOUT: tines_dir = 2;

pub type tines_kind = u32;
pub const TINES_KIND_ACTION: tines_kind = 0;
pub const TINES_KIND_CONDITION: tines_kind = 1;
pub const TINES_KIND_DECORATOR: tines_kind = 2;

pub type tines_dtype = u32;
pub const TINES_DTYPE_F32: tines_dtype = 0;
pub const TINES_DTYPE_U8: tines_dtype = 1;

pub type tines_level = u32;
pub const TINES_LEVEL_ERROR: tines_level = 0;
pub const TINES_LEVEL_WARN: tines_level = 1;
pub const TINES_LEVEL_INFO: tines_level = 2;
pub const TINES_LEVEL_DEBUG: tines_level = 3;
pub const TINES_LEVEL_TRACE: tines_level = 4;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct tines_pose {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct tines_tensor {
    pub dtype: tines_dtype,
    pub shape: *const usize,
    pub ndim: usize,
    pub data: *const c_void,
    pub len: usize,
}

impl tines_tensor {
    pub const EMPTY: tines_tensor = tines_tensor {
        dtype: TINES_DTYPE_U8,
        shape: std::ptr::null(),
        ndim: 0,
        data: std::ptr::null(),
        len: 0,
    };
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct tines_list {
    pub items: *const tines_value,
    pub len: usize,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub union tines_value_as {
    pub b: bool,
    pub i: i64,
    pub f: f64,
    pub s: tines_str,
    pub pose: tines_pose,
    pub tensor: tines_tensor,
    pub list: tines_list,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_value {
    pub ty: tines_type,
    pub as_: tines_value_as,
}

impl std::fmt::Debug for tines_value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "tines_value(type {})", self.ty)
    }
}

impl tines_value {
    pub const fn zeroed() -> Self {
        tines_value {
            ty: TINES_TYPE_BOOL,
            as_: tines_value_as { i: 0 },
        }
    }
}

#[repr(C)]
pub struct tines_ctx {
    _private: [u8; 0],
}

#[repr(C)]
pub struct tines_init {
    _private: [u8; 0],
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct tines_service_ref {
    pub vtable: *const c_void,
    pub handle: *mut c_void,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_host_api {
    pub abi_version: u32,
    pub struct_size: u32,
    pub get_input: unsafe extern "C" fn(*mut tines_ctx, u32, *mut tines_value) -> bool,
    pub set_output:
        unsafe extern "C" fn(*mut tines_ctx, u32, *const tines_value, *mut tines_str) -> bool,
    pub set_failure: unsafe extern "C" fn(*mut tines_ctx, tines_str),
    pub ctx_now: unsafe extern "C" fn(*mut tines_ctx) -> f64,
    pub ctx_path: unsafe extern "C" fn(*mut tines_ctx) -> tines_str,
    pub init_literal: unsafe extern "C" fn(*mut tines_init, u32, *mut tines_value) -> bool,
    pub init_path: unsafe extern "C" fn(*mut tines_init) -> tines_str,
    pub init_config: unsafe extern "C" fn(*mut tines_init) -> tines_str,
    pub init_error: unsafe extern "C" fn(*mut tines_init, tines_str),
    pub get_service: unsafe extern "C" fn(
        tines_str,
        *const tines_interface,
        *mut tines_service_ref,
        *mut tines_str,
    ) -> bool,
    pub now: unsafe extern "C" fn() -> f64,
    pub log: unsafe extern "C" fn(tines_level, tines_str, tines_str, tines_str),
    pub span_new: unsafe extern "C" fn(tines_level, tines_str, tines_str, tines_str) -> u64,
    pub span_enter: unsafe extern "C" fn(u64),
    pub span_exit: unsafe extern "C" fn(u64),
    pub span_close: unsafe extern "C" fn(u64),
    pub init_base_dir: unsafe extern "C" fn(*mut tines_init) -> tines_str,
    pub event: unsafe extern "C" fn(tines_level, tines_str, tines_str, *const tines_field, usize),
}

/// One field of a typed event (`tines_host_api::event`).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct tines_field {
    pub key: tines_str,
    pub value: tines_value,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_port_spec {
    pub name: tines_str,
    pub ty: tines_type,
    pub dir: tines_dir,
    pub default_value: *const tines_value,
    pub optional: bool,
    pub doc: tines_str,
}

// SAFETY: a plain C view or table: the ABI's rules (tines_plugin.h) say who may read what it points
// at and when; it owns nothing, so moving or sharing it across threads shares only read-only
// addresses.
unsafe impl Sync for tines_port_spec {}

pub type CreateFn = unsafe extern "C" fn(*const tines_host_api, *mut tines_init) -> *mut c_void;

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_node_type {
    pub name: tines_str,
    pub kind: tines_kind,
    pub doc: tines_str,
    pub ports: *const tines_port_spec,
    pub n_ports: usize,
    pub create: CreateFn,
    pub tick: unsafe extern "C" fn(*mut c_void, *mut tines_ctx) -> tines_status,
    pub halt: unsafe extern "C" fn(*mut c_void, *mut tines_ctx),
    pub destroy: unsafe extern "C" fn(*mut c_void),
}

// SAFETY: a plain C view or table: the ABI's rules (tines_plugin.h) say who may read what it points
// at and when; it owns nothing, so moving or sharing it across threads shares only read-only
// addresses.
unsafe impl Sync for tines_node_type {}

/// An interface a service implements: its name, the version of its function table and
/// that table's size. The host hands a service out only to a caller that asks for the
/// same three.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct tines_interface {
    pub name: tines_str,
    pub version: u32,
    pub vtable_size: u32,
}

/// 2: the Robot takes a Cartesian tool pose and a twist (1 had the fork's roll and pitch).
pub const TINES_ROBOT_VERSION: u32 = 2;
pub const TINES_CAMERA_VERSION: u32 = 1;
pub const TINES_FT_VERSION: u32 = 1;

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_service_type {
    pub name: tines_str,
    pub interface: tines_interface,
    pub doc: tines_str,
    pub create: CreateFn,
    pub vtable: *const c_void,
    pub destroy: unsafe extern "C" fn(*mut c_void),
}

// SAFETY: a plain C view or table: the ABI's rules (tines_plugin.h) say who may read what it points
// at and when; it owns nothing, so moving or sharing it across threads shares only read-only
// addresses.
unsafe impl Sync for tines_service_type {}

/// A tool frame's velocity in the robot frame: linear m/s, angular velocity vector rad/s.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct tines_twist {
    pub linear: [f64; 3],
    pub angular: [f64; 3],
}

pub type tines_motion = u32;
pub const TINES_MOTION_IDLE: tines_motion = 0;
pub const TINES_MOTION_MOVING: tines_motion = 1;
pub const TINES_MOTION_REACHED: tines_motion = 2;
pub const TINES_MOTION_GUARD_TRIPPED: tines_motion = 3;
pub const TINES_MOTION_STOPPED: tines_motion = 4;
pub const TINES_MOTION_FAULT: tines_motion = 5;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct tines_robot_state {
    pub stamp: f64,
    pub pose: tines_pose,
    pub velocity: tines_twist,
    pub motion: tines_motion,
    pub guard_force: f64,
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    pub max_speed: f64,
    pub max_angular_speed: f64,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_robot_vtable {
    pub struct_size: u32,
    pub state: unsafe extern "C" fn(*mut c_void, *mut tines_robot_state, *mut tines_str) -> bool,
    pub move_to:
        unsafe extern "C" fn(*mut c_void, *const tines_pose, f64, f64, f64, *mut tines_str) -> bool,
    pub move_velocity:
        unsafe extern "C" fn(*mut c_void, *const tines_twist, f64, f64, *mut tines_str) -> bool,
    pub stop: unsafe extern "C" fn(*mut c_void, *mut tines_str) -> bool,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct tines_intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_frame {
    pub stamp: f64,
    pub rgb: tines_tensor,
    pub depth: tines_tensor,
    pub intrinsics: tines_intrinsics,
    pub camera_to_robot: tines_pose,
    pub token: *mut c_void,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_camera_vtable {
    pub struct_size: u32,
    pub capture: unsafe extern "C" fn(*mut c_void, *mut tines_frame, *mut tines_str) -> bool,
    pub release_frame: unsafe extern "C" fn(*mut c_void, *mut c_void),
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct tines_ft_sample {
    pub stamp: f64,
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

pub type tines_ft_health = u32;
pub const TINES_FT_HEALTHY: tines_ft_health = 0;
pub const TINES_FT_STALE: tines_ft_health = 1;
pub const TINES_FT_NOT_STARTED: tines_ft_health = 2;
pub const TINES_FT_FAULT: tines_ft_health = 3;

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_ft_vtable {
    pub struct_size: u32,
    pub read: unsafe extern "C" fn(*mut c_void, *mut tines_ft_sample, usize, f64) -> usize,
    pub tare: unsafe extern "C" fn(*mut c_void, *mut tines_str) -> bool,
    pub health: unsafe extern "C" fn(*mut c_void, *mut tines_str) -> tines_ft_health,
    pub rate_hz: unsafe extern "C" fn(*mut c_void) -> f64,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct tines_plugin_descriptor {
    pub abi_version: u32,
    pub descriptor_size: u32,
    pub node_type_size: u32,
    pub port_spec_size: u32,
    pub value_size: u32,
    pub service_type_size: u32,
    pub host_api_size: u32,
    pub name: tines_str,
    pub version: tines_str,
    pub nodes: *const tines_node_type,
    pub n_nodes: usize,
    pub services: *const tines_service_type,
    pub n_services: usize,
    /// Called once after the host has checked the descriptor, before any node or service
    /// is created; false (with `error` filled) refuses the plugin. May be NULL.
    pub init: Option<unsafe extern "C" fn(*const tines_host_api, *mut tines_str) -> bool>,
    /// Called once before the library is unloaded, after everything it created is gone.
    /// May be NULL.
    pub shutdown: Option<unsafe extern "C" fn()>,
}

// SAFETY: a plain C view or table: the ABI's rules (tines_plugin.h) say who may read what it points
// at and when; it owns nothing, so moving or sharing it across threads shares only read-only
// addresses.
unsafe impl Sync for tines_plugin_descriptor {}

pub type tines_plugin_entry_fn = unsafe extern "C" fn() -> *const tines_plugin_descriptor;

/// The optional second symbol: the enum names a plugin registers for int ports and scripts
/// (BehaviorTree.CPP's `registerScriptingEnum`).
pub const TINES_ENUMS_SYMBOL: &[u8] = b"tines_plugin_enums";

/// One enum name and its value.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct tines_enum_value {
    pub name: tines_str,
    pub value: i64,
}

/// `tines_plugin_enums`: writes the table's length to `count` and returns the table (static,
/// owned by the plugin).
pub type tines_plugin_enums_fn = unsafe extern "C" fn(count: *mut usize) -> *const tines_enum_value;

/// The sizes a descriptor must carry, as this crate lays the structs out.
pub const fn expected_sizes() -> [u32; 6] {
    [
        std::mem::size_of::<tines_plugin_descriptor>() as u32,
        std::mem::size_of::<tines_node_type>() as u32,
        std::mem::size_of::<tines_port_spec>() as u32,
        std::mem::size_of::<tines_value>() as u32,
        std::mem::size_of::<tines_service_type>() as u32,
        std::mem::size_of::<tines_host_api>() as u32,
    ]
}

/// One struct of the ABI as this crate lays it out: its C name, size, alignment, and each
/// field's C name and offset. The test `tests/layout.rs` compiles the header and compares
/// every number, so the header and this mirror cannot drift apart silently.
pub struct StructLayout {
    pub name: &'static str,
    pub size: usize,
    pub align: usize,
    pub fields: Vec<(&'static str, usize)>,
}

macro_rules! layout {
    ($t:ident { $($f:ident $(: $c:ident)?),* $(,)? }) => {{
        // Destructures without `..`: a Rust field missing from the table does not compile.
        #[allow(dead_code)]
        fn every_field_listed(v: &$t) {
            let $t { $($f: _),* } = v;
        }
        StructLayout {
            name: stringify!($t),
            size: std::mem::size_of::<$t>(),
            align: std::mem::align_of::<$t>(),
            fields: vec![$((layout!(@name $f $($c)?), std::mem::offset_of!($t, $f))),*],
        }
    }};
    (@name $f:ident) => { stringify!($f) };
    (@name $f:ident $c:ident) => { stringify!($c) };
}

/// Every struct of the ABI, field by field (see [`StructLayout`]).
pub fn layout_table() -> Vec<StructLayout> {
    vec![
        layout!(tines_str { ptr, len }),
        layout!(tines_pose {
            position,
            orientation
        }),
        layout!(tines_tensor {
            dtype,
            shape,
            ndim,
            data,
            len
        }),
        layout!(tines_list { items, len }),
        layout!(tines_value { ty: type, as_: as }),
        layout!(tines_interface {
            name,
            version,
            vtable_size
        }),
        layout!(tines_service_ref { vtable, handle }),
        layout!(tines_host_api {
            abi_version,
            struct_size,
            get_input,
            set_output,
            set_failure,
            ctx_now,
            ctx_path,
            init_literal,
            init_path,
            init_config,
            init_error,
            get_service,
            now,
            log,
            span_new,
            span_enter,
            span_exit,
            span_close,
            init_base_dir,
            event
        }),
        layout!(tines_field { key, value }),
        layout!(tines_port_spec { name, ty: type, dir, default_value, optional, doc }),
        layout!(tines_node_type {
            name,
            kind,
            doc,
            ports,
            n_ports,
            create,
            tick,
            halt,
            destroy
        }),
        layout!(tines_service_type {
            name,
            interface,
            doc,
            create,
            vtable,
            destroy
        }),
        layout!(tines_twist { linear, angular }),
        layout!(tines_robot_state {
            stamp,
            pose,
            velocity,
            motion,
            guard_force,
            workspace_min,
            workspace_max,
            max_speed,
            max_angular_speed
        }),
        layout!(tines_robot_vtable {
            struct_size,
            state,
            move_to,
            move_velocity,
            stop
        }),
        layout!(tines_intrinsics {
            fx,
            fy,
            cx,
            cy,
            width,
            height
        }),
        layout!(tines_frame {
            stamp,
            rgb,
            depth,
            intrinsics,
            camera_to_robot,
            token
        }),
        layout!(tines_camera_vtable {
            struct_size,
            capture,
            release_frame
        }),
        layout!(tines_ft_sample {
            stamp,
            force,
            torque
        }),
        layout!(tines_ft_vtable {
            struct_size,
            read,
            tare,
            health,
            rate_hz
        }),
        layout!(tines_plugin_descriptor {
            abi_version,
            descriptor_size,
            node_type_size,
            port_spec_size,
            value_size,
            service_type_size,
            host_api_size,
            name,
            version,
            nodes,
            n_nodes,
            services,
            n_services,
            init,
            shutdown
        }),
        layout!(tines_enum_value { name, value }),
    ]
}

/// The enum types' sizes (C enums; `u32` here).
pub fn enum_type_sizes() -> Vec<(&'static str, usize)> {
    vec![
        ("tines_status", std::mem::size_of::<tines_status>()),
        ("tines_type", std::mem::size_of::<tines_type>()),
        ("tines_dir", std::mem::size_of::<tines_dir>()),
        ("tines_kind", std::mem::size_of::<tines_kind>()),
        ("tines_dtype", std::mem::size_of::<tines_dtype>()),
        ("tines_level", std::mem::size_of::<tines_level>()),
        ("tines_motion", std::mem::size_of::<tines_motion>()),
        ("tines_ft_health", std::mem::size_of::<tines_ft_health>()),
    ]
}

/// Every enum constant and version number, for the same test.
pub fn constant_table() -> Vec<(&'static str, i64)> {
    vec![
        ("TINES_ABI_VERSION", i64::from(TINES_ABI_VERSION)),
        ("TINES_SUCCESS", i64::from(TINES_SUCCESS)),
        ("TINES_FAILURE", i64::from(TINES_FAILURE)),
        ("TINES_RUNNING", i64::from(TINES_RUNNING)),
        ("TINES_SKIPPED", i64::from(TINES_SKIPPED)),
        ("TINES_TYPE_BOOL", i64::from(TINES_TYPE_BOOL)),
        ("TINES_TYPE_INT", i64::from(TINES_TYPE_INT)),
        ("TINES_TYPE_FLOAT", i64::from(TINES_TYPE_FLOAT)),
        ("TINES_TYPE_STRING", i64::from(TINES_TYPE_STRING)),
        ("TINES_TYPE_POSE", i64::from(TINES_TYPE_POSE)),
        ("TINES_TYPE_TENSOR", i64::from(TINES_TYPE_TENSOR)),
        ("TINES_TYPE_LIST", i64::from(TINES_TYPE_LIST)),
        ("TINES_TYPE_ANY", i64::from(TINES_TYPE_ANY)),
        ("TINES_DIR_IN", i64::from(TINES_DIR_IN)),
        ("TINES_DIR_OUT", i64::from(TINES_DIR_OUT)),
        ("TINES_DIR_INOUT", i64::from(TINES_DIR_INOUT)),
        ("TINES_KIND_ACTION", i64::from(TINES_KIND_ACTION)),
        ("TINES_KIND_CONDITION", i64::from(TINES_KIND_CONDITION)),
        ("TINES_KIND_DECORATOR", i64::from(TINES_KIND_DECORATOR)),
        ("TINES_DTYPE_F32", i64::from(TINES_DTYPE_F32)),
        ("TINES_DTYPE_U8", i64::from(TINES_DTYPE_U8)),
        ("TINES_LEVEL_ERROR", i64::from(TINES_LEVEL_ERROR)),
        ("TINES_LEVEL_WARN", i64::from(TINES_LEVEL_WARN)),
        ("TINES_LEVEL_INFO", i64::from(TINES_LEVEL_INFO)),
        ("TINES_LEVEL_DEBUG", i64::from(TINES_LEVEL_DEBUG)),
        ("TINES_LEVEL_TRACE", i64::from(TINES_LEVEL_TRACE)),
        ("TINES_ROBOT_VERSION", i64::from(TINES_ROBOT_VERSION)),
        ("TINES_CAMERA_VERSION", i64::from(TINES_CAMERA_VERSION)),
        ("TINES_FT_VERSION", i64::from(TINES_FT_VERSION)),
        ("TINES_MOTION_IDLE", i64::from(TINES_MOTION_IDLE)),
        ("TINES_MOTION_MOVING", i64::from(TINES_MOTION_MOVING)),
        ("TINES_MOTION_REACHED", i64::from(TINES_MOTION_REACHED)),
        (
            "TINES_MOTION_GUARD_TRIPPED",
            i64::from(TINES_MOTION_GUARD_TRIPPED),
        ),
        ("TINES_MOTION_STOPPED", i64::from(TINES_MOTION_STOPPED)),
        ("TINES_MOTION_FAULT", i64::from(TINES_MOTION_FAULT)),
        ("TINES_FT_HEALTHY", i64::from(TINES_FT_HEALTHY)),
        ("TINES_FT_STALE", i64::from(TINES_FT_STALE)),
        ("TINES_FT_NOT_STARTED", i64::from(TINES_FT_NOT_STARTED)),
        ("TINES_FT_FAULT", i64::from(TINES_FT_FAULT)),
    ]
}

/// Path of the C header, for build scripts and tests that compile C plugins.
pub const HEADER_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/include");
