//! `isolate: process`: a plugin whose nodes run in a child process.
//!
//! A plugin listed in the config as `{name: P, isolate: process}` is not opened by the
//! host at all. The host spawns `tines-plugin-host` (built from this crate), which loads
//! the plugin with the same checks and serves the host's requests over its stdin and
//! stdout (see [`wire`]): create an instance, tick it, halt it, destroy it. Each tick
//! sends the node's inputs and gets back its status, failure reason, outputs and log
//! records; tensors travel through a shared memory region ([`shm`]), not the pipe.
//!
//! When the child dies inside a call (segfault, abort, `exit`) or does not answer within
//! the plugin's timeout (it is then killed), the node being ticked fails with a reason
//! that says what happened, and the next call spawns a fresh child. Instances are created
//! again in the new child when next ticked; one that was RUNNING when its process died
//! fails once, since its progress is gone.
//!
//! Services cross both ways ([`services`]): an isolated plugin's nodes reach the host's
//! Robot, Camera and ForceTorque services through proxies, and the services an isolated
//! plugin provides run in its child, where its own nodes use them directly (any
//! interface), while the host and other plugins reach its Robot, Camera and
//! ForceTorque services through host-side proxies ([`ProvidedLink`]). Calls into them
//! have a pipe pair and a thread of the child of their own, so a Robot's `stop` is
//! answered while one of the plugin's ticks hangs. A call the child does not answer
//! within the plugin's timeout kills it; a dead child's calls fail with what happened,
//! and the next call starts a fresh child, which creates the services again with their
//! configuration. A Robot whose process died counts as stopped (its `stop` succeeds:
//! nothing of it runs), and the first call after a restart is refused, so a node that
//! was watching a motion never takes the new instance's state for the old motion's.
//! A plugin-defined interface cannot be proxied (the host does not know its table): a
//! host or other plugin's lookup of one is answered false, with the reason logged.
//! Spans are not carried (log events are).

mod child;
mod services;
mod shm;
mod wire;

use std::fs::File;
use std::io::ErrorKind;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use tines_abi as abi;
use tines_engine::{
    Node, NodeFactory, NodeInit, NodeKind, NodeSpec, PortDir, PortSpec, Status, TickCtx, Value,
};

use crate::loader::{Plugin, PluginNodeType, PluginServiceType};
use shm::Shm;
use tines_value::c as convert;
use wire::{Arena, In, Out};

pub use child::main as child_main;
pub(crate) use services::destroy_proxy;

/// The child program's name; found next to the running executable (see [`program`]).
pub const PROGRAM: &str = "tines-plugin-host";

/// How long a tick or halt may take before the child is taken to hang, by default.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_millis(1000);
/// Loading the plugin and creating nodes may read models: at least this long.
const SLOW_CALL_TIMEOUT: Duration = Duration::from_secs(30);

/// A plugin's isolation settings, from its entry in the config.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Isolation {
    /// How long one tick or halt may take before the child is killed.
    pub timeout: Duration,
    /// How long loading the plugin or creating a node may take (models are read then).
    pub load_timeout: Duration,
}

impl Default for Isolation {
    fn default() -> Self {
        Isolation {
            timeout: DEFAULT_TIMEOUT,
            load_timeout: SLOW_CALL_TIMEOUT,
        }
    }
}

/// Where `tines-plugin-host` is: `TINES_PLUGIN_HOST`, else beside the running
/// executable (or one folder up, for test binaries in `target/<profile>/deps`).
pub fn program() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os("TINES_PLUGIN_HOST") {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(format!(
                "TINES_PLUGIN_HOST names {}, which is not a file",
                p.display()
            ))
        };
    }
    let mut looked = Vec::new();
    if let Ok(exe) = std::env::current_exe() {
        let mut dir = exe.parent();
        for _ in 0..2 {
            let Some(d) = dir else { break };
            let p = d.join(PROGRAM);
            if p.is_file() {
                return Ok(p);
            }
            looked.push(d.display().to_string());
            dir = d.parent();
        }
    }
    Err(format!(
        "`isolate: process` needs the {PROGRAM} program, which is not in {} (build it with `cargo build -p tines-host`, or set TINES_PLUGIN_HOST)",
        looked.join(" or ")
    ))
}

