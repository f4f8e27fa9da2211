//! Engine control nodes: BehaviorTree.CPP 4.10's control and decorator nodes, each as
//! its implementation behaves (see `docs/format.md` for the few deliberate deviations).
//!
//! Every control node runs here, the plain composites too (bonsai-bt has no halt, no
//! retry, no counted parallel, no SKIPPED and no wake-up, and restarting its trees
//! costs as much as ticking them; see `tree.rs`). Each node owns its children and halts
//! what it abandons in the same tick, siblings in index order, each child's subtree
//! deepest first.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Duration;

use crate::node::{Condition, HookCtx};
use crate::registry::ControlKind;
use crate::status::Status;
use crate::tree::{Child, Core};
use crate::value::{Value, ValueType};

pub(crate) struct Control {
    state: State,
    children: Vec<Child>,
}

enum State {
    /// Sequence, Fallback, their Async forms and SequenceWithMemory.
    Sequence {
        index: usize,
        skipped: usize,
        fallback: bool,
        asynch: bool,
        memory: bool,
    },
    Reactive {
        fallback: bool,
    },
    Parallel {
        done: Vec<bool>,
        successes: usize,
        failures: usize,
    },
    ParallelAll {
        done: Vec<bool>,
        failures: usize,
    },
    IfThenElse {
        branch: usize,
    },
    WhileDoElse,
    TryCatch {
        index: usize,
        skipped: usize,
        in_catch: bool,
    },
    Switch {
        cases: usize,
        running: Option<usize>,
    },
    Inverter,
    ForceSuccess,
    ForceFailure,
    Retry {
        tries: i64,
    },
    Repeat {
        cycles: i64,
    },
    KeepRunningUntilFailure,
    Timeout {
        started: Option<Duration>,
    },
    Delay {
        started: Option<Duration>,
    },
    RunOnce {
        result: Option<Status>,
    },
    Precondition {
        cond: Box<dyn Condition>,
        child_running: bool,
    },
    EntryUpdated {
        if_not_updated: Status,
        seen: u64,
        child_running: bool,
    },
    Loop {
        elem: ValueType,
        queue: Option<VecDeque<Value>>,
        child_running: bool,
    },
    /// A SubTree with pre/post-conditions: its body, ticked as is.
    Pass,
}

impl Control {
    /// `cond` is Precondition's compiled `if`; other kinds take none.
    pub(crate) fn new(
        kind: ControlKind,
        children: Vec<Child>,
        cond: Option<Box<dyn Condition>>,
    ) -> Self {
        let n = children.len();
        let seq = |fallback, asynch, memory| State::Sequence {
            index: 0,
            skipped: 0,
            fallback,
            asynch,
            memory,
        };
        let state = match kind {
            ControlKind::Sequence => seq(false, false, false),
            ControlKind::AsyncSequence => seq(false, true, false),
            ControlKind::SequenceWithMemory => seq(false, false, true),
            ControlKind::Fallback => seq(true, false, false),
            ControlKind::AsyncFallback => seq(true, true, false),
            ControlKind::ReactiveSequence => State::Reactive { fallback: false },
            ControlKind::ReactiveFallback => State::Reactive { fallback: true },
            ControlKind::Parallel => State::Parallel {
                done: vec![false; n],
                successes: 0,
                failures: 0,
            },
            ControlKind::ParallelAll => State::ParallelAll {
                done: vec![false; n],
                failures: 0,
            },
            ControlKind::IfThenElse => State::IfThenElse { branch: 0 },
            ControlKind::WhileDoElse => State::WhileDoElse,
            ControlKind::TryCatch => State::TryCatch {
                index: 0,
                skipped: 0,
                in_catch: false,
            },
            ControlKind::Switch(cases) => State::Switch {
                cases: cases as usize,
                running: None,
            },
            ControlKind::Inverter => State::Inverter,
            ControlKind::ForceSuccess => State::ForceSuccess,
            ControlKind::ForceFailure => State::ForceFailure,
            ControlKind::RetryUntilSuccessful => State::Retry { tries: 0 },
            ControlKind::Repeat => State::Repeat { cycles: 0 },
            ControlKind::KeepRunningUntilFailure => State::KeepRunningUntilFailure,
            ControlKind::Timeout => State::Timeout { started: None },
            ControlKind::Delay => State::Delay { started: None },
            ControlKind::RunOnce => State::RunOnce { result: None },
            ControlKind::Precondition => State::Precondition {
                cond: cond.expect("the compiler builds Precondition's condition"),
                child_running: false,
            },
            ControlKind::SkipUnlessUpdated | ControlKind::WaitValueUpdate => State::EntryUpdated {
                if_not_updated: if kind == ControlKind::SkipUnlessUpdated {
                    Status::Skipped
                } else {
                    Status::Running
                },
                seen: 0,
                child_running: false,
            },
            ControlKind::Loop(elem) => State::Loop {
                elem,
                queue: None,
                child_running: false,
            },
            ControlKind::SubTree => State::Pass,
        };
        Control { state, children }
    }

