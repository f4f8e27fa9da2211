//! The core's hardware interfaces, from both sides: a driver plugin implements
//! [`RobotService`], [`CameraService`] or [`ForceTorqueService`]; any node of any plugin
//! uses a configured service through [`Robot`], [`Camera`] or [`ForceTorque`], by name.
//!
//! Which implementation serves a name lives in config (`config/sim.yaml` against a
//! lab's `config/real.yaml`), so moving to hardware changes config, not trees.

use std::cell::RefCell;
use std::ffi::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};

use nalgebra::Isometry3;
use tines_abi as abi;

use crate::ctx::Init;
use crate::decl::{destroy_box, guarded_create, panic_message, ServiceDecl};
use crate::value::{pose_from_abi, pose_to_abi, TensorView};

/// A tool frame's pose as the Robot interface carries it: position (m) and unit quaternion
/// `[x, y, z, w]`, robot frame. [`crate::value::pose_from_abi`] turns it into an
/// `Isometry3`; an application's own convention (the fork's roll and pitch) lives in its
/// interface crate.
pub type ToolPose = abi::tines_pose;
/// A tool frame's velocity: linear (m/s) and angular velocity vector (rad/s), robot frame.
pub type Twist = abi::tines_twist;
pub type FtSample = abi::tines_ft_sample;
pub type Intrinsics = abi::tines_intrinsics;

/// A service client type: what `Init::service` can look up. Its interface is named,
/// versioned and sized: the host hands out a service only when the provider declared the
/// same name, version and function-table size (`Vtable`) as the client was built with.
pub trait Service: Sized {
    const INTERFACE: &'static str;
    /// Bump on any incompatible change of `Vtable` (a function added, removed or changed).
    const VERSION: u32;
    /// The interface's `#[repr(C)]` function table.
    type Vtable: 'static;
    /// # Safety
    /// `r` must come from the host for this interface.
    unsafe fn from_ref(r: abi::tines_service_ref) -> Result<Self, String>;
}

/// The ABI's description of `S`'s interface, as provider and client declare it.
pub fn interface_of<S: Service>() -> abi::tines_interface {
    abi::tines_interface {
        name: abi::tines_str::from_static(S::INTERFACE),
        version: S::VERSION,
        vtable_size: std::mem::size_of::<S::Vtable>() as u32,
    }
}

/// The function table a service reference points at, refused when NULL.
///
/// # Safety
/// `r` must come from the host for `S`'s interface, whose version and table size the host
/// has checked; the table lives as long as the service.
pub unsafe fn vtable_of<S: Service>(
    r: &abi::tines_service_ref,
) -> Result<&'static S::Vtable, String> {
    // SAFETY: the caller's contract: a table of this interface, alive as long as the host.
    unsafe { r.vtable.cast::<S::Vtable>().as_ref() }
        .ok_or_else(|| format!("the {} service has no function table", S::INTERFACE))
}