/// One isolated plugin: its child process (when running) and the shared region.
pub struct Isolated {
    path: PathBuf,
    /// The plugin's own name, once its child has said it.
    name: std::sync::OnceLock<String>,
    program: PathBuf,
    timeout: Duration,
    load_timeout: Duration,
    /// The session's services, which the child's proxies call.
    services: Arc<Mutex<Option<std::sync::Weak<crate::services::ServiceTable>>>>,
    /// Where camera frames cross, written by the service thread.
    service_shm: Arc<Shm>,
    /// Where camera frames of the services the child provides cross, written by it.
    provided_shm: Shm,
    /// The pipes for calls into the services the child provides (none while no child
    /// runs). Locked apart from `inner`, so that a hung tick does not block them.
    calls: Mutex<Option<Calls>>,
    inner: Mutex<Inner>,
}

/// One child's pipes for calls into its services.
struct Calls {
    generation: u64,
    tx: File,
    rx: File,
    buf: Vec<u8>,
    /// The child, as a pidfd: killed without racing its reaping.
    pidfd: Option<OwnedFd>,
}

/// A service the child provides: made again, with its configuration, in every child.
struct ProvidedService {
    id: u64,
    index: u32,
    name: String,
    config: String,
    base_dir: String,
    start: bool,
    /// The child generation it exists in (0: none; its creation failed there).
    created_in: AtomicU64,
}

struct Inner {
    proc: Option<Proc>,
    /// Counts spawns: an instance made in an earlier child must be made again.
    generation: u64,
    next_id: u64,
    shm: Shm,
    restarts: u64,
    /// The services the child provides, in creation order.
    provided: Vec<Arc<ProvidedService>>,
}

struct Proc {
    child: Child,
    tx: Option<ChildStdin>,
    rx: ChildStdout,
    buf: Vec<u8>,
}

