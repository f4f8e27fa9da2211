//! The shared memory that carries tensors between the host and a plugin's process.
//!
//! One memfd per isolated plugin, created by the host and handed to each child it spawns
//! as file descriptor 3. Both sides map one fixed window of address space over it and
//! grow the file with `ftruncate` when they need more, so a mapping never moves: a
//! tensor view handed to the plugin stays valid while the other side writes more.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};

/// Address space reserved for the region; the file grows inside it as needed. More
/// tensor bytes than this in one call is refused.
pub(crate) const WINDOW: usize = 1 << 32;
/// The descriptor numbers a child finds the tensor region and the service region at.
pub(crate) const CHILD_FD: RawFd = 3;
pub(crate) const CHILD_SERVICE_FD: RawFd = 6;
/// Where the child puts camera frames of the services it provides, for the host.
pub(crate) const CHILD_PROVIDED_FD: RawFd = 9;

pub(crate) struct Shm {
    fd: OwnedFd,
    base: *mut u8,
}

// SAFETY: the mapping is plain memory owned by this value; the protocol has one request
// in flight per region, so the two sides never write the same bytes at once, and on each
// side one thread at a time uses a region (the tick's thread the tensor region, the
// service thread the service region).
unsafe impl Send for Shm {}
// SAFETY: as for Send: shared use is serialised by the protocol (one request in flight per
// region), and the value itself (descriptor, base address) never changes after `map`.
unsafe impl Sync for Shm {}

impl Shm {
    /// A new, empty region (the host's side).
    pub(crate) fn create() -> Result<Shm, String> {
        // SAFETY: memfd_create with a NUL-terminated name; the result is checked.
        let fd = unsafe { libc::memfd_create(c"tines-isolate".as_ptr(), libc::MFD_CLOEXEC) };
        if fd < 0 {
            return Err(format!(
                "cannot create shared memory: {}",
                std::io::Error::last_os_error()
            ));
        }
        // SAFETY: fd is a fresh descriptor we own.
        Shm::map(unsafe { OwnedFd::from_raw_fd(fd) })
    }

    /// A region a child was handed at descriptor `at` (the child's side).
    pub(crate) fn inherited(at: RawFd) -> Result<Shm, String> {
        // SAFETY: the host put the region at `at` before exec; nothing else owns it.
        let fd = unsafe { OwnedFd::from_raw_fd(at) };
        Shm::map(fd)
    }

    fn map(fd: OwnedFd) -> Result<Shm, String> {
        // SAFETY: a shared mapping of our own descriptor at an address the kernel picks;
        // pages past the file's end are never touched (see `ensure` and `check`).
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                WINDOW,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED | libc::MAP_NORESERVE,
                fd.as_raw_fd(),
                0,
            )
        };
        if base == libc::MAP_FAILED {
            return Err(format!(
                "cannot map shared memory: {}",
                std::io::Error::last_os_error()
            ));
        }
        Ok(Shm {
            fd,
            base: base.cast(),
        })
    }

    pub(crate) fn raw_fd(&self) -> RawFd {
        self.fd.as_raw_fd()
    }

    /// The file's current size: how much of the window may be touched.
    pub(crate) fn len(&self) -> usize {
        // SAFETY: `libc::stat` is plain integers, for which all-zero bytes are valid.
        let mut st: libc::stat = unsafe { std::mem::zeroed() };
        // SAFETY: fstat on our own open descriptor, writing into a struct we own.
        if unsafe { libc::fstat(self.fd.as_raw_fd(), &mut st) } != 0 {
            return 0;
        }
        st.st_size as usize
    }

    /// Grows the file so that `[0, end)` may be written.
    pub(crate) fn ensure(&self, end: usize) -> Result<(), String> {
        if end > WINDOW {
            return Err(format!(
                "{end} bytes of tensors in one call, more than the {WINDOW} the shared region holds"
            ));
        }
        if end <= self.len() {
            return Ok(());
        }
        let size = end.next_power_of_two().clamp(1 << 20, WINDOW);
        // SAFETY: ftruncate on our descriptor.
        if unsafe { libc::ftruncate(self.fd.as_raw_fd(), size as libc::off_t) } != 0 {
            return Err(format!(
                "cannot grow shared memory to {size} bytes: {}",
                std::io::Error::last_os_error()
            ));
        }
        Ok(())
    }

    /// Whether `[offset, offset + len)` lies inside the file: the other side's offsets
    /// are checked before anything is read there, so a lie is an error, not a SIGBUS.
    pub(crate) fn check(&self, offset: usize, len: usize) -> Result<(), String> {
        match offset.checked_add(len) {
            Some(end) if end <= self.len() => Ok(()),
            _ => Err(format!(
                "tensor at bytes {offset}..+{len} lies outside the shared region ({} bytes)",
                self.len()
            )),
        }
    }

    pub(crate) fn ptr(&self, offset: usize) -> *mut u8 {
        // SAFETY: callers check offset against the file size first; within the window.
        unsafe { self.base.add(offset) }
    }
}

impl Drop for Shm {
    fn drop(&mut self) {
        // SAFETY: unmapping the window mapped in `map`.
        unsafe { libc::munmap(self.base.cast(), WINDOW) };
    }
}