pub(crate) fn lookup<S: Service>(host: &abi::tines_host_api, name: &str) -> Result<S, String> {
    let mut r = abi::tines_service_ref {
        vtable: std::ptr::null(),
        handle: std::ptr::null_mut(),
    };
    let want = interface_of::<S>();
    let mut err = abi::tines_str::EMPTY;
    // SAFETY: every pointer is valid for the call; the error view is read before the
    // next host call.
    let found =
        unsafe { (host.get_service)(abi::tines_str::borrow(name), &want, &mut r, &mut err) };
    if !found {
        // SAFETY: the host's error view is valid until its next call on this thread.
        let why = unsafe { err.to_string_lossy() };
        return Err(if why.is_empty() {
            format!(
                "no service `{name}` implementing {} is configured",
                S::INTERFACE
            )
        } else {
            why
        });
    }
    // SAFETY: the host found `r` for this interface, version and table size.
    unsafe { S::from_ref(r) }
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Stores `msg` where an `error` out-parameter can point until the next call.
///
/// # Safety
/// `out` must be NULL or point at writable memory.
pub unsafe fn put_error(out: *mut abi::tines_str, msg: String) {
    // SAFETY: `out` is NULL or writable (this function's contract); the view points into this
    // thread's buffer.
    unsafe {
        LAST_ERROR.with(|e| {
            *e.borrow_mut() = msg;
            if let Some(o) = out.as_mut() {
                *o = abi::tines_str::borrow(&e.borrow());
            }
        });
    }
}

/// Runs a service call for a C vtable: an error or a panic becomes `false` with the
/// message in `out` (valid until the next call on this thread).
///
/// # Safety
/// `out` must be NULL or point at writable memory.
pub unsafe fn guard_bool(out: *mut abi::tines_str, f: impl FnOnce() -> Result<(), String>) -> bool {
    // SAFETY: `out` is NULL or writable (this function's contract).
    unsafe {
        match catch_unwind(AssertUnwindSafe(f)) {
            Ok(Ok(())) => true,
            Ok(Err(e)) => {
                put_error(out, e);
                false
            }
            Err(p) => {
                put_error(out, format!("service panicked: {}", panic_message(&*p)));
                false
            }
        }
    }
}

/// The message a failed vtable call left in its `error` out-parameter.
pub fn take_error(e: abi::tines_str) -> String {
    // SAFETY: `vt` is a function table the host handed out for this interface after checking its
    // name, version and size, `h` that service's live handle (services outlive the nodes that use
    // them and are thread-safe by the ABI's contract), and every out-parameter is a local valid for
    // the call.
    let s = unsafe { e.to_string_lossy() };
    if s.is_empty() {
        "the service reported an error without a message".into()
    } else {
        s
    }
}

/// Refuses a vtable whose `struct_size` is not the one this plugin was built with.
pub fn check_vtable(size: u32, want: usize, iface: &str) -> Result<(), String> {
    if size as usize == want {
        Ok(())
    } else {
        Err(format!("service implements {iface} with a function table of {size} bytes; this plugin expects {want}"))
    }
}

// ---- Robot --------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    Idle,
    Moving,
    Reached,
    GuardTripped,
    Stopped,
    Fault,
}

impl Motion {
    pub fn from_abi(m: abi::tines_motion) -> Self {
        match m {
            abi::TINES_MOTION_IDLE => Motion::Idle,
            abi::TINES_MOTION_MOVING => Motion::Moving,
            abi::TINES_MOTION_REACHED => Motion::Reached,
            abi::TINES_MOTION_GUARD_TRIPPED => Motion::GuardTripped,
            abi::TINES_MOTION_STOPPED => Motion::Stopped,
            _ => Motion::Fault,
        }
    }

    pub fn to_abi(self) -> abi::tines_motion {
        match self {
            Motion::Idle => abi::TINES_MOTION_IDLE,
            Motion::Moving => abi::TINES_MOTION_MOVING,
            Motion::Reached => abi::TINES_MOTION_REACHED,
            Motion::GuardTripped => abi::TINES_MOTION_GUARD_TRIPPED,
            Motion::Stopped => abi::TINES_MOTION_STOPPED,
            Motion::Fault => abi::TINES_MOTION_FAULT,
        }
    }
}

pub type RobotState = abi::tines_robot_state;

/// Checks a commanded tool pose: finite numbers and a unit quaternion (norm within 1e-6).
/// The SDK runs it before a Rust driver's `move_to`; C drivers check the same themselves.
pub fn check_tool_pose(p: &ToolPose) -> Result<(), String> {
    if p.position
        .iter()
        .chain(&p.orientation)
        .any(|x| !x.is_finite())
    {
        return Err(format!("target pose has a non-finite number: {p:?}"));
    }
    let norm = p.orientation.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-6 {
        return Err(format!(
            "target orientation {:?} is not a unit quaternion (norm {norm})",
            p.orientation
        ));
    }
    Ok(())
}