impl Drop for Proc {
    fn drop(&mut self) {
        // Closing its stdin ends the child; one that does not go is killed.
        drop(self.tx.take());
        let until = Instant::now() + Duration::from_millis(200);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Why a call into the child did not return normally.
enum Fault {
    /// The child died or broke the protocol; `what` says how.
    Died(String),
    /// The child's answer was an error (a failed create, a refused load).
    Refused(String),
}

fn signal_name(sig: i32) -> String {
    let name = match sig {
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGTRAP => "SIGTRAP",
        _ => return format!("signal {sig}"),
    };
    format!("{name} (signal {sig})")
}

impl Isolated {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Starts a child and loads the plugin in it; returns the LOADED reply's body.
    fn spawn(&self, inner: &mut Inner) -> Result<Vec<u8>, Fault> {
        inner.proc = None;
        let shm_fd = inner.shm.raw_fd();
        let service_shm_fd = self.service_shm.raw_fd();
        // The service pipes: the child's requests to the host, the host's replies.
        let (req_r, req_w) = pipe().map_err(Fault::Died)?;
        let (rep_r, rep_w) = pipe().map_err(Fault::Died)?;
        let (child_req, child_rep) = (req_w.as_raw_fd(), rep_r.as_raw_fd());
        // The pipes for the host's calls into the services the child provides.
        let (calls_r, calls_w) = pipe().map_err(Fault::Died)?;
        let (answers_r, answers_w) = pipe().map_err(Fault::Died)?;
        let (child_calls, child_answers) = (calls_r.as_raw_fd(), answers_w.as_raw_fd());
        let provided_shm_fd = self.provided_shm.raw_fd();
        let mut cmd = Command::new(&self.program);
        cmd.stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        // SAFETY: between fork and exec only async-signal-safe calls: fcntl, dup2, setpgid.
        unsafe {
            cmd.pre_exec(move || {
                // Out of the way first, so that placing one cannot overwrite another.
                let mut high = [0; 7];
                for (h, fd) in high.iter_mut().zip([
                    shm_fd,
                    child_req,
                    child_rep,
                    service_shm_fd,
                    child_calls,
                    child_answers,
                    provided_shm_fd,
                ]) {
                    *h = libc::fcntl(fd, libc::F_DUPFD_CLOEXEC, 10);
                    if *h < 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                for (h, at) in high.iter().zip([
                    shm::CHILD_FD,
                    services::CHILD_REQUESTS_FD,
                    services::CHILD_REPLIES_FD,
                    shm::CHILD_SERVICE_FD,
                    services::CHILD_PROVIDED_CALLS_FD,
                    services::CHILD_PROVIDED_REPLIES_FD,
                    shm::CHILD_PROVIDED_FD,
                ]) {
                    if libc::dup2(*h, at) < 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                // Its own process group: Ctrl-C at a terminal reaches the host, which
                // halts the tree (the plugin's halt included) and then ends the child.
                libc::setpgid(0, 0);
                Ok(())
            });
        }
        let mut child = cmd
            .spawn()
            .map_err(|e| Fault::Died(format!("cannot start {}: {e}", self.program.display())))?;
        // The child's ends are its own now; the host keeps the others, served by a thread
        // that ends when the child does.
        drop((req_w, rep_r, calls_r, answers_w));
        // SAFETY: pidfd_open on our own child, which is not reaped before `Proc` goes;
        // the result is checked.
        let pidfd = unsafe { libc::syscall(libc::SYS_pidfd_open, child.id() as libc::pid_t, 0) };
        // SAFETY: a fresh descriptor from pidfd_open, ours.
        let pidfd = (pidfd >= 0).then(|| unsafe { OwnedFd::from_raw_fd(pidfd as i32) });
        services::serve(
            req_r.into(),
            rep_w.into(),
            self.services.clone(),
            self.service_shm.clone(),
        );
        let (Some(tx), Some(rx)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(Fault::Died("the child has no pipes".into()));
        };
        inner.proc = Some(Proc {
            child,
            tx: Some(tx),
            rx,
            buf: Vec::new(),
        });
        inner.generation += 1;
        *self.lock_calls() = Some(Calls {
            generation: inner.generation,
            tx: File::from(calls_w),
            rx: File::from(answers_r),
            buf: Vec::new(),
            pidfd,
        });
        let mut o = Out::new(wire::LOAD);
        o.str(&self.path.display().to_string());
        let reply = self.request(inner, &o.buf, self.load_timeout, "loading")?;
        // A fresh child makes the plugin's services again, in order, before anything
        // else runs in it.
        for svc in inner.provided.clone() {
            svc.created_in.store(0, Ordering::Release);
            match self.create_in_child(inner, &svc) {
                Ok(()) => {}
                Err(Fault::Refused(m)) => tracing::error!(
                    "isolated plugin `{}`: service `{}` could not be made again in its new process: {m}",
                    self.name(),
                    svc.name
                ),
                Err(died) => return Err(died),
            }
        }
        Ok(reply)
    }

    fn lock_calls(&self) -> MutexGuard<'_, Option<Calls>> {
        self.calls.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Makes `svc` in the current child.
    fn create_in_child(&self, inner: &mut Inner, svc: &ProvidedService) -> Result<(), Fault> {
        let mut o = Out::new(wire::CREATE_SERVICE);
        o.u64(svc.id)
            .u32(svc.index)
            .str(&svc.name)
            .str(&svc.config)
            .str(&svc.base_dir)
            .u8(svc.start as u8);
        let during = format!("the creation of service `{}`", svc.name);
        self.request(inner, &o.buf, self.load_timeout, &during)?;
        svc.created_in.store(inner.generation, Ordering::Release);
        Ok(())
    }

    /// Sends one request and waits up to `timeout` for its reply, whose log records are
    /// emitted here; returns the reply from its tag on, or how the child failed (and the
    /// child is then gone).
    fn request(
        &self,
        inner: &mut Inner,
        msg: &[u8],
        timeout: Duration,
        during: &str,
    ) -> Result<Vec<u8>, Fault> {
        let Some(p) = inner.proc.as_mut() else {
            return Err(Fault::Died("is not running".into()));
        };
        let sent = match p.tx.as_mut() {
            Some(tx) => wire::write_frame(tx, msg),
            None => Err(std::io::Error::from(ErrorKind::BrokenPipe)),
        };
        let got = match sent {
            Ok(()) => read_reply(p, Instant::now() + timeout),
            Err(e) => Err(ReadError::Io(e)),
        };
        let reply = match got {
            Ok(r) => r,
            Err(e) => {
                let how = self.bury(inner, e, timeout);
                inner.restarts += 1;
                return Err(Fault::Died(format!("{how} during {during}")));
            }
        };
        let mut r = In::new(&reply);
        let parsed = (|| -> Result<usize, String> {
            let _tag = r.u8()?;
            let n = r.u32()?;
            for _ in 0..n {
                let level = r.u32()?;
                let (target, message, fields) = (r.str()?, r.str()?, r.str()?);
                if level & wire::TYPED_EVENT != 0 {
                    let level = level & !wire::TYPED_EVENT;
                    crate::trace_bridge::emit_event(level, &target, &message, &fields);
                    continue;
                }
                // SAFETY: views of strings alive for the call.
                unsafe {
                    crate::trace_bridge::log(
                        level,
                        abi::tines_str::borrow(&target),
                        abi::tines_str::borrow(&message),
                        abi::tines_str::borrow(&fields),
                    )
                };
            }
            Ok(r.at())
        })();
        match parsed {
            Ok(at) => {
                let mut body = vec![reply[0]];
                body.extend_from_slice(&reply[at..]);
                if reply[0] == wire::ERROR {
                    let msg = In::new(&body[1..]).str().unwrap_or_default();
                    return Err(Fault::Refused(msg));
                }
                Ok(body)
            }
            Err(e) => {
                inner.proc = None;
                Err(Fault::Died(format!(
                    "sent a malformed reply ({e}) during {during}"
                )))
            }
        }
    }

    /// Ends a child that failed a call and says how it went.
    fn bury(&self, inner: &mut Inner, e: ReadError, timeout: Duration) -> String {
        let Some(mut p) = inner.proc.take() else {
            return "was gone".into();
        };
        // Its service calls end with it (a call in flight sees its pipe close).
        if let Ok(mut calls) = self.calls.try_lock() {
            *calls = None;
        }
        let hung = matches!(e, ReadError::Timeout);
        if hung {
            let _ = p.child.kill();
        }
        // A child whose pipe closed is exiting: give it a moment to be reaped.
        let until = Instant::now() + Duration::from_millis(500);
        let status = loop {
            match p.child.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(1)),
                _ => {
                    let _ = p.child.kill();
                    break p.child.wait().ok();
                }
            }
        };
        if hung {
            return format!(
                "did not answer within {} ms and was killed",
                timeout.as_millis()
            );
        }
        match status {
            Some(s) if s.signal().is_some() => {
                format!("died of {}", signal_name(s.signal().unwrap_or(0)))
            }
            Some(s) if s.code().is_some() => {
                format!("exited with status {}", s.code().unwrap_or(0))
            }
            _ => match e {
                ReadError::Io(e) => format!("broke the pipe ({e})"),
                _ => "closed the pipe".into(),
            },
        }
    }

    fn name(&self) -> &str {
        self.name.get().map(String::as_str).unwrap_or("?")
    }

    fn fault_message(&self, what: &str) -> String {
        format!(
            "isolated plugin `{}` ({}): its process {what}; a fresh one is started for the next call",
            self.name(),
            self.path.display()
        )
    }
}

fn pipe() -> Result<(std::os::fd::OwnedFd, std::os::fd::OwnedFd), String> {
    use std::os::fd::FromRawFd;
    let mut fds = [0; 2];
    // SAFETY: pipe2 fills two descriptors we then own.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
        return Err(format!(
            "cannot create a pipe: {}",
            std::io::Error::last_os_error()
        ));
    }
    // SAFETY: fresh descriptors from pipe2.
    Ok(unsafe {
        (
            std::os::fd::OwnedFd::from_raw_fd(fds[0]),
            std::os::fd::OwnedFd::from_raw_fd(fds[1]),
        )
    })
}

enum ReadError {
    Timeout,
    Eof,
    Io(std::io::Error),
}

/// Reads one frame from the child, waiting at most until `deadline`.
fn read_reply(p: &mut Proc, deadline: Instant) -> Result<Vec<u8>, ReadError> {
    read_frame_until(&mut p.rx, &mut p.buf, deadline)
}

/// Reads one frame from `rx` (bytes read ahead are kept in `buf`), waiting at most until
/// `deadline`.
fn read_frame_until(
    rx: &mut (impl std::io::Read + AsRawFd),
    buf: &mut Vec<u8>,
    deadline: Instant,
) -> Result<Vec<u8>, ReadError> {
    loop {
        if buf.len() >= 4 {
            let len =
                wire::frame_len(buf[..4].try_into().unwrap_or_default()).map_err(ReadError::Io)?;
            if buf.len() >= 4 + len {
                let frame = buf[4..4 + len].to_vec();
                buf.drain(..4 + len);
                return Ok(frame);
            }
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(ReadError::Timeout);
        }
        let mut pfd = libc::pollfd {
            fd: rx.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        let ms = left.as_millis().clamp(1, i32::MAX as u128) as i32;
        // SAFETY: poll on one descriptor we own.
        let n = unsafe { libc::poll(&mut pfd, 1, ms) };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == ErrorKind::Interrupted {
                continue;
            }
            return Err(ReadError::Io(e));
        }
        if n == 0 {
            continue;
        }
        let mut chunk = [0u8; 64 * 1024];
        match rx.read(&mut chunk) {
            Ok(0) => return Err(ReadError::Eof),
            Ok(k) => buf.extend_from_slice(&chunk[..k]),
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(ReadError::Io(e)),
        }
    }
}

/// Starts `path` isolated and reads its descriptor from the child.
pub(crate) fn open(path: &Path, iso: Isolation) -> Result<Plugin, String> {
    let shown = path.display();
    if !path.exists() {
        return Err(format!("{shown}: plugin file not found"));
    }
    crate::elf::check(path).map_err(|e| format!("{shown}: cannot load plugin library: {e}"))?;
    let program = program().map_err(|e| format!("{shown}: {e}"))?;
    let shm = Shm::create().map_err(|e| format!("{shown}: {e}"))?;
    let isolated = Arc::new(Isolated {
        path: std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()),
        name: std::sync::OnceLock::new(),
        program,
        timeout: iso.timeout,
        load_timeout: iso.load_timeout.max(iso.timeout),
        services: Arc::new(Mutex::new(None)),
        service_shm: Arc::new(Shm::create().map_err(|e| format!("{shown}: {e}"))?),
        provided_shm: Shm::create().map_err(|e| format!("{shown}: {e}"))?,
        calls: Mutex::new(None),
        inner: Mutex::new(Inner {
            proc: None,
            generation: 0,
            next_id: 1,
            shm,
            restarts: 0,
            provided: Vec::new(),
        }),
    });
    let (name, version, specs, services, enums) = {
        let mut inner = isolated.lock();
        let body = match isolated.spawn(&mut inner) {
            Ok(b) => b,
            // The child's loader names the file already.
            Err(Fault::Refused(m)) => return Err(m),
            Err(Fault::Died(m)) => {
                return Err(format!("{shown}: the isolated plugin's process {m}"))
            }
        };
        parse_loaded(&body, &inner.shm).map_err(|e| format!("{shown}: {e}"))?
    };
    let _ = isolated.name.set(name.clone());
    Ok(Plugin {
        path: path.to_path_buf(),
        name,
        version,
        backend: crate::loader::Backend::Isolated(isolated),
        nodes: specs
            .into_iter()
            .map(|spec| PluginNodeType {
                spec,
                raw: std::ptr::null(),
            })
            .collect(),
        services: services
            .into_iter()
            .map(|(name, interface, doc)| PluginServiceType {
                // The wire carries no version: the core's are known, others unchecked.
                interface_version: crate::loader::standard_interface(&interface).map_or(0, |v| v.0),
                vtable_size: crate::loader::standard_interface(&interface).map_or(0, |v| v.1),
                name,
                interface,
                doc,
                raw: std::ptr::null(),
            })
            .collect(),
        enums,
    })
}

