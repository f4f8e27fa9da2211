//! Services across the process boundary, both ways: the host's Robot, Camera and
//! ForceTorque services for an isolated plugin's nodes (a second pipe pair that a host
//! thread serves), and the services an isolated plugin provides, for the host (a third
//! pipe pair that a thread of the child serves, see [`serve_provided`]).
//!
//! Services live in the host (drivers hold sockets and threads there), and the ABI makes
//! them thread-safe, so a thread of the host answers the child's calls at any time, from
//! the tick's thread or the plugin's own workers alike. In the child, `get_service` hands
//! the plugin a proxy function table whose every call is one request and reply. Camera
//! frames cross through a second shared region (the service thread writes a frame, the
//! child copies it out before the call returns, so frames the plugin holds never move).
//! Plugin-defined interfaces (tables the host cannot know) are not proxied:
//! `get_service` answers false for them and logs why. Within the child they need no
//! proxy: a plugin's nodes find the services their own process provides directly.
//!
//! Both directions speak the same requests (an op code, the service's name, the
//! arguments) and use the same proxy tables; a [`Link`] says where a proxy's calls go.

use std::ffi::c_void;
use std::fs::File;
use std::sync::{Arc, Mutex, Weak};

use tines_abi as abi;

use super::shm::Shm;
use super::wire::{self, Arena, In, Out};
use crate::services::ServiceTable;

/// The child's ends, at these descriptor numbers.
pub(crate) const CHILD_REQUESTS_FD: i32 = 4;
pub(crate) const CHILD_REPLIES_FD: i32 = 5;
/// The child's ends of the pipes for calls into the services it provides.
pub(crate) const CHILD_PROVIDED_CALLS_FD: i32 = 7;
pub(crate) const CHILD_PROVIDED_REPLIES_FD: i32 = 8;

const LOOKUP: u8 = 1;
const ROBOT_STATE: u8 = 2;
const ROBOT_MOVE_TO: u8 = 3;
const ROBOT_MOVE_VELOCITY: u8 = 4;
const ROBOT_STOP: u8 = 5;
const FT_READ: u8 = 6;
const FT_TARE: u8 = 7;
const FT_HEALTH: u8 = 8;
const FT_RATE: u8 = 9;
const CAMERA_CAPTURE: u8 = 10;

/// Whether a request is a Robot's `stop` (which a service in a dead process has done).
pub(crate) fn is_stop(msg: &[u8]) -> bool {
    msg.first() == Some(&ROBOT_STOP)
}

/// Whether `msg` is an F/T read, and how long it may wait for samples.
pub(crate) fn read_wait(msg: &[u8]) -> Option<f64> {
    let mut r = In::new(msg);
    if r.u8().ok()? != FT_READ {
        return None;
    }
    r.str().ok()?;
    r.u64().ok()?;
    r.f64().ok().filter(|t| t.is_finite() && *t > 0.0)
}

/// Most F/T samples moved in one call.
const MAX_SAMPLES: usize = 1 << 16;

pub(crate) fn proxied(interface: &str) -> bool {
    matches!(interface, "Robot" | "ForceTorque" | "Camera")
}

// ---- Host side -----------------------------------------------------------------------

/// Serves one child's service calls until its pipe closes (the child is gone).
pub(crate) fn serve(
    mut requests: File,
    mut replies: File,
    table: Arc<Mutex<Option<Weak<ServiceTable>>>>,
    shm: Arc<Shm>,
) {
    std::thread::Builder::new()
        .name("tines-isolate-services".into())
        .spawn(move || {
            while let Ok(msg) = wire::read_frame(&mut requests) {
                let table = table
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .as_ref()
                    .and_then(Weak::upgrade);
                let resolve = |name: &str, interface: &str| {
                    table.as_deref().and_then(|t| t.get(name, interface))
                };
                let reply = answer(&msg, &resolve, &shm).unwrap_or_else(|e| {
                    let mut o = Out::new(1);
                    o.u8(0).str(&format!("bad service request: {e}"));
                    o
                });
                if wire::write_frame(&mut replies, &reply.buf).is_err() {
                    break;
                }
            }
        })
        .ok();
}

fn ok_or_error(o: &mut Out, ok: bool, error: abi::tines_str) {
    if ok {
        o.u8(1);
    } else {
        // SAFETY: the service's error view is valid until its next call.
        o.u8(0).str(&unsafe { error.to_string_lossy() });
    }
}