/// Implemented by robot drivers: Cartesian control of the tool frame.
pub trait RobotService: Send + Sync + Sized + 'static {
    fn create(init: &Init) -> Result<Self, String>;
    fn state(&self) -> Result<RobotState, String>;
    /// Starts a guarded move; `force_limit` None means unguarded. The guard stops the
    /// motion within one control period when the sensed force exceeds the limit. A guard is
    /// only as good as its force reading: a driver refuses a guarded move (Err, naming the
    /// sensor) while that reading is stale, and stops a guarded motion in progress with
    /// [`Motion::Fault`] once it goes stale. Unguarded moves do not depend on the sensor.
    /// `target` has passed [`check_tool_pose`].
    fn move_to(
        &self,
        target: &ToolPose,
        max_speed: f64,
        max_angular_speed: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String>;
    /// Holds `twist` for `duration` seconds, guarded like `move_to`.
    fn move_velocity(
        &self,
        twist: &Twist,
        duration: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String>;
    fn stop(&self) -> Result<(), String>;
}

struct RobotVt<T>(std::marker::PhantomData<T>);

impl<T: RobotService> RobotVt<T> {
    const VTABLE: abi::tines_robot_vtable = abi::tines_robot_vtable {
        struct_size: std::mem::size_of::<abi::tines_robot_vtable>() as u32,
        state: Self::state,
        move_to: Self::move_to,
        move_velocity: Self::move_velocity,
        stop: Self::stop,
    };

    unsafe extern "C" fn state(
        h: *mut c_void,
        out: *mut abi::tines_robot_state,
        err: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            guard_bool(err, || {
                *out = s.state()?;
                Ok(())
            })
        }
    }

    unsafe extern "C" fn move_to(
        h: *mut c_void,
        target: *const abi::tines_pose,
        v: f64,
        w: f64,
        f: f64,
        err: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            let target = &*target;
            guard_bool(err, || {
                check_tool_pose(target)?;
                s.move_to(target, v, w, (f > 0.0).then_some(f))
            })
        }
    }

    unsafe extern "C" fn move_velocity(
        h: *mut c_void,
        twist: *const abi::tines_twist,
        d: f64,
        f: f64,
        err: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            guard_bool(err, || s.move_velocity(&*twist, d, (f > 0.0).then_some(f)))
        }
    }

    unsafe extern "C" fn stop(h: *mut c_void, err: *mut abi::tines_str) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            guard_bool(err, || s.stop())
        }
    }

    unsafe extern "C" fn create(
        host: *const abi::tines_host_api,
        init: *mut abi::tines_init,
    ) -> *mut c_void {
        // SAFETY: the host passes its table and a creation context live for this call.
        unsafe { guarded_create(host, init, T::create) }
    }
}

/// Declares a robot service type for `export_plugin!`.
pub fn robot_service<T: RobotService>(name: &'static str, doc: &'static str) -> ServiceDecl {
    ServiceDecl {
        name,
        interface: interface_of::<Robot>(),
        doc,
        create: RobotVt::<T>::create,
        vtable: (&RobotVt::<T>::VTABLE as *const abi::tines_robot_vtable).cast(),
        destroy: destroy_box::<T>,
    }
}

/// A configured robot, as nodes use it.
#[derive(Clone, Copy)]
pub struct Robot {
    vt: &'static abi::tines_robot_vtable,
    h: *mut c_void,
}

// SAFETY: services are required to be thread-safe (`RobotService: Send + Sync`, and the
// ABI documents the same for C services); the handle lives as long as the host.
unsafe impl Send for Robot {}
// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (services outlive the nodes that use them and
// are thread-safe by the ABI's contract), and every out-parameter is a local valid for the call.
unsafe impl Sync for Robot {}

impl Service for Robot {
    const INTERFACE: &'static str = "Robot";
    const VERSION: u32 = abi::TINES_ROBOT_VERSION;
    type Vtable = abi::tines_robot_vtable;
    unsafe fn from_ref(r: abi::tines_service_ref) -> Result<Self, String> {
        // SAFETY: the caller's contract (a reference the host gave for this interface).
        let vt = unsafe { vtable_of::<Self>(&r) }?;
        check_vtable(
            vt.struct_size,
            std::mem::size_of::<abi::tines_robot_vtable>(),
            Self::INTERFACE,
        )?;
        Ok(Robot { vt, h: r.handle })
    }
}

impl Robot {
    pub fn state(&self) -> Result<RobotState, String> {
        let mut out = RobotState::default();
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.state)(self.h, &mut out, &mut e) } {
            Ok(out)
        } else {
            Err(take_error(e))
        }
    }

    pub fn move_to(
        &self,
        target: &ToolPose,
        max_speed: f64,
        max_angular_speed: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        if unsafe {
            (self.vt.move_to)(
                self.h,
                target,
                max_speed,
                max_angular_speed,
                force_limit.unwrap_or(0.0),
                &mut e,
            )
        } {
            Ok(())
        } else {
            Err(take_error(e))
        }
    }

    pub fn move_velocity(
        &self,
        twist: &Twist,
        duration: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        if unsafe {
            (self.vt.move_velocity)(self.h, twist, duration, force_limit.unwrap_or(0.0), &mut e)
        } {
            Ok(())
        } else {
            Err(take_error(e))
        }
    }

    pub fn stop(&self) -> Result<(), String> {
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.stop)(self.h, &mut e) } {
            Ok(())
        } else {
            Err(take_error(e))
        }
    }
}