type Loaded = (
    String,
    String,
    Vec<NodeSpec>,
    Vec<(String, String, String)>,
    Vec<(String, i64)>,
);

fn parse_loaded(body: &[u8], shm: &Shm) -> Result<Loaded, String> {
    let mut r = In::new(&body[1..]);
    let name = r.str()?;
    let version = r.str()?;
    let n = r.u32()?;
    let mut specs = Vec::new();
    for _ in 0..n {
        let node = r.str()?;
        let kind = if r.u8()? == 1 {
            NodeKind::Condition
        } else {
            NodeKind::Action
        };
        let doc = r.str()?;
        let np = r.u32()?;
        let mut ports = Vec::new();
        for _ in 0..np {
            let pname = r.str()?;
            let ty = crate::loader::value_type(r.u32()?)?;
            let dir = match r.u8()? {
                0 => PortDir::Input,
                1 => PortDir::Output,
                _ => PortDir::InOut,
            };
            let optional = r.u8()? != 0;
            let pdoc = r.str()?;
            let mut arena = Arena::default();
            let default = match r.value(shm, &mut arena)? {
                // SAFETY: a view decoded just now into `arena` and `shm`.
                Some(v) => Some(unsafe { convert::from_c(&v) }?),
                None => None,
            };
            ports.push(PortSpec {
                name: pname,
                ty,
                dir,
                default,
                optional,
                doc: pdoc,
                names_entry: false,
            });
        }
        specs.push(NodeSpec::new(&node, kind, &doc, ports));
    }
    let ns = r.u32()?;
    let mut services = Vec::new();
    for _ in 0..ns {
        services.push((r.str()?, r.str()?, r.str()?));
    }
    let ne = r.u32()?;
    let mut enums = Vec::new();
    for _ in 0..ne {
        enums.push((r.str()?, r.u64()? as i64));
    }
    Ok((name, version, specs, services, enums))
}