/// Serves the host's calls into the services this child provides, until the pipe
/// closes; `resolve` finds them by name and interface. On its own thread, so a call
/// (a Robot's `stop` above all) is answered while a node's tick hangs in the child.
pub(crate) fn serve_provided(
    mut requests: File,
    mut replies: File,
    shm: Shm,
    resolve: fn(&str, &str) -> Option<abi::tines_service_ref>,
) {
    std::thread::Builder::new()
        .name("tines-provided-services".into())
        .spawn(move || {
            while let Ok(msg) = wire::read_frame(&mut requests) {
                let reply = answer(&msg, &resolve, &shm).unwrap_or_else(|e| {
                    let mut o = Out::new(1);
                    o.u8(0).str(&format!("bad service request: {e}"));
                    o
                });
                if wire::write_frame(&mut replies, &reply.buf).is_err() {
                    break;
                }
            }
        })
        .ok();
}

/// Runs one request against the service `resolve` finds; the reply, or why not.
fn answer(
    msg: &[u8],
    resolve: &dyn Fn(&str, &str) -> Option<abi::tines_service_ref>,
    shm: &Shm,
) -> Result<Out, String> {
    let mut r = In::new(msg);
    let op = r.u8()?;
    let name = r.str()?;
    let interface = match op {
        LOOKUP => r.str()?,
        ROBOT_STATE..=ROBOT_STOP => "Robot".to_string(),
        CAMERA_CAPTURE => "Camera".to_string(),
        _ => "ForceTorque".to_string(),
    };
    let found = resolve(&name, &interface);
    let mut o = Out::new(1);
    let Some(sref) = found else {
        o.u8(0).str(&format!(
            "no service `{name}` implementing {interface} is configured"
        ));
        return Ok(o);
    };
    if op == LOOKUP {
        o.u8(1);
        return Ok(o);
    }
    let mut error = abi::tines_str::EMPTY;
    // SAFETY: the loader checked these interfaces' tables (size, every function); the
    // handle is the live service's; services are thread-safe by the ABI's contract.
    unsafe {
        match op {
            CAMERA_CAPTURE => {
                let vt = &*(sref.vtable as *const abi::tines_camera_vtable);
                let mut f: abi::tines_frame = std::mem::zeroed();
                let ok = (vt.capture)(sref.handle, &mut f, &mut error);
                ok_or_error(&mut o, ok, error);
                if ok {
                    let mut cursor = 0;
                    let copied = put_frame(&mut o, &f, shm, &mut cursor);
                    // The host's frame goes back at once: the child has its own copy.
                    (vt.release_frame)(sref.handle, f.token);
                    if let Err(e) = copied {
                        let mut o = Out::new(1);
                        o.u8(0).str(&format!("frame: {e}"));
                        return Ok(o);
                    }
                }
            }
            ROBOT_STATE | ROBOT_MOVE_TO | ROBOT_MOVE_VELOCITY | ROBOT_STOP => {
                let vt = &*(sref.vtable as *const abi::tines_robot_vtable);
                match op {
                    ROBOT_STATE => {
                        let mut st = abi::tines_robot_state::default();
                        let ok = (vt.state)(sref.handle, &mut st, &mut error);
                        ok_or_error(&mut o, ok, error);
                        if ok {
                            put_state(&mut o, &st);
                        }
                    }
                    ROBOT_MOVE_TO => {
                        let target = get_pose(&mut r)?;
                        let (v, w, f) = (r.f64()?, r.f64()?, r.f64()?);
                        let ok = (vt.move_to)(sref.handle, &target, v, w, f, &mut error);
                        ok_or_error(&mut o, ok, error);
                    }
                    ROBOT_MOVE_VELOCITY => {
                        let twist = get_twist(&mut r)?;
                        let (d, f) = (r.f64()?, r.f64()?);
                        let ok = (vt.move_velocity)(sref.handle, &twist, d, f, &mut error);
                        ok_or_error(&mut o, ok, error);
                    }
                    _ => {
                        let ok = (vt.stop)(sref.handle, &mut error);
                        ok_or_error(&mut o, ok, error);
                    }
                }
            }
            _ => {
                let vt = &*(sref.vtable as *const abi::tines_ft_vtable);
                match op {
                    FT_READ => {
                        let capacity = (r.u64()? as usize).min(MAX_SAMPLES);
                        let timeout = r.f64()?;
                        let mut buf = vec![abi::tines_ft_sample::default(); capacity];
                        let n = (vt.read)(sref.handle, buf.as_mut_ptr(), capacity, timeout)
                            .min(capacity);
                        o.u8(1).u32(n as u32);
                        for s in &buf[..n] {
                            o.f64(s.stamp);
                            for x in s.force.iter().chain(s.torque.iter()) {
                                o.f64(*x);
                            }
                        }
                    }
                    FT_TARE => {
                        let ok = (vt.tare)(sref.handle, &mut error);
                        ok_or_error(&mut o, ok, error);
                    }
                    FT_HEALTH => {
                        let h = (vt.health)(sref.handle, &mut error);
                        o.u8(1).u32(h).str(&error.to_string_lossy());
                    }
                    FT_RATE => {
                        let hz = (vt.rate_hz)(sref.handle);
                        o.u8(1).f64(hz);
                    }
                    other => return Err(format!("unknown service call {other}")),
                }
            }
        }
    }
    Ok(o)
}