    /// BehaviorTree.CPP's `resetChildren`/`haltChildren`: halts every RUNNING child in
    /// index order.
    fn halt_children(&mut self, core: &mut Core) {
        for c in self.children.iter_mut() {
            c.halt(core);
        }
    }

    fn halt_children_from(&mut self, core: &mut Core, from: usize) {
        for c in self.children[from..].iter_mut() {
            c.halt(core);
        }
    }

    /// Called when the tree stops caring about this node: halt RUNNING children, then
    /// forget progress (except SequenceWithMemory's index, which BehaviorTree.CPP also
    /// keeps across a halt).
    pub(crate) fn halt(&mut self, core: &mut Core, id: u32) {
        if let State::TryCatch { in_catch, .. } = self.state {
            self.halt_try_catch(core, id, in_catch);
        }
        self.halt_children(core);
        self.reset_state();
    }

    fn reset_state(&mut self) {
        match &mut self.state {
            State::Sequence {
                index,
                skipped,
                memory,
                ..
            } => {
                if !*memory {
                    *index = 0;
                }
                *skipped = 0;
            }
            State::Reactive { .. }
            | State::WhileDoElse
            | State::Inverter
            | State::ForceSuccess
            | State::ForceFailure
            | State::KeepRunningUntilFailure
            | State::RunOnce { .. }
            | State::Pass => {}
            State::Parallel {
                done,
                successes,
                failures,
            } => {
                done.iter_mut().for_each(|d| *d = false);
                *successes = 0;
                *failures = 0;
            }
            State::ParallelAll { done, failures } => {
                done.iter_mut().for_each(|d| *d = false);
                *failures = 0;
            }
            State::IfThenElse { branch } => *branch = 0,
            State::TryCatch {
                index,
                skipped,
                in_catch,
            } => {
                *index = 0;
                *skipped = 0;
                *in_catch = false;
            }
            State::Switch { running, .. } => *running = None,
            State::Retry { tries } => *tries = 0,
            State::Repeat { cycles } => *cycles = 0,
            State::Timeout { started } | State::Delay { started } => *started = None,
            State::Precondition { child_running, .. } => *child_running = false,
            State::EntryUpdated { child_running, .. } => *child_running = false,
            State::Loop {
                queue,
                child_running,
                ..
            } => {
                *queue = None;
                *child_running = false;
            }
        }
    }