/// The engine factory for node type `index` of an isolated plugin.
pub(crate) fn factory(plugin: Arc<Isolated>, index: u32) -> NodeFactory {
    Arc::new(move |init: &NodeInit<'_>| {
        let ports: Arc<[PortSpec]> = init.spec().ports.clone().into();
        let mut node = IsolatedNode {
            plugin: plugin.clone(),
            id: 0,
            index,
            literals: (0..ports.len()).map(|i| init.literal(i).cloned()).collect(),
            ports,
            path: init.path().to_string(),
            base_dir: crate::discovery::absolute(init.base_dir())
                .display()
                .to_string(),
            generation: 0,
            running: false,
        };
        let mut inner = plugin.lock();
        node.id = inner.next_id;
        inner.next_id += 1;
        node.create(&mut inner).map_err(|f| match f {
            Fault::Refused(m) => m,
            Fault::Died(m) => plugin.fault_message(&m),
        })?;
        drop(inner);
        Ok(Box::new(node) as Box<dyn Node>)
    })
}

struct IsolatedNode {
    plugin: Arc<Isolated>,
    id: u64,
    index: u32,
    ports: Arc<[PortSpec]>,
    literals: Vec<Option<Value>>,
    path: String,
    base_dir: String,
    /// The child generation this instance exists in.
    generation: u64,
    /// The last tick returned RUNNING.
    running: bool,
}