/// # Safety
/// `f`'s tensors must be valid views.
unsafe fn put_frame(
    o: &mut Out,
    f: &abi::tines_frame,
    shm: &Shm,
    cursor: &mut usize,
) -> Result<(), String> {
    // SAFETY: the caller's contract: `f`'s tensors are valid views (`Out::value` checks
    // their pointers for NULL).
    unsafe {
        o.f64(f.stamp);
        let i = f.intrinsics;
        o.f64(i.fx)
            .f64(i.fy)
            .f64(i.cx)
            .f64(i.cy)
            .u32(i.width)
            .u32(i.height);
        let p = f.camera_to_robot;
        for x in p.position.iter().chain(p.orientation.iter()) {
            o.f64(*x);
        }
        for t in [f.rgb, f.depth] {
            let mut v = abi::tines_value::zeroed();
            v.ty = abi::TINES_TYPE_TENSOR;
            v.as_.tensor = t;
            o.value(&v, shm, cursor)?;
        }
        Ok(())
    }
}

fn put_pose(o: &mut Out, p: &abi::tines_pose) {
    for x in p.position.iter().chain(&p.orientation) {
        o.f64(*x);
    }
}

fn get_pose(r: &mut In<'_>) -> Result<abi::tines_pose, String> {
    Ok(abi::tines_pose {
        position: [r.f64()?, r.f64()?, r.f64()?],
        orientation: [r.f64()?, r.f64()?, r.f64()?, r.f64()?],
    })
}

fn put_twist(o: &mut Out, t: &abi::tines_twist) {
    for x in t.linear.iter().chain(&t.angular) {
        o.f64(*x);
    }
}

fn get_twist(r: &mut In<'_>) -> Result<abi::tines_twist, String> {
    Ok(abi::tines_twist {
        linear: [r.f64()?, r.f64()?, r.f64()?],
        angular: [r.f64()?, r.f64()?, r.f64()?],
    })
}

fn put_state(o: &mut Out, s: &abi::tines_robot_state) {
    o.f64(s.stamp);
    put_pose(o, &s.pose);
    put_twist(o, &s.velocity);
    o.u32(s.motion).f64(s.guard_force);
    for x in s.workspace_min.iter().chain(s.workspace_max.iter()) {
        o.f64(*x);
    }
    o.f64(s.max_speed).f64(s.max_angular_speed);
}

fn get_state(r: &mut In<'_>) -> Result<abi::tines_robot_state, String> {
    let stamp = r.f64()?;
    let pose = get_pose(r)?;
    let velocity = get_twist(r)?;
    let motion = r.u32()?;
    let guard_force = r.f64()?;
    let workspace_min = [r.f64()?, r.f64()?, r.f64()?];
    let workspace_max = [r.f64()?, r.f64()?, r.f64()?];
    Ok(abi::tines_robot_state {
        stamp,
        pose,
        velocity,
        motion,
        guard_force,
        workspace_min,
        workspace_max,
        max_speed: r.f64()?,
        max_angular_speed: r.f64()?,
    })
}

// ---- Child side ----------------------------------------------------------------------

/// The child's ends of the service pipes and the frame region; one call at a time.
static PIPES: Mutex<Option<(File, File, Shm)>> = Mutex::new(None);