    /// Ticks the node. `id` is its engine node (for its ports); `active` says whether
    /// it was RUNNING before this tick (BehaviorTree.CPP: not IDLE).
    pub(crate) fn tick(&mut self, core: &mut Core, id: u32, active: bool) -> Status {
        match &mut self.state {
            State::Sequence { .. } => self.tick_sequence(core, active),
            State::Reactive { fallback } => {
                let fallback = *fallback;
                self.tick_reactive(core, fallback)
            }
            State::Parallel { .. } => self.tick_parallel(core, id),
            State::ParallelAll { .. } => self.tick_parallel_all(core, id),
            State::IfThenElse { branch } => {
                if *branch == 0 {
                    match self.children[0].tick(core) {
                        Status::Running => return Status::Running,
                        Status::Success => *branch = 1,
                        Status::Failure if self.children.len() == 3 => *branch = 2,
                        Status::Failure => return Status::Failure,
                        Status::Skipped => {
                            return fail(core, "the condition (first child) was skipped".into())
                        }
                    }
                }
                let b = *branch;
                let s = self.children[b].tick(core);
                if s != Status::Running {
                    self.halt_children(core);
                    self.reset_state();
                }
                s
            }
            State::WhileDoElse => {
                let s = match self.children[0].tick(core) {
                    Status::Running => return Status::Running,
                    Status::Success => {
                        if self.children.len() == 3 {
                            self.children[2].halt(core);
                        }
                        self.children[1].tick(core)
                    }
                    Status::Failure => {
                        if self.children.len() == 3 {
                            self.children[1].halt(core);
                            self.children[2].tick(core)
                        } else {
                            Status::Failure
                        }
                    }
                    Status::Skipped => {
                        self.halt_children(core);
                        return fail(core, "the condition (first child) was skipped".into());
                    }
                };
                if s != Status::Running {
                    self.halt_children(core);
                }
                s
            }
            State::TryCatch { .. } => self.tick_try_catch(core, active),
            State::Switch { .. } => self.tick_switch(core, id),
            State::Inverter => match self.children[0].tick(core) {
                Status::Success => Status::Failure,
                Status::Failure => Status::Success,
                s => s,
            },
            State::ForceSuccess => match self.children[0].tick(core) {
                s if s.is_completed() => Status::Success,
                s => s,
            },
            State::ForceFailure => match self.children[0].tick(core) {
                s if s.is_completed() => Status::Failure,
                s => s,
            },
            State::Retry { .. } => self.tick_retry(core, id),
            State::Repeat { .. } => self.tick_repeat(core, id),
            State::KeepRunningUntilFailure => match self.children[0].tick(core) {
                Status::Failure => Status::Failure,
                _ => Status::Running,
            },
            State::Timeout { started } => {
                let limit = match port_int(core, id, 0) {
                    Ok(m) if m >= 0 => m as u64,
                    Ok(m) => return fail(core, format!("msec is {m}; it cannot be negative")),
                    Err(e) => return fail(core, e),
                };
                let t0 = *started.get_or_insert(core.env.now);
                // msec 0: no time limit, as in BehaviorTree.CPP.
                if limit > 0 && core.env.now.saturating_sub(t0) >= Duration::from_millis(limit) {
                    self.children[0].halt(core);
                    self.reset_state();
                    return fail(core, format!("timed out after {limit} ms"));
                }
                let s = self.children[0].tick(core);
                if s.is_completed() {
                    self.reset_state();
                }
                s
            }
            State::Delay { started } => {
                let delay = match port_int(core, id, 0) {
                    Ok(m) if m >= 0 => Duration::from_millis(m as u64),
                    Ok(m) => {
                        return fail(core, format!("delay_msec is {m}; it cannot be negative"))
                    }
                    Err(e) => return fail(core, e),
                };
                let t0 = *started.get_or_insert(core.env.now);
                if core.env.now.saturating_sub(t0) < delay {
                    return Status::Running;
                }
                let s = self.children[0].tick(core);
                if s.is_completed() {
                    self.reset_state();
                }
                s
            }
            State::RunOnce { result } => {
                if let Some(r) = *result {
                    let skip = core.input(id, 0).and_then(|v| v.as_bool()).unwrap_or(true);
                    return if skip { Status::Skipped } else { r };
                }
                let s = self.children[0].tick(core);
                if s.is_completed() {
                    *result = Some(s);
                }
                s
            }
            State::Precondition {
                cond,
                child_running,
            } => {
                let otherwise = match core.input(id, 1).as_ref().map(status_value) {
                    Some(Ok(s)) => s,
                    Some(Err(e)) => return fail(core, e),
                    None => Status::Failure,
                };
                if !*child_running {
                    let n = &core.nodes[id as usize];
                    let mut ctx = HookCtx {
                        info: &n.info,
                        env: &mut core.env,
                    };
                    match cond.eval(&mut ctx) {
                        Ok(true) => {}
                        Ok(false) => return otherwise,
                        Err(e) => return fail(core, e),
                    }
                }
                let s = self.children[0].tick(core);
                let State::Precondition { child_running, .. } = &mut self.state else {
                    unreachable!()
                };
                *child_running = s == Status::Running;
                s
            }
            State::EntryUpdated { .. } => self.tick_entry_updated(core, id),
            State::Loop { .. } => self.tick_loop(core, id),
            State::Pass => self.children[0].tick(core),
        }
    }