impl IsolatedNode {
    /// Makes the instance in the current child, starting one if there is none.
    fn create(&mut self, inner: &mut Inner) -> Result<(), Fault> {
        if inner.proc.is_none() {
            self.plugin.spawn(inner)?;
        }
        let mut o = Out::new(wire::CREATE);
        o.u64(self.id)
            .u32(self.index)
            .str(&self.path)
            .str(&self.base_dir)
            .u32(self.literals.len() as u32);
        let mut cursor = 0;
        let mut scratch = Vec::new();
        for l in &self.literals {
            match l {
                Some(v) => {
                    let view = convert::to_c(v, &mut scratch);
                    // SAFETY: a view of a value we own, alive for the call.
                    unsafe { o.value(&view, &inner.shm, &mut cursor) }.map_err(Fault::Refused)?;
                }
                None => {
                    o.none();
                }
            }
        }
        let during = format!("the creation of {}", self.path);
        let timeout = self.plugin.load_timeout;
        self.plugin.request(inner, &o.buf, timeout, &during)?;
        self.generation = inner.generation;
        Ok(())
    }

    /// One tick or halt in the child; the status, or why there is none.
    fn call(&mut self, ctx: &mut TickCtx<'_>, tag: u8) -> Result<Status, String> {
        let plugin = self.plugin.clone();
        let mut inner = plugin.lock();
        let died = |m: Fault| match m {
            Fault::Died(m) | Fault::Refused(m) => plugin.fault_message(&m),
        };
        if self.generation != inner.generation || inner.proc.is_none() {
            let was_running = self.running;
            self.running = false;
            if tag == wire::HALT {
                // Nothing runs in a child that is gone.
                return Ok(Status::Failure);
            }
            self.create(&mut inner).map_err(died)?;
            if was_running {
                return Err(format!(
                    "isolated plugin `{}`: its process was restarted while this node was RUNNING; its progress is lost",
                    plugin.name()
                ));
            }
        }
        let mut o = Out::new(tag);
        o.u64(self.id).f64(ctx.now().as_secs_f64());
        let mut inputs = Out { buf: Vec::new() };
        let mut cursor = 0;
        let mut scratch = Vec::new();
        for (i, p) in self.ports.iter().enumerate() {
            match (p.dir, ctx.input(i)) {
                (PortDir::Input | PortDir::InOut, Some(v)) => {
                    let view = convert::to_c(v, &mut scratch);
                    // SAFETY: a view of the engine's value, alive for the call.
                    unsafe { inputs.value(&view, &inner.shm, &mut cursor) }
                        .map_err(|e| format!("input `{}`: {e}", p.name))?;
                }
                _ => {
                    inputs.none();
                }
            }
        }
        o.u64(cursor as u64).u32(self.ports.len() as u32);
        o.buf.extend_from_slice(&inputs.buf);
        let during = format!(
            "the {} of {}",
            if tag == wire::HALT { "halt" } else { "tick" },
            self.path
        );
        let reply = plugin
            .request(&mut inner, &o.buf, plugin.timeout, &during)
            .map_err(died)?;
        let mut r = In::new(&reply[1..]);
        let parsed = (|| -> Result<(u32, Option<String>), String> {
            let status = r.u32()?;
            let failure = if r.u8()? == 1 { Some(r.str()?) } else { None };
            let n = r.u32()?;
            for _ in 0..n {
                let port = r.u32()? as usize;
                let mut arena = Arena::default();
                let v = r
                    .value(&inner.shm, &mut arena)?
                    .ok_or("an output without a value")?;
                let name = self.ports.get(port).map(|p| p.name.as_str()).unwrap_or("?");
                // SAFETY: a view decoded just now into `arena` and the shared region.
                let v =
                    unsafe { convert::from_c(&v) }.map_err(|e| format!("output `{name}`: {e}"))?;
                ctx.set(port, v)
                    .map_err(|e| format!("output `{name}`: {e}"))?;
            }
            Ok((status, failure))
        })();
        drop(inner);
        let (status, failure) = parsed?;
        let s = match Status::from_c(status) {
            Some(Status::Failure) => {
                if let Some(f) = failure {
                    return Err(f);
                }
                Status::Failure
            }
            Some(s) => s,
            None => return Err(format!("plugin returned an invalid status code {status}")),
        };
        Ok(s)
    }
}

