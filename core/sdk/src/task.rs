//! Work longer than a tick, on a worker thread that halt can cancel.
//!
//! A node starts a [`Task`] on its first tick and returns RUNNING; each later tick
//! polls it; `halt` (or dropping the task) cancels it. The closure gets a
//! [`CancelToken`] to check between steps, so cancellation is prompt but cooperative:
//! a thread cannot be killed safely.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use crossbeam_channel::{bounded, Receiver, TryRecvError};

/// Tells a task's closure that its node was halted.
#[derive(Clone, Debug, Default)]
pub struct CancelToken(Arc<AtomicBool>);

impl CancelToken {
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }
}

/// A running piece of work producing a `T`.
pub struct Task<T: Send + 'static> {
    rx: Receiver<std::thread::Result<T>>,
    cancel: CancelToken,
    handle: Option<JoinHandle<()>>,
}

/// What a poll found.
#[derive(Debug)]
pub enum Poll<T> {
    Pending,
    Ready(T),
    /// The closure panicked; the message.
    Panicked(String),
}

impl<T: Send + 'static> Task<T> {
    /// Starts `work` on its own thread.
    pub fn spawn(name: &str, work: impl FnOnce(&CancelToken) -> T + Send + 'static) -> Self {
        let (tx, rx) = bounded(1);
        let cancel = CancelToken::default();
        let c = cancel.clone();
        let handle = std::thread::Builder::new()
            .name(format!("tines-task-{name}"))
            .spawn(move || {
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&c)));
                let _ = tx.send(r);
            })
            .expect("spawning a task thread");
        Task {
            rx,
            cancel,
            handle: Some(handle),
        }
    }

    pub fn poll(&mut self) -> Poll<T> {
        match self.rx.try_recv() {
            Ok(Ok(v)) => {
                self.join();
                Poll::Ready(v)
            }
            Ok(Err(p)) => {
                self.join();
                Poll::Panicked(crate::decl::panic_message(&*p))
            }
            Err(TryRecvError::Empty) => Poll::Pending,
            Err(TryRecvError::Disconnected) => {
                Poll::Panicked("the task ended without a result".into())
            }
        }
    }

    /// Asks the work to stop and does not wait for it.
    pub fn cancel(&mut self) {
        self.cancel.0.store(true, Ordering::Release);
    }

    /// Cancels and waits until the thread has finished.
    pub fn cancel_and_wait(mut self) {
        self.cancel();
        self.join();
    }

    fn join(&mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl<T: Send + 'static> Drop for Task<T> {
    fn drop(&mut self) {
        self.cancel();
    }
}