thread_local! {
    /// The message behind the last failed proxied call on this thread.
    static ERROR: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

pub(crate) fn child_init() -> Result<(), String> {
    use std::os::fd::FromRawFd;
    let shm = Shm::inherited(super::shm::CHILD_SERVICE_FD)?;
    // SAFETY: the host put the pipes at these numbers before exec; nothing else owns them.
    let (tx, rx) = unsafe {
        (
            File::from_raw_fd(CHILD_REQUESTS_FD),
            File::from_raw_fd(CHILD_REPLIES_FD),
        )
    };
    *PIPES.lock().unwrap_or_else(|e| e.into_inner()) = Some((tx, rx, shm));
    Ok(())
}

/// What a proxy does with a reply: reads the body (and frames in the region it names).
pub(crate) type ReplyFn<'a> = dyn FnMut(&[u8], &Shm) -> Result<(), String> + 'a;

/// Where a proxy's calls go: the other process, which runs the real service.
pub(crate) trait Link: Send + Sync {
    /// Sends `msg` and runs `then` on the reply after its status byte, while the frame
    /// region still holds what the other side put there for it; or the other side's
    /// error, or why there is no answer.
    fn roundtrip(&self, msg: &[u8], then: &mut ReplyFn<'_>) -> Result<(), String>;
}

/// The reply after its status byte, or the other side's error.
pub(crate) fn split_reply(reply: &[u8]) -> Result<&[u8], String> {
    let mut r = In::new(reply);
    let _tag = r.u8()?;
    if r.u8()? == 1 {
        Ok(&reply[r.at()..])
    } else {
        Err(r.str()?)
    }
}

/// The child's link to the host's services.
struct ToHost;

impl Link for ToHost {
    fn roundtrip(&self, msg: &[u8], then: &mut ReplyFn<'_>) -> Result<(), String> {
        let mut pipes = PIPES.lock().unwrap_or_else(|e| e.into_inner());
        let (tx, rx, shm) = pipes.as_mut().ok_or("no service pipe")?;
        wire::write_frame(tx, msg).map_err(|e| format!("the host is gone ({e})"))?;
        let reply = wire::read_frame(rx).map_err(|e| format!("the host is gone ({e})"))?;
        then(split_reply(&reply)?, shm)
    }
}

/// A proxy's handle: which service it stands for, and where its calls go.
pub(crate) struct Proxy {
    name: String,
    link: Arc<dyn Link>,
}

/// One call through the proxy `h`; the reply after its status byte.
///
/// # Safety
/// `h` must be a live handle made by [`proxy_ref`].
unsafe fn call(h: *mut c_void, msg: &Out) -> Result<Vec<u8>, String> {
    // SAFETY: the caller's contract: `h` is a live `Proxy` handle.
    unsafe {
        let mut body = Vec::new();
        proxy(h).link.roundtrip(&msg.buf, &mut |b, _| {
            body = b.to_vec();
            Ok(())
        })?;
        Ok(body)
    }
}

/// A proxy table and handle for service `name` of `interface` (Robot, Camera or
/// ForceTorque) whose calls go through `link`; freed by [`destroy_proxy`].
pub(crate) fn proxy_ref(
    name: &str,
    interface: &str,
    link: Arc<dyn Link>,
) -> abi::tines_service_ref {
    let handle = Box::into_raw(Box::new(Proxy {
        name: name.into(),
        link,
    }))
    .cast::<c_void>();
    let vtable: *const c_void = match interface {
        "Robot" => std::ptr::from_ref(&ROBOT_PROXY).cast(),
        "Camera" => std::ptr::from_ref(&CAMERA_PROXY).cast(),
        _ => std::ptr::from_ref(&FT_PROXY).cast(),
    };
    abi::tines_service_ref { vtable, handle }
}

/// Frees a proxy made by [`proxy_ref`] (a service table's `destroy`).
pub(crate) unsafe extern "C" fn destroy_proxy(h: *mut c_void) {
    // SAFETY: `h` was made by `proxy_ref` (Box::into_raw) and is freed once, by its table's
    // `destroy`.
    unsafe {
        if !h.is_null() {
            drop(Box::from_raw(h.cast::<Proxy>()));
        }
    }
}

/// The child's `get_service`: a proxy for a Robot or ForceTorque the host has.
pub(crate) fn lookup(name: &str, interface: &str) -> Result<abi::tines_service_ref, String> {
    if !proxied(interface) {
        return Err(format!("service `{name}` ({interface}) is not available to an isolated plugin: only Robot, Camera and ForceTorque services are passed through"));
    }
    let mut o = Out::new(LOOKUP);
    o.str(name).str(interface);
    ToHost.roundtrip(&o.buf, &mut |_, _| Ok(()))?;
    // One proxy per lookup, kept for the process's life: a plugin may hold the reference
    // anywhere, and lookups happen when nodes are created, not per tick.
    Ok(proxy_ref(name, interface, Arc::new(ToHost)))
}

/// # Safety
/// `h` must be a live handle made by [`proxy_ref`].
unsafe fn proxy<'a>(h: *mut c_void) -> &'a Proxy {
    // SAFETY: the caller's contract: `h` came from `proxy_ref` and is not yet destroyed.
    unsafe { &*(h as *const Proxy) }
}

/// # Safety
/// As for [`proxy`].
unsafe fn proxy_name<'a>(h: *mut c_void) -> &'a str {
    // SAFETY: the caller's contract, as for `proxy`.
    unsafe { &proxy(h).name }
}

/// Finishes a proxied call: true, or false with `*error` pointing at the message.
///
/// # Safety
/// `error` must be valid for writes or NULL.
unsafe fn done(r: Result<Vec<u8>, String>, error: *mut abi::tines_str) -> Option<Vec<u8>> {
    // SAFETY: the caller's contract: `error` is an out-parameter valid for the call, or NULL;
    // the view it gets points into this thread's slot, kept until the next call.
    unsafe {
        match r {
            Ok(v) => Some(v),
            Err(e) => {
                ERROR.with(|slot| {
                    let mut slot = slot.borrow_mut();
                    *slot = e;
                    if let Some(o) = error.as_mut() {
                        *o = abi::tines_str::borrow(&slot);
                    }
                });
                None
            }
        }
    }
}

unsafe extern "C" fn robot_state(
    h: *mut c_void,
    out: *mut abi::tines_robot_state,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let mut o = Out::new(ROBOT_STATE);
        o.str(proxy_name(h));
        let Some(body) = done(call(h, &o), error) else {
            return false;
        };
        match (get_state(&mut In::new(&body)), out.as_mut()) {
            (Ok(s), Some(out)) => {
                *out = s;
                true
            }
            (Err(e), _) => done(Err(e), error).is_some(),
            (_, None) => false,
        }
    }
}

unsafe extern "C" fn robot_move_to(
    h: *mut c_void,
    target: *const abi::tines_pose,
    max_speed: f64,
    max_angular_speed: f64,
    force_limit: f64,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let Some(target) = target.as_ref() else {
            return done(Err("target is NULL".into()), error).is_some();
        };
        let mut o = Out::new(ROBOT_MOVE_TO);
        o.str(proxy_name(h));
        put_pose(&mut o, target);
        o.f64(max_speed).f64(max_angular_speed).f64(force_limit);
        done(call(h, &o), error).is_some()
    }
}

