//! Watching a tree tick from outside: the hook a run record (and a live view) is built on.
//!
//! An [`Observer`] attached with [`crate::Tree::set_observer`] hears every result of
//! every engine node (leaves and the control nodes the engine runs itself), every halt,
//! every failure reason and the end of every tick, with the blackboard to read what was
//! written. It rides on the per-node trace path, so a tree with no observer and no
//! tracing subscriber ticks exactly as before: one flag test per node.

use std::time::Duration;

use crate::blackboard::Blackboard;
use crate::status::Status;

/// Hears a tree's ticks; called on the ticking thread, so it must be quick (buffer,
/// don't write files or sockets here if it can be helped).
pub trait Observer: Send {
    /// Node `node` (engine node index, see [`crate::Tree::node_stats`]'s order) returned
    /// `status` at tick time `now`; the tick of the node took `busy` of wall time, its
    /// children's included. `was_running`: it was RUNNING before this tick.
    fn status(
        &mut self,
        node: u32,
        status: Status,
        was_running: bool,
        busy: Duration,
        bb: &Blackboard,
    );
    /// Node `node` was halted while RUNNING.
    fn halted(&mut self, node: u32);
    /// Node `node` failed with this reason (it is also logged).
    fn failure(&mut self, node: u32, reason: &str);
    /// Tick `tick` starts at tick time `now`.
    fn tick_start(&mut self, _tick: u64, _now: Duration) {}
    /// Tick `tick` ended with `status` (or a halt of the whole tree ended, `None`).
    fn tick_end(&mut self, tick: u64, now: Duration, status: Option<Status>, bb: &Blackboard);
}