    fn tick_sequence(&mut self, core: &mut Core, active: bool) -> Status {
        let State::Sequence {
            index,
            skipped,
            fallback,
            asynch,
            memory,
        } = &mut self.state
        else {
            unreachable!()
        };
        let (fallback, asynch, memory) = (*fallback, *asynch, *memory);
        // The status that ends the sequence, and the one that moves it on.
        let (stop, next) = if fallback {
            (Status::Success, Status::Failure)
        } else {
            (Status::Failure, Status::Success)
        };
        if !active {
            *skipped = 0;
        }
        let n = self.children.len();
        while *index < n {
            let child = &mut self.children[*index];
            let was_running = child.is_running(core);
            match child.tick(core) {
                Status::Running => return Status::Running,
                s if s == stop => {
                    if memory {
                        // The index stays: the next tick resumes at the failed child.
                        let from = *index;
                        self.halt_children_from(core, from);
                    } else {
                        *index = 0;
                        for c in self.children.iter_mut() {
                            c.halt(core);
                        }
                    }
                    return s;
                }
                Status::Skipped => {
                    *index += 1;
                    *skipped += 1;
                }
                _ => {
                    *index += 1;
                    // Give the tree a fresh tick before the next child, so that reactive
                    // nodes above see it (BehaviorTree.CPP's wake-up).
                    if (memory || asynch) && !was_running && *index < n {
                        core.wake = true;
                        return Status::Running;
                    }
                }
            }
        }
        let all_skipped = *skipped == n;
        *index = 0;
        *skipped = 0;
        for c in self.children.iter_mut() {
            c.halt(core);
        }
        if all_skipped {
            Status::Skipped
        } else {
            next
        }
    }

    fn tick_reactive(&mut self, core: &mut Core, fallback: bool) -> Status {
        let (stop, pass) = if fallback {
            (Status::Success, Status::Failure)
        } else {
            (Status::Failure, Status::Success)
        };
        let mut all_skipped = true;
        for i in 0..self.children.len() {
            let s = self.children[i].tick(core);
            all_skipped &= s == Status::Skipped;
            match s {
                Status::Running => {
                    for (j, c) in self.children.iter_mut().enumerate() {
                        if j != i {
                            c.halt(core);
                        }
                    }
                    return Status::Running;
                }
                s if s == stop => {
                    self.halt_children(core);
                    return s;
                }
                Status::Skipped => self.children[i].halt(core),
                _ => {}
            }
        }
        self.halt_children(core);
        if all_skipped {
            Status::Skipped
        } else {
            pass
        }
    }

    fn tick_parallel(&mut self, core: &mut Core, id: u32) -> Status {
        let n = self.children.len();
        let (success_port, failure_port) = match (port_int(core, id, 0), port_int(core, id, 1)) {
            (Ok(s), Ok(f)) => (s, f),
            (Err(e), _) | (_, Err(e)) => return fail(core, e),
        };
        let need_success = threshold(success_port, n);
        let need_failure = threshold(failure_port, n);
        if n < need_success {
            return fail(core, format!("success_count {success_port} needs more children than its {n}: it can never succeed"));
        }
        if n < need_failure {
            return fail(core, format!("failure_count {failure_port} needs more children than its {n}: it can never fail"));
        }
        let State::Parallel {
            done,
            successes,
            failures,
        } = &mut self.state
        else {
            unreachable!()
        };
        let mut skipped = 0;
        let mut result = None;
        // BehaviorTree.CPP checks the counts after every child; they only change when a
        // child finishes or skips (and a count of zero is met after the first child).
        let mut changed = true;
        for (child, finished) in self.children.iter_mut().zip(done.iter_mut()) {
            if !*finished {
                match child.tick(core) {
                    Status::Running => {}
                    Status::Skipped => {
                        skipped += 1;
                        changed = true;
                    }
                    Status::Success => {
                        *finished = true;
                        *successes += 1;
                        changed = true;
                    }
                    Status::Failure => {
                        *finished = true;
                        *failures += 1;
                        changed = true;
                    }
                }
            }
            if !changed {
                continue;
            }
            changed = false;
            if *successes >= need_success
                || (success_port < 0 && *successes + skipped >= need_success)
            {
                result = Some(Status::Success);
                break;
            }
            if n - *failures < need_success || *failures == need_failure {
                result = Some(Status::Failure);
                break;
            }
        }
        match result {
            Some(r) => {
                self.reset_state();
                self.halt_children(core);
                r
            }
            None if skipped == n => Status::Skipped,
            None => Status::Running,
        }
    }