unsafe extern "C" fn robot_move_velocity(
    h: *mut c_void,
    twist: *const abi::tines_twist,
    duration: f64,
    force_limit: f64,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let Some(twist) = twist.as_ref() else {
            return done(Err("twist is NULL".into()), error).is_some();
        };
        let mut o = Out::new(ROBOT_MOVE_VELOCITY);
        o.str(proxy_name(h));
        put_twist(&mut o, twist);
        o.f64(duration).f64(force_limit);
        done(call(h, &o), error).is_some()
    }
}

unsafe extern "C" fn robot_stop(h: *mut c_void, error: *mut abi::tines_str) -> bool {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let mut o = Out::new(ROBOT_STOP);
        o.str(proxy_name(h));
        done(call(h, &o), error).is_some()
    }
}

unsafe extern "C" fn ft_read(
    h: *mut c_void,
    out: *mut abi::tines_ft_sample,
    capacity: usize,
    timeout: f64,
) -> usize {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        if out.is_null() || capacity == 0 {
            return 0;
        }
        let mut o = Out::new(FT_READ);
        o.str(proxy_name(h)).u64(capacity as u64).f64(timeout);
        let Ok(body) = call(h, &o) else { return 0 };
        let mut r = In::new(&body);
        let n = (r.u32().unwrap_or(0) as usize).min(capacity);
        for i in 0..n {
            let mut x = [0f64; 7];
            for v in &mut x {
                *v = r.f64().unwrap_or(0.0);
            }
            *out.add(i) = abi::tines_ft_sample {
                stamp: x[0],
                force: [x[1], x[2], x[3]],
                torque: [x[4], x[5], x[6]],
            };
        }
        n
    }
}