impl Node for IsolatedNode {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match self.call(ctx, wire::TICK) {
            Ok(s) => {
                self.running = s == Status::Running;
                s
            }
            Err(reason) => {
                // The engine reports the failure with its reason, once.
                self.running = false;
                ctx.fail(reason)
            }
        }
    }

    fn halt(&mut self, ctx: &mut TickCtx<'_>) {
        if let Err(reason) = self.call(ctx, wire::HALT) {
            tracing::error!(node = %ctx.path(), "halt: {reason}");
        }
        self.running = false;
    }
}

impl Drop for IsolatedNode {
    fn drop(&mut self) {
        let mut inner = self.plugin.lock();
        if inner.generation != self.generation {
            return;
        }
        let mut o = Out::new(wire::DESTROY);
        o.u64(self.id);
        if let Some(tx) = inner.proc.as_mut().and_then(|p| p.tx.as_mut()) {
            let _ = wire::write_frame(tx, &o.buf);
        }
    }
}

impl Isolated {
    /// Gives the child's service proxies the session's services.
    pub(crate) fn attach_services(&self, table: &Arc<crate::services::ServiceTable>) {
        *self.services.lock().unwrap_or_else(|e| e.into_inner()) = Some(Arc::downgrade(table));
    }

    /// How many times the child died or hung and was replaced.
    pub fn restarts(&self) -> u64 {
        self.lock().restarts
    }
}

/// Loads `path` in a child process and ends it: whether the plugin passes the loader's
/// checks without crashing or hanging (for scanning folders of unknown files).
pub(crate) fn probe(path: &Path) -> Result<(), String> {
    open(
        path,
        Isolation {
            timeout: Duration::from_secs(5),
            load_timeout: Duration::from_secs(5),
        },
    )
    .map(drop)
}

impl Isolated {
    /// Makes service type `index` as `name` in the child (or only declares it there, when
    /// `start` is false) and returns what the host's service table holds for it: a proxy
    /// for a Robot, Camera or ForceTorque; `None` for a plugin-defined interface, which
    /// only the plugin's own nodes can use.
    pub(crate) fn create_service(
        self: &Arc<Self>,
        index: u32,
        name: &str,
        interface: &str,
        config: String,
        base_dir: &Path,
        start: bool,
    ) -> Result<Option<abi::tines_service_ref>, String> {
        let mut inner = self.lock();
        let svc = Arc::new(ProvidedService {
            id: inner.next_id,
            index,
            name: name.to_string(),
            config,
            base_dir: crate::discovery::absolute(base_dir).display().to_string(),
            start,
            created_in: AtomicU64::new(0),
        });
        inner.next_id += 1;
        if inner.proc.is_none() {
            self.spawn(&mut inner).map_err(|f| match f {
                Fault::Refused(m) => m,
                Fault::Died(m) => self.fault_message(&m),
            })?;
        }
        self.create_in_child(&mut inner, &svc)
            .map_err(|f| match f {
                Fault::Refused(m) => m,
                Fault::Died(m) => self.fault_message(&m),
            })?;
        let generation = inner.generation;
        inner.provided.push(svc.clone());
        drop(inner);
        if !services::proxied(interface) {
            return Ok(None);
        }
        if !start {
            // Checks only: the host's "not started" table, as for an in-process service.
            return Ok(crate::services::unstarted_vtable(interface).map(|vtable| {
                abi::tines_service_ref {
                    vtable,
                    handle: std::ptr::null_mut(),
                }
            }));
        }
        let link = ProvidedLink {
            plugin: self.clone(),
            service: svc,
            seen: AtomicU64::new(generation),
        };
        Ok(Some(services::proxy_ref(name, interface, Arc::new(link))))
    }