    fn tick_parallel_all(&mut self, core: &mut Core, id: u32) -> Status {
        let n = self.children.len();
        let max_port = match port_int(core, id, 0) {
            Ok(m) => m,
            Err(e) => return fail(core, e),
        };
        let max_failures = threshold(max_port, n);
        if n < max_failures {
            return fail(
                core,
                format!(
                    "max_failures {max_port} needs more children than its {n}: it can never fail"
                ),
            );
        }
        let State::ParallelAll { done, failures } = &mut self.state else {
            unreachable!()
        };
        let mut skipped = 0;
        for (child, finished) in self.children.iter_mut().zip(done.iter_mut()) {
            if *finished {
                continue;
            }
            match child.tick(core) {
                Status::Success => *finished = true,
                Status::Failure => {
                    *finished = true;
                    *failures += 1;
                }
                Status::Running => {}
                Status::Skipped => skipped += 1,
            }
        }
        if skipped == n {
            return Status::Skipped;
        }
        let completed = done.iter().filter(|d| **d).count();
        if skipped + completed >= n {
            let r = if *failures >= max_failures {
                Status::Failure
            } else {
                Status::Success
            };
            self.reset_state();
            self.halt_children(core);
            return r;
        }
        Status::Running
    }

    fn tick_try_catch(&mut self, core: &mut Core, active: bool) -> Status {
        let n = self.children.len();
        let State::TryCatch {
            index,
            skipped,
            in_catch,
        } = &mut self.state
        else {
            unreachable!()
        };
        if !active {
            *skipped = 0;
            *in_catch = false;
        }
        let tries = n - 1;
        if !*in_catch {
            while *index < tries {
                match self.children[*index].tick(core) {
                    Status::Running => return Status::Running,
                    Status::Failure => {
                        *index = 0;
                        *in_catch = true;
                        for c in self.children.iter_mut() {
                            c.halt(core);
                        }
                        break;
                    }
                    Status::Success => *index += 1,
                    Status::Skipped => {
                        *index += 1;
                        *skipped += 1;
                    }
                }
            }
            let State::TryCatch {
                index,
                skipped,
                in_catch,
            } = &mut self.state
            else {
                unreachable!()
            };
            if !*in_catch {
                let all_skipped = *skipped == tries;
                *index = 0;
                *skipped = 0;
                self.halt_children(core);
                return if all_skipped {
                    Status::Skipped
                } else {
                    Status::Success
                };
            }
        }
        match self.children[n - 1].tick(core) {
            Status::Running => Status::Running,
            _ => {
                self.halt_children(core);
                self.reset_state();
                Status::Failure
            }
        }
    }

    /// `catch_on_halt`: a TryCatch halted while trying ticks its catch child once.
    fn halt_try_catch(&mut self, core: &mut Core, id: u32, in_catch: bool) {
        let catch = core.input(id, 0).and_then(|v| v.as_bool()).unwrap_or(false);
        if catch && !in_catch {
            let n = self.children.len();
            for c in self.children[..n - 1].iter_mut() {
                c.halt(core);
            }
            if self.children[n - 1].tick(core) == Status::Running {
                self.children[n - 1].halt(core);
            }
        }
    }