unsafe extern "C" fn ft_tare(h: *mut c_void, error: *mut abi::tines_str) -> bool {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let mut o = Out::new(FT_TARE);
        o.str(proxy_name(h));
        done(call(h, &o), error).is_some()
    }
}

unsafe extern "C" fn ft_health(
    h: *mut c_void,
    detail: *mut abi::tines_str,
) -> abi::tines_ft_health {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let mut o = Out::new(FT_HEALTH);
        o.str(proxy_name(h));
        match done(call(h, &o), detail) {
            Some(body) => {
                let mut r = In::new(&body);
                let h = r.u32().unwrap_or(abi::TINES_FT_FAULT);
                let text = r.str().unwrap_or_default();
                let _ = done(Err(text), detail);
                h
            }
            None => abi::TINES_FT_FAULT,
        }
    }
}

unsafe extern "C" fn ft_rate(h: *mut c_void) -> f64 {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let mut o = Out::new(FT_RATE);
        o.str(proxy_name(h));
        call(h, &o)
            .ok()
            .and_then(|b| In::new(&b).f64().ok())
            .unwrap_or(0.0)
    }
}

static ROBOT_PROXY: abi::tines_robot_vtable = abi::tines_robot_vtable {
    struct_size: std::mem::size_of::<abi::tines_robot_vtable>() as u32,
    state: robot_state,
    move_to: robot_move_to,
    move_velocity: robot_move_velocity,
    stop: robot_stop,
};

static FT_PROXY: abi::tines_ft_vtable = abi::tines_ft_vtable {
    struct_size: std::mem::size_of::<abi::tines_ft_vtable>() as u32,
    read: ft_read,
    tare: ft_tare,
    health: ft_health,
    rate_hz: ft_rate,
};

/// A frame the plugin holds: its own copy of the pixels, freed by `release_frame`.
struct HeldFrame {
    rgb: Vec<u8>,
    rgb_shape: Vec<usize>,
    depth: Vec<u8>,
    depth_shape: Vec<usize>,
}

/// An owned copy of a decoded tensor view: bytes and shape.
///
/// # Safety
/// `t` must be a valid tensor view.
unsafe fn own(t: &abi::tines_tensor) -> (Vec<u8>, Vec<usize>) {
    // SAFETY: the caller's contract: `t` is a valid view: `data` holds `len` elements of its
    // dtype and `shape` holds `ndim` entries (both checked non-empty before being read).
    unsafe {
        let elem = if t.dtype == abi::TINES_DTYPE_F32 {
            4
        } else {
            1
        };
        let bytes = if t.len == 0 {
            Vec::new()
        } else {
            std::slice::from_raw_parts(t.data.cast::<u8>(), t.len * elem).to_vec()
        };
        let shape = if t.ndim == 0 {
            Vec::new()
        } else {
            std::slice::from_raw_parts(t.shape, t.ndim).to_vec()
        };
        (bytes, shape)
    }
}

