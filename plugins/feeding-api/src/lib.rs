//! # tines-feeding
//!
//! Interfaces that feeding plugins share but the core does not define, because the
//! core knows no food: the people of the paper's protocol.
//!
//! - **Operator** does what the human does in the paper: takes an acquired bite off the
//!   fork, and removes an item from the plate after 3 failed attempts.
//! - **Annotator** gives the label a person would give the item at a point (hard →
//!   `vertical`, soft → `angled`), and, when it knows them, the item's food and height:
//!   metadata of a recorded dataset (per-food held-out accuracy), read by no node or model.
//! - **[`fork`]**: the fork's pose convention (roll γ about the vertical, pitch β of the
//!   tines) on the core's Cartesian Robot, for skills and fork robots alike.
//!
//! A simulator serves them from its world; on hardware a small driver can ask a person
//! at a console. They cross plugin boundaries as C vtables like the core's interfaces.

#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod fork;
pub mod servo;

use std::ffi::c_void;

use tines_abi as abi;
use tines_sdk::services::{guard_bool, put_error, take_error, vtable_of, Service};

pub const OPERATOR: &str = "Operator";
pub const ANNOTATOR: &str = "Annotator";

/// SPANet's six skewering primitives (Feng et al. 2019): pitch family × fork roll relative
/// to the item's major axis (`_0` tines along it, `_90` across). The skills' `Skewer` runs
/// them by these names; a SPANet model's `scores` are in this order.
pub const SPANET_PRIMITIVES: [&str; 6] = [
    "vertical_0",
    "vertical_90",
    "tilted_vertical_0",
    "tilted_vertical_90",
    "tilted_angled_0",
    "tilted_angled_90",
];

/// C layout of the Operator interface.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct OperatorVtable {
    pub struct_size: u32,
    pub remove_from_fork: unsafe extern "C" fn(*mut c_void, *mut abi::tines_str) -> bool,
    /// Removes the item nearest `point` (robot frame, m) from the plate.
    pub remove_item_at:
        unsafe extern "C" fn(*mut c_void, *const [f64; 3], *mut abi::tines_str) -> bool,
}

/// C layout of the Annotator interface.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct AnnotatorVtable {
    pub struct_size: u32,
    /// Writes the label ("vertical" or "angled") of the item under `point`; false with
    /// a message if there is none.
    pub label_at: unsafe extern "C" fn(
        *mut c_void,
        *const [f64; 3],
        *mut abi::tines_str,
        *mut abi::tines_str,
    ) -> bool,
    /// Names the food of the item under `point` and writes its height above the plate (m);
    /// an empty name (height NaN) when the annotator does not know; false with a message if
    /// there is no item.
    pub item_at: unsafe extern "C" fn(
        *mut c_void,
        *const [f64; 3],
        *mut abi::tines_str,
        *mut f64,
        *mut abi::tines_str,
    ) -> bool,
}

/// What an annotator knows of an item besides its label (dataset metadata only).
#[derive(Clone, Debug, PartialEq)]
pub struct ItemAnnotation {
    pub food: String,
    /// Highest point above the plate, m.
    pub height_m: f64,
}

/// Implemented by whoever plays the operator.
pub trait OperatorService: Send + Sync + Sized + 'static {
    fn remove_from_fork(&self) -> Result<(), String>;
    fn remove_item_at(&self, point: [f64; 3]) -> Result<(), String>;
}

/// Implemented by whoever plays the annotator.
pub trait AnnotatorService: Send + Sync + Sized + 'static {
    fn label_at(&self, point: [f64; 3]) -> Result<String, String>;
    /// The food and height of the item under `point`; `Ok(None)` when this annotator does
    /// not know them (a person asked only for hard or soft).
    fn item_at(&self, point: [f64; 3]) -> Result<Option<ItemAnnotation>, String> {
        let _ = point;
        Ok(None)
    }
}

pub struct OperatorVt<T>(std::marker::PhantomData<T>);

impl<T: OperatorService> OperatorVt<T> {
    pub const VTABLE: OperatorVtable = OperatorVtable {
        struct_size: std::mem::size_of::<OperatorVtable>() as u32,
        remove_from_fork: Self::remove_from_fork,
        remove_item_at: Self::remove_item_at,
    };

    unsafe extern "C" fn remove_from_fork(h: *mut c_void, err: *mut abi::tines_str) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            guard_bool(err, || s.remove_from_fork())
        }
    }

    unsafe extern "C" fn remove_item_at(
        h: *mut c_void,
        p: *const [f64; 3],
        err: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            guard_bool(err, || s.remove_item_at(*p))
        }
    }
}

pub struct AnnotatorVt<T>(std::marker::PhantomData<T>);

impl<T: AnnotatorService> AnnotatorVt<T> {
    pub const VTABLE: AnnotatorVtable = AnnotatorVtable {
        struct_size: std::mem::size_of::<AnnotatorVtable>() as u32,
        label_at: Self::label_at,
        item_at: Self::item_at,
    };