    fn tick_switch(&mut self, core: &mut Core, id: u32) -> Status {
        let State::Switch { cases, running } = &mut self.state else {
            unreachable!()
        };
        let cases = *cases;
        let mut pick = cases; // the default, last child
        if let Some(var) = core.input(id, 0) {
            for i in 0..cases {
                if let Some(case) = core.input(id, 1 + i) {
                    if switch_matches(&var, &case, &core.enums) {
                        pick = i;
                        break;
                    }
                }
            }
        }
        if let Some(r) = *running {
            if r != pick {
                self.children[r].halt(core);
            }
        }
        let s = self.children[pick].tick(core);
        let State::Switch { running, .. } = &mut self.state else {
            unreachable!()
        };
        match s {
            Status::Skipped => *running = None,
            Status::Running => *running = Some(pick),
            _ => {
                *running = None;
                self.halt_children(core);
            }
        }
        s
    }

    fn tick_retry(&mut self, core: &mut Core, id: u32) -> Status {
        let max = match port_int(core, id, 0) {
            Ok(m) => m,
            Err(e) => return fail(core, e),
        };
        let State::Retry { tries } = &mut self.state else {
            unreachable!()
        };
        let mut again = *tries < max || max == -1;
        while again {
            let was_running = self.children[0].is_running(core);
            match self.children[0].tick(core) {
                Status::Success => {
                    *tries = 0;
                    return Status::Success;
                }
                Status::Failure => {
                    *tries += 1;
                    again = *tries < max || max == -1;
                    if !was_running && again {
                        core.wake = true;
                        return Status::Running;
                    }
                }
                Status::Running => return Status::Running,
                Status::Skipped => return Status::Skipped,
            }
        }
        *tries = 0;
        Status::Failure
    }

    fn tick_repeat(&mut self, core: &mut Core, id: u32) -> Status {
        let max = match port_int(core, id, 0) {
            Ok(m) => m,
            Err(e) => return fail(core, e),
        };
        let State::Repeat { cycles } = &mut self.state else {
            unreachable!()
        };
        let mut again = *cycles < max || max == -1;
        while again {
            let was_running = self.children[0].is_running(core);
            match self.children[0].tick(core) {
                Status::Success => {
                    *cycles += 1;
                    again = *cycles < max || max == -1;
                    if !was_running && again {
                        core.wake = true;
                        return Status::Running;
                    }
                }
                Status::Failure => {
                    *cycles = 0;
                    return Status::Failure;
                }
                Status::Running => return Status::Running,
                Status::Skipped => return Status::Skipped,
            }
        }
        *cycles = 0;
        Status::Success
    }

    fn tick_entry_updated(&mut self, core: &mut Core, id: u32) -> Status {
        let State::EntryUpdated {
            if_not_updated,
            seen,
            child_running,
        } = &mut self.state
        else {
            unreachable!()
        };
        if !*child_running {
            match core.entry_sequence(id, 0) {
                Some(now) if now != *seen => *seen = now,
                _ => return *if_not_updated,
            }
        }
        let s = self.children[0].tick(core);
        let State::EntryUpdated { child_running, .. } = &mut self.state else {
            unreachable!()
        };
        *child_running = s == Status::Running;
        s
    }

    fn tick_loop(&mut self, core: &mut Core, id: u32) -> Status {
        let State::Loop {
            elem,
            queue,
            child_running,
        } = &mut self.state
        else {
            unreachable!()
        };
        let mut popped = false;
        if !*child_running {
            if queue.is_none() || core.is_entry(id, 0) {
                // A blackboard queue is re-read each iteration: someone may refill it.
                *queue = match core.input(id, 0) {
                    Some(v) => match loop_queue(&v, *elem) {
                        Ok(q) => Some(q),
                        Err(e) => return fail(core, format!("queue {e}")),
                    },
                    None => None,
                };
            }
            if let Some(v) = queue.as_mut().and_then(VecDeque::pop_front) {
                let rest = Value::List(Arc::new(queue.iter().flatten().cloned().collect()));
                // The queue port is inout: a blackboard queue shrinks as it is consumed.
                let wrote = core
                    .set_output(id, 0, rest)
                    .and_then(|_| core.set_output(id, 1, v));
                if let Err(e) = wrote {
                    return fail(core, e);
                }
                popped = true;
            }
        }
        if !popped && !*child_running {
            *queue = None;
            return match core.input(id, 2).as_ref().map(status_value) {
                Some(Ok(s)) => s,
                Some(Err(e)) => fail(core, e),
                None => Status::Success,
            };
        }
        let s = self.children[0].tick(core);
        let State::Loop {
            queue,
            child_running,
            ..
        } = &mut self.state
        else {
            unreachable!()
        };
        *child_running = s == Status::Running;
        if s == Status::Failure {
            *queue = None;
            return Status::Failure;
        }
        Status::Running
    }
}