unsafe extern "C" fn camera_capture(
    h: *mut c_void,
    out: *mut abi::tines_frame,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: called through a proxy table of `proxy_ref`, so `h` is a live `Proxy` handle
    // (freed only by `destroy_proxy`); the pointer arguments are the caller's, valid for
    // this call or NULL, and each is checked for NULL before it is used.
    unsafe {
        let Some(out) = out.as_mut() else {
            return done(Err("frame is NULL".into()), error).is_some();
        };
        let mut o = Out::new(CAMERA_CAPTURE);
        o.str(proxy_name(h));
        let mut got = None;
        let sent = proxy(h).link.roundtrip(&o.buf, &mut |body, shm| {
            let mut r = In::new(body);
            let stamp = r.f64()?;
            let intrinsics = abi::tines_intrinsics {
                fx: r.f64()?,
                fy: r.f64()?,
                cx: r.f64()?,
                cy: r.f64()?,
                width: r.u32()?,
                height: r.u32()?,
            };
            let mut x = [0f64; 7];
            for v in &mut x {
                *v = r.f64()?;
            }
            let mut arena = Arena::default();
            let mut tensor = || -> Result<abi::tines_tensor, String> {
                match r.value(shm, &mut arena)? {
                    // A view decoded just now; `ty` says the union holds a tensor.
                    Some(v) if v.ty == abi::TINES_TYPE_TENSOR => Ok(v.as_.tensor),
                    _ => Err("a frame without its tensors".into()),
                }
            };
            let (rgb, depth) = (tensor()?, tensor()?);
            let ((rgb_bytes, rgb_shape), (depth_bytes, depth_shape)) = (own(&rgb), own(&depth));
            let held = Box::new(HeldFrame {
                rgb: rgb_bytes,
                rgb_shape,
                depth: depth_bytes,
                depth_shape,
            });
            got = Some((stamp, intrinsics, x, rgb, depth, held));
            Ok(())
        });
        let got = sent.and_then(|()| got.ok_or_else(|| "no frame in the reply".to_string()));
        let Some((stamp, intrinsics, x, rgb, depth, held)) = done_with(got, error) else {
            return false;
        };
        let held = Box::into_raw(held);
        let h = &*held;
        *out = abi::tines_frame {
            stamp,
            rgb: abi::tines_tensor {
                dtype: rgb.dtype,
                shape: h.rgb_shape.as_ptr(),
                ndim: h.rgb_shape.len(),
                data: h.rgb.as_ptr().cast(),
                len: rgb.len,
            },
            depth: abi::tines_tensor {
                dtype: depth.dtype,
                shape: h.depth_shape.as_ptr(),
                ndim: h.depth_shape.len(),
                data: h.depth.as_ptr().cast(),
                len: depth.len,
            },
            intrinsics,
            camera_to_robot: abi::tines_pose {
                position: [x[0], x[1], x[2]],
                orientation: [x[3], x[4], x[5], x[6]],
            },
            token: held.cast(),
        };
        true
    }
}

unsafe extern "C" fn camera_release(_: *mut c_void, token: *mut c_void) {
    // SAFETY: `token` is what `camera_capture` put in the frame (Box::into_raw of a
    // `HeldFrame`), released once by the plugin.
    unsafe {
        if !token.is_null() {
            drop(Box::from_raw(token.cast::<HeldFrame>()));
        }
    }
}

/// As [`done`], for a call with a result.
///
/// # Safety
/// As for [`done`].
unsafe fn done_with<R>(r: Result<R, String>, error: *mut abi::tines_str) -> Option<R> {
    // SAFETY: the caller's contract, as for `done`.
    unsafe {
        match r {
            Ok(v) => Some(v),
            Err(e) => {
                let _ = done(Err(e), error);
                None
            }
        }
    }
}

static CAMERA_PROXY: abi::tines_camera_vtable = abi::tines_camera_vtable {
    struct_size: std::mem::size_of::<abi::tines_camera_vtable>() as u32,
    capture: camera_capture,
    release_frame: camera_release,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_robot_state_crosses_the_wire_whole() {
        let s = abi::tines_robot_state {
            stamp: 1.5,
            pose: abi::tines_pose {
                position: [0.1, -0.2, 0.3],
                orientation: [0.1, 0.2, 0.3, (1.0f64 - 0.14).sqrt()],
            },
            velocity: abi::tines_twist {
                linear: [0.01, 0.02, -0.03],
                angular: [0.4, -0.5, 0.6],
            },
            motion: abi::TINES_MOTION_GUARD_TRIPPED,
            guard_force: 12.5,
            workspace_min: [-1.0, -2.0, 0.0],
            workspace_max: [1.0, 2.0, 3.0],
            max_speed: 0.25,
            max_angular_speed: 1.25,
        };
        let mut o = Out::new(ROBOT_STATE);
        put_state(&mut o, &s);
        let mut r = In::new(&o.buf[1..]);
        let back = get_state(&mut r).unwrap();
        assert_eq!(r.at(), o.buf.len() - 1, "every byte read");
        assert_eq!(back.pose, s.pose);
        assert_eq!(back.velocity, s.velocity);
        assert_eq!(
            (back.stamp, back.motion, back.guard_force),
            (s.stamp, s.motion, s.guard_force)
        );
        assert_eq!(
            (back.workspace_min, back.workspace_max),
            (s.workspace_min, s.workspace_max)
        );
        assert_eq!(
            (back.max_speed, back.max_angular_speed),
            (s.max_speed, s.max_angular_speed)
        );
        // A truncated state is an error, not a guess.
        assert!(get_state(&mut In::new(&o.buf[1..o.buf.len() - 1])).is_err());
    }
}