// ---- Camera -------------------------------------------------------------------------

/// A frame a camera driver produces.
pub struct OwnedFrame {
    pub stamp: f64,
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
    /// Metres along the optical axis, `width * height` values, or empty.
    pub depth: Vec<f32>,
    pub intrinsics: Intrinsics,
    pub camera_to_robot: Isometry3<f64>,
}

struct FrameBox {
    frame: OwnedFrame,
    rgb_shape: [usize; 3],
    depth_shape: [usize; 2],
}

/// Implemented by camera drivers.
pub trait CameraService: Send + Sync + Sized + 'static {
    fn create(init: &Init) -> Result<Self, String>;
    fn capture(&self) -> Result<OwnedFrame, String>;
}

struct CameraVt<T>(std::marker::PhantomData<T>);

impl<T: CameraService> CameraVt<T> {
    const VTABLE: abi::tines_camera_vtable = abi::tines_camera_vtable {
        struct_size: std::mem::size_of::<abi::tines_camera_vtable>() as u32,
        capture: Self::capture,
        release_frame: Self::release,
    };

    unsafe extern "C" fn capture(
        h: *mut c_void,
        out: *mut abi::tines_frame,
        err: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            guard_bool(err, || {
                let frame = s.capture()?;
                let b = Box::new(FrameBox {
                    rgb_shape: [frame.height, frame.width, 3],
                    depth_shape: [frame.height, frame.width],
                    frame,
                });
                let rgb = abi::tines_tensor {
                    dtype: abi::TINES_DTYPE_U8,
                    shape: b.rgb_shape.as_ptr(),
                    ndim: 3,
                    data: b.frame.rgb.as_ptr().cast(),
                    len: b.frame.rgb.len(),
                };
                let depth = if b.frame.depth.is_empty() {
                    abi::tines_tensor::EMPTY
                } else {
                    abi::tines_tensor {
                        dtype: abi::TINES_DTYPE_F32,
                        shape: b.depth_shape.as_ptr(),
                        ndim: 2,
                        data: b.frame.depth.as_ptr().cast(),
                        len: b.frame.depth.len(),
                    }
                };
                let raw = abi::tines_frame {
                    stamp: b.frame.stamp,
                    rgb,
                    depth,
                    intrinsics: b.frame.intrinsics,
                    camera_to_robot: pose_to_abi(&b.frame.camera_to_robot),
                    token: std::ptr::null_mut(),
                };
                *out = raw;
                (*out).token = Box::into_raw(b).cast();
                Ok(())
            })
        }
    }

    unsafe extern "C" fn release(_h: *mut c_void, token: *mut c_void) {
        // SAFETY: `token` is the box `capture` leaked for this frame, returned once by the host.
        unsafe {
            if !token.is_null() {
                drop(Box::from_raw(token as *mut FrameBox));
            }
        }
    }

    unsafe extern "C" fn create(
        host: *const abi::tines_host_api,
        init: *mut abi::tines_init,
    ) -> *mut c_void {
        // SAFETY: the host passes its table and a creation context live for this call.
        unsafe { guarded_create(host, init, T::create) }
    }
}

pub fn camera_service<T: CameraService>(name: &'static str, doc: &'static str) -> ServiceDecl {
    ServiceDecl {
        name,
        interface: interface_of::<Camera>(),
        doc,
        create: CameraVt::<T>::create,
        vtable: (&CameraVt::<T>::VTABLE as *const abi::tines_camera_vtable).cast(),
        destroy: destroy_box::<T>,
    }
}

#[derive(Clone, Copy)]
pub struct Camera {
    vt: &'static abi::tines_camera_vtable,
    h: *mut c_void,
}

// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (services outlive the nodes that use them and
// are thread-safe by the ABI's contract), and every out-parameter is a local valid for the call.
unsafe impl Send for Camera {}
// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (services outlive the nodes that use them and
// are thread-safe by the ABI's contract), and every out-parameter is a local valid for the call.
unsafe impl Sync for Camera {}

impl Service for Camera {
    const INTERFACE: &'static str = "Camera";
    const VERSION: u32 = abi::TINES_CAMERA_VERSION;
    type Vtable = abi::tines_camera_vtable;
    unsafe fn from_ref(r: abi::tines_service_ref) -> Result<Self, String> {
        // SAFETY: the caller's contract (a reference the host gave for this interface).
        let vt = unsafe { vtable_of::<Self>(&r) }?;
        check_vtable(
            vt.struct_size,
            std::mem::size_of::<abi::tines_camera_vtable>(),
            Self::INTERFACE,
        )?;
        Ok(Camera { vt, h: r.handle })
    }
}

impl Camera {
    pub fn capture(&self) -> Result<Frame, String> {
        let mut raw = std::mem::MaybeUninit::<abi::tines_frame>::zeroed();
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.capture)(self.h, raw.as_mut_ptr(), &mut e) } {
            Ok(Frame {
                // SAFETY: `vt` is a function table the host handed out for this interface after
                // checking its name, version and size, `h` that service's live handle (services
                // outlive the nodes that use them and are thread-safe by the ABI's contract), and
                // every out-parameter is a local valid for the call.
                raw: unsafe { raw.assume_init() },
                cam: *self,
            })
        } else {
            Err(take_error(e))
        }
    }
}

/// A frame copied out of the camera's buffer, so the camera can reuse it and the pixels
/// outlive the call: what perception nodes keep and work on.
pub struct Snapshot {
    pub w: usize,
    pub h: usize,
    /// Row-major H×W×3 RGB.
    pub rgb: Vec<u8>,
    /// Metres along the optical axis, H×W; `None` when the camera gives no depth.
    pub depth: Option<Vec<f32>>,
    pub k: Intrinsics,
    pub cam_to_robot: Isometry3<f64>,
    pub stamp: f64,
}

impl Snapshot {
    /// The robot-frame point at pixel (u, v) (continuous coordinates) with depth z.
    pub fn deproject(&self, u: f64, v: f64, z: f64) -> Option<nalgebra::Point3<f64>> {
        crate::geometry::deproject(&self.k, &self.cam_to_robot, u, v, z)
    }

    /// The pixel (u, v) and depth at which a robot-frame point appears.
    pub fn project(&self, p: &nalgebra::Point3<f64>) -> Option<(f64, f64, f64)> {
        crate::geometry::project(&self.k, &self.cam_to_robot, p)
    }
}

impl Camera {
    /// Captures a frame and copies it out ([`Snapshot`]); refuses an RGB image that is not
    /// u8 H×W×3, and drops a depth image of the wrong size.
    pub fn snapshot(&self) -> Result<Snapshot, String> {
        let f = self
            .capture()
            .map_err(|e| format!("camera capture failed: {e}"))?;
        let rgb = f.rgb();
        let shape = rgb.shape();
        if shape.len() != 3 || shape[2] != 3 {
            return Err(format!(
                "camera gave an RGB image of shape {shape:?}, expected [H, W, 3]"
            ));
        }
        let (h, w) = (shape[0], shape[1]);
        let data = rgb.as_u8().ok_or("camera RGB image is not u8")?.to_vec();
        let depth = f
            .depth()
            .and_then(|d| d.as_f32().map(|s| s.to_vec()))
            .filter(|d| d.len() == w * h);
        Ok(Snapshot {
            w,
            h,
            rgb: data,
            depth,
            k: f.intrinsics(),
            cam_to_robot: f.camera_to_robot(),
            stamp: f.stamp(),
        })
    }
}

/// A captured frame; its pixels stay valid until it is dropped.
pub struct Frame {
    raw: abi::tines_frame,
    cam: Camera,
}