/// A count port as BehaviorTree.CPP reads it: negative means "all but": -1 is every
/// child, -2 all but one.
fn threshold(v: i64, n: usize) -> usize {
    if v < 0 {
        (n as i64 + v + 1).max(0) as usize
    } else {
        v as usize
    }
}

/// The elements of a Loop's queue: a list, or a string `a;b;c` as BehaviorTree.CPP
/// parses one, each element of the loop's element type.
pub(crate) fn loop_queue(v: &Value, elem: ValueType) -> Result<VecDeque<Value>, String> {
    let items: Vec<Value> = match v {
        Value::List(l) => l.iter().cloned().collect(),
        Value::String(s) if elem != ValueType::Any => s
            .split(';')
            .filter(|p| !p.is_empty())
            .map(|p| Value::string(p.trim()))
            .collect(),
        other => return Err(format!("is {}, not a list", article(other.ty()))),
    };
    items
        .into_iter()
        .map(|x| loop_element(x, elem))
        .collect::<Result<VecDeque<_>, _>>()
}

fn loop_element(v: Value, elem: ValueType) -> Result<Value, String> {
    if elem == ValueType::Any {
        return Ok(v);
    }
    let parsed = match (&v, elem) {
        (Value::String(s), ValueType::Int) => s.parse::<i64>().ok().map(Value::Int),
        (Value::String(s), ValueType::Float) => s.parse::<f64>().ok().map(Value::Float),
        (Value::String(s), ValueType::Bool) => match &**s {
            "true" | "1" => Some(Value::Bool(true)),
            "false" | "0" => Some(Value::Bool(false)),
            _ => None,
        },
        _ => None,
    };
    if let Some(p) = parsed {
        return Ok(p);
    }
    v.coerce(elem)
        .map_err(|v| format!("has the element {v}, which is not {}", article(elem)))
}

fn article(t: ValueType) -> String {
    match t {
        ValueType::Int | ValueType::Any => format!("an {t}"),
        t => format!("a {t}"),
    }
}

/// A status port (`if_empty`, `else`): the text SUCCESS, FAILURE or SKIPPED.
pub(crate) fn status_value(v: &Value) -> Result<Status, String> {
    match v.as_str().and_then(Status::parse) {
        Some(Status::Running) | None => Err(format!(
            "a status port takes SUCCESS, FAILURE or SKIPPED, not {v}"
        )),
        Some(s) => Ok(s),
    }
}

/// Switch's comparison: BehaviorTree.CPP compares the texts, an enum name as its value,
/// and numbers as numbers.
fn switch_matches(var: &Value, case: &Value, enums: &crate::registry::Enums) -> bool {
    let num = |v: &Value| match v {
        Value::String(s) => enums
            .get(s)
            .map(|i| i as f64)
            .or_else(|| s.trim().parse::<f64>().ok()),
        other => other.as_f64(),
    };
    let text = |v: &Value| match v {
        Value::String(s) => s.to_string(),
        other => other.to_string(),
    };
    if text(var) == text(case) {
        return true;
    }
    matches!((num(var), num(case)), (Some(a), Some(b)) if a == b)
}

fn port_int(core: &Core, id: u32, port: usize) -> Result<i64, String> {
    let info = &core.nodes[id as usize].info;
    match core.input(id, port) {
        Some(Value::Int(i)) => Ok(i),
        Some(other) => Err(format!(
            "{} wants an int, found {}",
            info.port(port),
            other.ty()
        )),
        None => {
            let entry = match info.bindings.get(port) {
                Some(crate::blackboard::Binding::Slot(s)) => {
                    format!(" `{}`", core.env.bb.slot_name(*s))
                }
                _ => String::new(),
            };
            Err(format!(
                "{} reads the entry{entry}, which holds nothing yet",
                info.port(port)
            ))
        }
    }
}

fn fail(core: &mut Core, reason: String) -> Status {
    core.env.failure = Some(reason);
    Status::Failure
}