    /// Replaces a child whose service calls failed (generation `dead`), unless that
    /// happened already; the services are made again in the new one.
    /// Returns the generation running now.
    fn restart_after(&self, dead: u64) -> Result<u64, String> {
        let mut inner = self.lock();
        if inner.generation == dead && inner.proc.is_some() {
            inner.proc = None;
            inner.restarts += 1;
        }
        if inner.proc.is_none() {
            self.spawn(&mut inner).map_err(|f| match f {
                Fault::Died(m) | Fault::Refused(m) => m,
            })?;
        }
        Ok(inner.generation)
    }
}

/// The host's way into one service an isolated plugin provides.
struct ProvidedLink {
    plugin: Arc<Isolated>,
    service: Arc<ProvidedService>,
    /// The child generation whose instance the callers have been talking to.
    seen: AtomicU64,
}

impl ProvidedLink {
    fn who(&self) -> String {
        format!(
            "service `{}` of isolated plugin `{}` ({})",
            self.service.name,
            self.plugin.name(),
            self.plugin.path.display()
        )
    }
}

impl services::Link for ProvidedLink {
    fn roundtrip(&self, msg: &[u8], then: &mut services::ReplyFn<'_>) -> Result<(), String> {
        let stop = services::is_stop(msg);
        let seen = self.seen.load(Ordering::Acquire);
        let mut calls = self.plugin.lock_calls();
        let live = calls.as_ref().map(|c| c.generation);
        let created = self.service.created_in.load(Ordering::Acquire);
        match live {
            Some(g) if g == seen && created == g => {}
            _ if stop => {
                // Its process is gone, or was replaced: nothing of that instance moves.
                return Ok(());
            }
            Some(g) if created == g => {
                // A new process made the service again: its first call is refused, so a
                // caller that watched a motion of the old one is not misled.
                self.seen.store(g, Ordering::Release);
                return Err(format!(
                    "{}: its process was restarted and the service made again; what the old instance was doing is lost",
                    self.who()
                ));
            }
            Some(g) => {
                return Err(format!(
                    "{}: it could not be made again in the plugin's new process (generation {g}); see the log",
                    self.who()
                ));
            }
            None => {
                drop(calls);
                let why = match self.plugin.restart_after(seen) {
                    Ok(g) => {
                        // This refusal is the one a restart owes its callers.
                        self.seen.store(g, Ordering::Release);
                        "a fresh one was started and the service made again"
                    }
                    Err(_) => "a fresh one could not be started",
                };
                return Err(format!(
                    "{}: its process is gone; {why}; this call is refused, since what the old instance was doing is lost",
                    self.who()
                ));
            }
        }
        let Some(c) = calls.as_mut() else {
            return Err(format!("{}: its process is gone", self.who()));
        };
        // A read may wait for samples as long as it asked, on top of the plugin's timeout.
        let wait = services::read_wait(msg).unwrap_or(0.0).min(3600.0);
        let timeout = self.plugin.timeout + Duration::from_secs_f64(wait);
        let sent = wire::write_frame(&mut c.tx, msg);
        let got = match sent {
            Ok(()) => read_frame_until(&mut c.rx, &mut c.buf, Instant::now() + timeout),
            Err(e) => Err(ReadError::Io(e)),
        };
        match got {
            Ok(reply) => then(services::split_reply(&reply)?, &self.plugin.provided_shm),
            Err(e) => {
                let hung = matches!(e, ReadError::Timeout);
                if hung {
                    if let Some(fd) = &c.pidfd {
                        // SAFETY: pidfd_send_signal on our pidfd; no siginfo.
                        unsafe {
                            libc::syscall(
                                libc::SYS_pidfd_send_signal,
                                fd.as_raw_fd(),
                                libc::SIGKILL,
                                std::ptr::null::<libc::siginfo_t>(),
                                0,
                            )
                        };
                    }
                }
                *calls = None;
                let what = if hung {
                    format!(
                        "did not answer within {} ms and was killed",
                        timeout.as_millis()
                    )
                } else {
                    "died".to_string()
                };
                Err(format!(
                    "{}: its process {what} during the call; a fresh one is started for the next call",
                    self.who()
                ))
            }
        }
    }
}

impl Drop for ProvidedLink {
    fn drop(&mut self) {
        let mut inner = self.plugin.lock();
        inner.provided.retain(|s| s.id != self.service.id);
        if self.service.created_in.load(Ordering::Acquire) != inner.generation {
            return;
        }
        let mut o = Out::new(wire::DESTROY_SERVICE);
        o.u64(self.service.id);
        if let Some(tx) = inner.proc.as_mut().and_then(|p| p.tx.as_mut()) {
            let _ = wire::write_frame(tx, &o.buf);
        }
    }
}