impl Frame {
    pub fn stamp(&self) -> f64 {
        self.raw.stamp
    }
    pub fn rgb(&self) -> TensorView<'_> {
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        unsafe { TensorView::new(self.raw.rgb) }
    }
    pub fn depth(&self) -> Option<TensorView<'_>> {
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        (self.raw.depth.len > 0).then(|| unsafe { TensorView::new(self.raw.depth) })
    }
    pub fn intrinsics(&self) -> Intrinsics {
        self.raw.intrinsics
    }
    pub fn camera_to_robot(&self) -> Isometry3<f64> {
        pose_from_abi(&self.raw.camera_to_robot)
    }
}

impl Drop for Frame {
    fn drop(&mut self) {
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        unsafe { (self.cam.vt.release_frame)(self.cam.h, self.raw.token) };
    }
}

// ---- Force/torque ---------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FtHealth {
    Healthy,
    Stale,
    NotStarted,
    Fault,
}

/// Implemented by F/T drivers. A driver's own thread usually feeds a crossbeam channel;
/// `read` drains it.
pub trait ForceTorqueService: Send + Sync + Sized + 'static {
    fn create(init: &Init) -> Result<Self, String>;
    /// Moves up to `out.len()` unread samples into `out`, oldest first, waiting up to
    /// `timeout` seconds for the first. Returns how many.
    fn read(&self, out: &mut [FtSample], timeout: f64) -> usize;
    fn tare(&self) -> Result<(), String>;
    fn health(&self) -> (FtHealth, String);
    fn rate_hz(&self) -> f64;
}

struct FtVt<T>(std::marker::PhantomData<T>);

impl<T: ForceTorqueService> FtVt<T> {
    const VTABLE: abi::tines_ft_vtable = abi::tines_ft_vtable {
        struct_size: std::mem::size_of::<abi::tines_ft_vtable>() as u32,
        read: Self::read,
        tare: Self::tare,
        health: Self::health,
        rate_hz: Self::rate,
    };

    unsafe extern "C" fn read(
        h: *mut c_void,
        out: *mut abi::tines_ft_sample,
        cap: usize,
        timeout: f64,
    ) -> usize {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            if out.is_null() || cap == 0 {
                return 0;
            }
            let buf = std::slice::from_raw_parts_mut(out, cap);
            catch_unwind(AssertUnwindSafe(|| s.read(buf, timeout)))
                .unwrap_or(0)
                .min(cap)
        }
    }

    unsafe extern "C" fn tare(h: *mut c_void, err: *mut abi::tines_str) -> bool {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            guard_bool(err, || s.tare())
        }
    }

    unsafe extern "C" fn health(
        h: *mut c_void,
        detail: *mut abi::tines_str,
    ) -> abi::tines_ft_health {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            match catch_unwind(AssertUnwindSafe(|| s.health())) {
                Ok((hl, d)) => {
                    put_error(detail, d);
                    match hl {
                        FtHealth::Healthy => abi::TINES_FT_HEALTHY,
                        FtHealth::Stale => abi::TINES_FT_STALE,
                        FtHealth::NotStarted => abi::TINES_FT_NOT_STARTED,
                        FtHealth::Fault => abi::TINES_FT_FAULT,
                    }
                }
                Err(p) => {
                    put_error(detail, format!("service panicked: {}", panic_message(&*p)));
                    abi::TINES_FT_FAULT
                }
            }
        }
    }

    unsafe extern "C" fn rate(h: *mut c_void) -> f64 {
        // SAFETY: the host calls an interface's table with a handle that this type's `create`
        // returned (a live `T`, shared between threads as `T: Sync` allows) and out-parameters
        // valid and writable for the call, as tines_plugin.h documents.
        unsafe {
            let s = &*(h as *const T);
            catch_unwind(AssertUnwindSafe(|| s.rate_hz())).unwrap_or(0.0)
        }
    }

    unsafe extern "C" fn create(
        host: *const abi::tines_host_api,
        init: *mut abi::tines_init,
    ) -> *mut c_void {
        // SAFETY: the host passes its table and a creation context live for this call.
        unsafe { guarded_create(host, init, T::create) }
    }
}

pub fn force_torque_service<T: ForceTorqueService>(
    name: &'static str,
    doc: &'static str,
) -> ServiceDecl {
    ServiceDecl {
        name,
        interface: interface_of::<ForceTorque>(),
        doc,
        create: FtVt::<T>::create,
        vtable: (&FtVt::<T>::VTABLE as *const abi::tines_ft_vtable).cast(),
        destroy: destroy_box::<T>,
    }
}

