//! Services for an isolated plugin's nodes: the host's Robot and ForceTorque services,
//! reached from the child through a second pipe pair that a host thread serves.
//!
//! Services live in the host (drivers hold sockets and threads there), and the ABI makes
//! them thread-safe, so a thread of the host answers the child's calls at any time, from
//! the tick's thread or the plugin's own workers alike. In the child, `get_service` hands
//! the plugin a proxy function table whose every call is one request and reply. Camera
//! frames (large tensors) and plugin-defined interfaces (tables the host cannot know) are
//! not proxied: `get_service` answers false for them and logs why.

use std::ffi::c_void;
use std::fs::File;
use std::sync::{Arc, Mutex, Weak};

use tines_abi as abi;

use super::wire::{self, In, Out};
use crate::services::ServiceTable;

/// The child's ends, at these descriptor numbers.
pub(crate) const CHILD_REQUESTS_FD: i32 = 4;
pub(crate) const CHILD_REPLIES_FD: i32 = 5;

const LOOKUP: u8 = 1;
const ROBOT_STATE: u8 = 2;
const ROBOT_MOVE_TO: u8 = 3;
const ROBOT_MOVE_VELOCITY: u8 = 4;
const ROBOT_STOP: u8 = 5;
const FT_READ: u8 = 6;
const FT_TARE: u8 = 7;
const FT_HEALTH: u8 = 8;
const FT_RATE: u8 = 9;

/// Most F/T samples moved in one call.
const MAX_SAMPLES: usize = 1 << 16;

fn proxied(interface: &str) -> bool {
    matches!(interface, "Robot" | "ForceTorque")
}

// ---- Host side -----------------------------------------------------------------------