    unsafe extern "C" fn label_at(
        h: *mut c_void,
        p: *const [f64; 3],
        out: *mut abi::tines_str,
        err: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            let mut label = String::new();
            let ok = guard_bool(err, || {
                label = s.label_at(*p)?;
                Ok(())
            });
            if ok {
                put_error(out, label);
            }
            ok
        }
    }

    unsafe extern "C" fn item_at(
        h: *mut c_void,
        p: *const [f64; 3],
        food: *mut abi::tines_str,
        height: *mut f64,
        err: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            let mut found = None;
            let ok = guard_bool(err, || {
                found = s.item_at(*p)?;
                Ok(())
            });
            if ok {
                let (name, h_m) = found.map_or((String::new(), f64::NAN), |a| (a.food, a.height_m));
                put_error(food, name);
                *height = h_m;
            }
            ok
        }
    }
}

/// Declares an Operator service type: `operator_service::<MyOperator>("SimOperator", "...")`.
/// `T` must also implement `tines_sdk::services::CustomService` (its constructor).
pub fn operator_service<T: OperatorService + tines_sdk::services::CustomService>(
    name: &'static str,
    doc: &'static str,
) -> tines_sdk::ServiceDecl {
    tines_sdk::services::custom_service::<T, Operator>(name, doc, &OperatorVt::<T>::VTABLE)
}

/// Declares an Annotator service type.
pub fn annotator_service<T: AnnotatorService + tines_sdk::services::CustomService>(
    name: &'static str,
    doc: &'static str,
) -> tines_sdk::ServiceDecl {
    tines_sdk::services::custom_service::<T, Annotator>(name, doc, &AnnotatorVt::<T>::VTABLE)
}

/// The configured operator, as nodes use it: `init.service::<Operator>("operator")`.
#[derive(Clone, Copy)]
pub struct Operator {
    vt: &'static OperatorVtable,
    h: *mut c_void,
}

// SAFETY: services are thread-safe by contract (`OperatorService: Send + Sync`).
unsafe impl Send for Operator {}
// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (thread-safe by the interface's contract: the
// service traits are `Send + Sync`), and every out-parameter is a local valid for the call.
unsafe impl Sync for Operator {}

impl Service for Operator {
    const INTERFACE: &'static str = OPERATOR;
    const VERSION: u32 = 1;
    type Vtable = OperatorVtable;
    unsafe fn from_ref(r: abi::tines_service_ref) -> Result<Self, String> {
        // SAFETY: the host found `r` for this interface, version and table size.
        let vt = unsafe { vtable_of::<Self>(&r) }?;
        Ok(Operator { vt, h: r.handle })
    }
}

impl Operator {
    pub fn remove_from_fork(&self) -> Result<(), String> {
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (thread-safe by the
        // interface's contract: the service traits are `Send + Sync`), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.remove_from_fork)(self.h, &mut e) } {
            Ok(())
        } else {
            Err(take_error(e))
        }
    }

    pub fn remove_item_at(&self, point: [f64; 3]) -> Result<(), String> {
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (thread-safe by the
        // interface's contract: the service traits are `Send + Sync`), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.remove_item_at)(self.h, &point, &mut e) } {
            Ok(())
        } else {
            Err(take_error(e))
        }
    }
}

/// The configured annotator, as nodes use it.
#[derive(Clone, Copy)]
pub struct Annotator {
    vt: &'static AnnotatorVtable,
    h: *mut c_void,
}

// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (thread-safe by the interface's contract: the
// service traits are `Send + Sync`), and every out-parameter is a local valid for the call.
unsafe impl Send for Annotator {}
// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (thread-safe by the interface's contract: the
// service traits are `Send + Sync`), and every out-parameter is a local valid for the call.
unsafe impl Sync for Annotator {}

impl Service for Annotator {
    const INTERFACE: &'static str = ANNOTATOR;
    /// 2: `item_at` added.
    const VERSION: u32 = 2;
    type Vtable = AnnotatorVtable;
    unsafe fn from_ref(r: abi::tines_service_ref) -> Result<Self, String> {
        // SAFETY: the host found `r` for this interface, version and table size.
        let vt = unsafe { vtable_of::<Self>(&r) }?;
        Ok(Annotator { vt, h: r.handle })
    }
}

impl Annotator {
    pub fn label_at(&self, point: [f64; 3]) -> Result<String, String> {
        let mut e = abi::tines_str::EMPTY;
        let mut out = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (thread-safe by the
        // interface's contract: the service traits are `Send + Sync`), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.label_at)(self.h, &point, &mut out, &mut e) } {
            // SAFETY: `vt` is a function table the host handed out for this interface after
            // checking its name, version and size, `h` that service's live handle (thread-safe by
            // the interface's contract: the service traits are `Send + Sync`), and every
            // out-parameter is a local valid for the call.
            Ok(unsafe { out.to_string_lossy() })
        } else {
            Err(take_error(e))
        }
    }

    /// The food and height of the item under `point`, if the annotator knows them.
    pub fn item_at(&self, point: [f64; 3]) -> Result<Option<ItemAnnotation>, String> {
        let mut e = abi::tines_str::EMPTY;
        let mut food = abi::tines_str::EMPTY;
        let mut height = f64::NAN;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (thread-safe by the
        // interface's contract: the service traits are `Send + Sync`), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.item_at)(self.h, &point, &mut food, &mut height, &mut e) } {
            // SAFETY: as above; the view the provider wrote is valid until our next call.
            let food = unsafe { food.to_string_lossy() };
            Ok((!food.is_empty()).then_some(ItemAnnotation {
                food,
                height_m: height,
            }))
        } else {
            Err(take_error(e))
        }
    }
}