#[derive(Clone, Copy)]
pub struct ForceTorque {
    vt: &'static abi::tines_ft_vtable,
    h: *mut c_void,
}

// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (services outlive the nodes that use them and
// are thread-safe by the ABI's contract), and every out-parameter is a local valid for the call.
unsafe impl Send for ForceTorque {}
// SAFETY: `vt` is a function table the host handed out for this interface after checking its name,
// version and size, `h` that service's live handle (services outlive the nodes that use them and
// are thread-safe by the ABI's contract), and every out-parameter is a local valid for the call.
unsafe impl Sync for ForceTorque {}

impl Service for ForceTorque {
    const INTERFACE: &'static str = "ForceTorque";
    const VERSION: u32 = abi::TINES_FT_VERSION;
    type Vtable = abi::tines_ft_vtable;
    unsafe fn from_ref(r: abi::tines_service_ref) -> Result<Self, String> {
        // SAFETY: the caller's contract (a reference the host gave for this interface).
        let vt = unsafe { vtable_of::<Self>(&r) }?;
        check_vtable(
            vt.struct_size,
            std::mem::size_of::<abi::tines_ft_vtable>(),
            Self::INTERFACE,
        )?;
        Ok(ForceTorque { vt, h: r.handle })
    }
}

impl ForceTorque {
    /// Appends up to `max` unread samples to `out`; waits up to `timeout` s for the first.
    pub fn read(&self, out: &mut Vec<FtSample>, max: usize, timeout: f64) -> usize {
        let start = out.len();
        out.resize(start + max, FtSample::default());
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        let n = unsafe { (self.vt.read)(self.h, out[start..].as_mut_ptr(), max, timeout) };
        out.truncate(start + n.min(max));
        n
    }

    pub fn tare(&self) -> Result<(), String> {
        let mut e = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        if unsafe { (self.vt.tare)(self.h, &mut e) } {
            Ok(())
        } else {
            Err(take_error(e))
        }
    }

    pub fn health(&self) -> (FtHealth, String) {
        let mut d = abi::tines_str::EMPTY;
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        let h = unsafe { (self.vt.health)(self.h, &mut d) };
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        let detail = unsafe { d.to_string_lossy() };
        let h = match h {
            abi::TINES_FT_HEALTHY => FtHealth::Healthy,
            abi::TINES_FT_STALE => FtHealth::Stale,
            abi::TINES_FT_NOT_STARTED => FtHealth::NotStarted,
            _ => FtHealth::Fault,
        };
        (h, detail)
    }

    pub fn rate_hz(&self) -> f64 {
        // SAFETY: `vt` is a function table the host handed out for this interface after checking
        // its name, version and size, `h` that service's live handle (services outlive the nodes
        // that use them and are thread-safe by the ABI's contract), and every out-parameter is a
        // local valid for the call.
        unsafe { (self.vt.rate_hz)(self.h) }
    }
}

// ---- Interfaces defined by plugins -----------------------------------------------------

/// A service type whose interface a plugin (or a crate shared by plugins) defines
/// itself, with its own `#[repr(C)]` vtable.
pub trait CustomService: Send + Sync + Sized + 'static {
    fn create(init: &Init) -> Result<Self, String>;
}

unsafe extern "C" fn create_custom<T: CustomService>(
    host: *const abi::tines_host_api,
    init: *mut abi::tines_init,
) -> *mut c_void {
    // SAFETY: the host passes its table and a creation context live for this call.
    unsafe { guarded_create(host, init, T::create) }
}

/// Declares a service of a plugin-defined interface, the one client type `C` uses:
/// `custom_service::<MyOperator, Operator>("SimOperator", "...", &VTABLE)`. `vtable` is
/// that interface's function table for `T`; its functions receive a `*mut c_void` that is
/// a `&T`. The host checks `C`'s name, version and table size against every client's.
pub fn custom_service<T: CustomService, C: Service>(
    name: &'static str,
    doc: &'static str,
    vtable: &'static C::Vtable,
) -> ServiceDecl {
    ServiceDecl {
        name,
        interface: interface_of::<C>(),
        doc,
        create: create_custom::<T>,
        vtable: (vtable as *const C::Vtable).cast(),
        destroy: destroy_box::<T>,
    }
}