/// Serves one child's service calls until its pipe closes (the child is gone).
pub(crate) fn serve(
    mut requests: File,
    mut replies: File,
    table: Arc<Mutex<Option<Weak<ServiceTable>>>>,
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
                let reply = answer(&msg, table.as_deref()).unwrap_or_else(|e| {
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

fn answer(msg: &[u8], table: Option<&ServiceTable>) -> Result<Out, String> {
    let mut r = In::new(msg);
    let op = r.u8()?;
    let name = r.str()?;
    let interface = match op {
        LOOKUP => r.str()?,
        ROBOT_STATE..=ROBOT_STOP => "Robot".to_string(),
        _ => "ForceTorque".to_string(),
    };
    let found = table.and_then(|t| t.get(&name, &interface));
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
                        let lin = [r.f64()?, r.f64()?, r.f64()?];
                        let (rr, pr, d, f) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
                        let ok = (vt.move_velocity)(sref.handle, &lin, rr, pr, d, f, &mut error);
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

fn put_pose(o: &mut Out, p: &abi::tines_fork_pose) {
    for x in p.position {
        o.f64(x);
    }
    o.f64(p.roll).f64(p.pitch);
}

fn get_pose(r: &mut In<'_>) -> Result<abi::tines_fork_pose, String> {
    Ok(abi::tines_fork_pose {
        position: [r.f64()?, r.f64()?, r.f64()?],
        roll: r.f64()?,
        pitch: r.f64()?,
    })
}

fn put_state(o: &mut Out, s: &abi::tines_robot_state) {
    o.f64(s.stamp);
    put_pose(o, &s.pose);
    for x in s.linear_velocity {
        o.f64(x);
    }
    o.u32(s.motion).f64(s.guard_force);
    for x in s.workspace_min.iter().chain(s.workspace_max.iter()) {
        o.f64(*x);
    }
    o.f64(s.max_speed).f64(s.max_angular_speed);
}

fn get_state(r: &mut In<'_>) -> Result<abi::tines_robot_state, String> {
    let stamp = r.f64()?;
    let pose = get_pose(r)?;
    let linear_velocity = [r.f64()?, r.f64()?, r.f64()?];
    let motion = r.u32()?;
    let guard_force = r.f64()?;
    let workspace_min = [r.f64()?, r.f64()?, r.f64()?];
    let workspace_max = [r.f64()?, r.f64()?, r.f64()?];
    Ok(abi::tines_robot_state {
        stamp,
        pose,
        linear_velocity,
        motion,
        guard_force,
        workspace_min,
        workspace_max,
        max_speed: r.f64()?,
        max_angular_speed: r.f64()?,
    })
}

// ---- Child side ----------------------------------------------------------------------

/// The child's ends of the service pipes; one call at a time.
static PIPES: Mutex<Option<(File, File)>> = Mutex::new(None);

thread_local! {
    /// The message behind the last failed proxied call on this thread.
    static ERROR: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

pub(crate) fn child_init() {
    use std::os::fd::FromRawFd;
    // SAFETY: the host put the pipes at these numbers before exec; nothing else owns them.
    let pipes = unsafe {
        (
            File::from_raw_fd(CHILD_REQUESTS_FD),
            File::from_raw_fd(CHILD_REPLIES_FD),
        )
    };
    *PIPES.lock().unwrap_or_else(|e| e.into_inner()) = Some(pipes);
}

/// One call to the host; the reply after its status byte, or the host's error.
fn call(msg: &Out) -> Result<Vec<u8>, String> {
    let mut pipes = PIPES.lock().unwrap_or_else(|e| e.into_inner());
    let (tx, rx) = pipes.as_mut().ok_or("no service pipe")?;
    wire::write_frame(tx, &msg.buf).map_err(|e| format!("the host is gone ({e})"))?;
    let reply = wire::read_frame(rx).map_err(|e| format!("the host is gone ({e})"))?;
    let mut r = In::new(&reply);
    let _tag = r.u8()?;
    if r.u8()? == 1 {
        Ok(reply[r.at()..].to_vec())
    } else {
        Err(r.str()?)
    }
}

/// A proxy's handle: which service it stands for.
struct Proxy {
    name: String,
}

/// The child's `get_service`: a proxy for a Robot or ForceTorque the host has.
pub(crate) fn lookup(name: &str, interface: &str) -> Result<abi::tines_service_ref, String> {
    if !proxied(interface) {
        return Err(format!("service `{name}` ({interface}) is not available to an isolated plugin: only Robot and ForceTorque services are passed through"));
    }
    let mut o = Out::new(LOOKUP);
    o.str(name).str(interface);
    call(&o)?;
    // One proxy per lookup, kept for the process's life: a plugin may hold the reference
    // anywhere, and lookups happen when nodes are created, not per tick.
    let handle = Box::into_raw(Box::new(Proxy { name: name.into() })).cast::<c_void>();
    let vtable: *const c_void = if interface == "Robot" {
        std::ptr::from_ref(&ROBOT_PROXY).cast()
    } else {
        std::ptr::from_ref(&FT_PROXY).cast()
    };
    Ok(abi::tines_service_ref { vtable, handle })
}

unsafe fn proxy_name<'a>(h: *mut c_void) -> &'a str {
    &(*(h as *const Proxy)).name
}

/// Finishes a proxied call: true, or false with `*error` pointing at the message.
unsafe fn done(r: Result<Vec<u8>, String>, error: *mut abi::tines_str) -> Option<Vec<u8>> {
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

unsafe extern "C" fn robot_state(
    h: *mut c_void,
    out: *mut abi::tines_robot_state,
    error: *mut abi::tines_str,
) -> bool {
    let mut o = Out::new(ROBOT_STATE);
    o.str(proxy_name(h));
    let Some(body) = done(call(&o), error) else {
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

unsafe extern "C" fn robot_move_to(
    h: *mut c_void,
    target: *const abi::tines_fork_pose,
    max_speed: f64,
    max_angular_speed: f64,
    force_limit: f64,
    error: *mut abi::tines_str,
) -> bool {
    let Some(target) = target.as_ref() else {
        return done(Err("target is NULL".into()), error).is_some();
    };
    let mut o = Out::new(ROBOT_MOVE_TO);
    o.str(proxy_name(h));
    put_pose(&mut o, target);
    o.f64(max_speed).f64(max_angular_speed).f64(force_limit);
    done(call(&o), error).is_some()
}

unsafe extern "C" fn robot_move_velocity(
    h: *mut c_void,
    linear: *const [f64; 3],
    roll_rate: f64,
    pitch_rate: f64,
    duration: f64,
    force_limit: f64,
    error: *mut abi::tines_str,
) -> bool {
    let Some(linear) = linear.as_ref() else {
        return done(Err("linear is NULL".into()), error).is_some();
    };
    let mut o = Out::new(ROBOT_MOVE_VELOCITY);
    o.str(proxy_name(h));
    for x in linear {
        o.f64(*x);
    }
    o.f64(roll_rate)
        .f64(pitch_rate)
        .f64(duration)
        .f64(force_limit);
    done(call(&o), error).is_some()
}

unsafe extern "C" fn robot_stop(h: *mut c_void, error: *mut abi::tines_str) -> bool {
    let mut o = Out::new(ROBOT_STOP);
    o.str(proxy_name(h));
    done(call(&o), error).is_some()
}

unsafe extern "C" fn ft_read(
    h: *mut c_void,
    out: *mut abi::tines_ft_sample,
    capacity: usize,
    timeout: f64,
) -> usize {
    if out.is_null() || capacity == 0 {
        return 0;
    }
    let mut o = Out::new(FT_READ);
    o.str(proxy_name(h)).u64(capacity as u64).f64(timeout);
    let Ok(body) = call(&o) else { return 0 };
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

unsafe extern "C" fn ft_tare(h: *mut c_void, error: *mut abi::tines_str) -> bool {
    let mut o = Out::new(FT_TARE);
    o.str(proxy_name(h));
    done(call(&o), error).is_some()
}

unsafe extern "C" fn ft_health(
    h: *mut c_void,
    detail: *mut abi::tines_str,
) -> abi::tines_ft_health {
    let mut o = Out::new(FT_HEALTH);
    o.str(proxy_name(h));
    match done(call(&o), detail) {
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

unsafe extern "C" fn ft_rate(h: *mut c_void) -> f64 {
    let mut o = Out::new(FT_RATE);
    o.str(proxy_name(h));
    call(&o)
        .ok()
        .and_then(|b| In::new(&b).f64().ok())
        .unwrap_or(0.0)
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
