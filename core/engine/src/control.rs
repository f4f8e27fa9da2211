//! Engine control nodes: the BehaviorTree.CPP nodes bonsai-bt cannot express.
//!
//! bonsai-bt has no halt, no retry, no counted parallel, and its reactive composites
//! and Timeout drop a RUNNING child without telling it. Each node here owns its
//! children and halts what it abandons in the same tick, deepest first.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Duration;

use crate::registry::ControlKind;
use crate::status::Status;
use crate::tree::{Child, Core};
use crate::value::Value;

pub(crate) struct Control {
    state: State,
    children: Vec<Child>,
}

enum State {
    SequenceWithMemory {
        index: usize,
    },
    Reactive {
        fallback: bool,
    },
    Parallel {
        done: Vec<bool>,
        successes: usize,
        failures: usize,
    },
    WhileDoElse,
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
        waited: bool,
    },
    RunOnce {
        result: Option<Status>,
    },
    Loop {
        queue: Option<VecDeque<Value>>,
        child_running: bool,
    },
}

impl Control {
    /// `None` for kinds that compile onto bonsai directly.
    pub(crate) fn new(kind: ControlKind, children: Vec<Child>) -> Option<Self> {
        let n = children.len();
        let state = match kind {
            ControlKind::SequenceWithMemory => State::SequenceWithMemory { index: 0 },
            ControlKind::ReactiveSequence => State::Reactive { fallback: false },
            ControlKind::ReactiveFallback => State::Reactive { fallback: true },
            ControlKind::Parallel => State::Parallel {
                done: vec![false; n],
                successes: 0,
                failures: 0,
            },
            ControlKind::WhileDoElse => State::WhileDoElse,
            ControlKind::RetryUntilSuccessful => State::Retry { tries: 0 },
            ControlKind::Repeat => State::Repeat { cycles: 0 },
            ControlKind::KeepRunningUntilFailure => State::KeepRunningUntilFailure,
            ControlKind::Timeout => State::Timeout { started: None },
            ControlKind::Delay => State::Delay {
                started: None,
                waited: false,
            },
            ControlKind::RunOnce => State::RunOnce { result: None },
            ControlKind::Loop => State::Loop {
                queue: None,
                child_running: false,
            },
            ControlKind::Sequence
            | ControlKind::Fallback
            | ControlKind::IfThenElse
            | ControlKind::Inverter
            | ControlKind::ForceSuccess
            | ControlKind::ForceFailure
            | ControlKind::SubTree => return None,
        };
        Some(Control { state, children })
    }

    fn halt_children_from(&mut self, core: &mut Core, from: usize) {
        for c in self.children[from..].iter_mut().rev() {
            c.halt(core);
        }
    }

    fn halt_all_but(&mut self, core: &mut Core, keep: usize) {
        for (i, c) in self.children.iter_mut().enumerate().rev() {
            if i != keep {
                c.halt(core);
            }
        }
    }

    /// Called when the tree stops caring about this node: halt RUNNING children,
    /// deepest first, then forget progress (except SequenceWithMemory's index, which
    /// BehaviorTree.CPP v4 also keeps across a halt).
    pub(crate) fn halt(&mut self, core: &mut Core) {
        self.halt_children_from(core, 0);
        self.reset_state();
    }

    fn reset_state(&mut self) {
        match &mut self.state {
            State::SequenceWithMemory { .. }
            | State::Reactive { .. }
            | State::WhileDoElse
            | State::KeepRunningUntilFailure => {}
            State::Parallel {
                done,
                successes,
                failures,
            } => {
                done.iter_mut().for_each(|d| *d = false);
                *successes = 0;
                *failures = 0;
            }
            State::Retry { tries } => *tries = 0,
            State::Repeat { cycles } => *cycles = 0,
            State::Timeout { started } => *started = None,
            State::Delay { started, waited } => {
                *started = None;
                *waited = false;
            }
            State::RunOnce { .. } => {}
            State::Loop {
                queue,
                child_running,
            } => {
                *queue = None;
                *child_running = false;
            }
        }
    }

    pub(crate) fn tick(&mut self, core: &mut Core, id: u32) -> Status {
        match &mut self.state {
            State::SequenceWithMemory { index } => {
                while *index < self.children.len() {
                    match self.children[*index].tick(core) {
                        Status::Running => return Status::Running,
                        // The index stays: the next tick resumes at the failed child.
                        Status::Failure => return Status::Failure,
                        Status::Success => *index += 1,
                    }
                }
                *index = 0;
                Status::Success
            }
            State::Reactive { fallback } => {
                let (short, pass) = if *fallback {
                    (Status::Success, Status::Failure)
                } else {
                    (Status::Failure, Status::Success)
                };
                for i in 0..self.children.len() {
                    match self.children[i].tick(core) {
                        Status::Running => {
                            self.halt_all_but(core, i);
                            return Status::Running;
                        }
                        s if s == short => {
                            self.halt_children_from(core, 0);
                            return s;
                        }
                        _ => {}
                    }
                }
                self.halt_children_from(core, 0);
                pass
            }
            State::Parallel { .. } => self.tick_parallel(core, id),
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
                };
                if s != Status::Running {
                    self.halt_children_from(core, 0);
                }
                s
            }
            State::Retry { tries } => {
                let max = match port_int(core, id, 0) {
                    Ok(m) => m,
                    Err(e) => return fail(core, e),
                };
                loop {
                    match self.children[0].tick(core) {
                        Status::Running => return Status::Running,
                        Status::Success => {
                            *tries = 0;
                            return Status::Success;
                        }
                        Status::Failure => {
                            *tries += 1;
                            if max >= 0 && *tries >= max {
                                *tries = 0;
                                return Status::Failure;
                            }
                            // With no limit, one attempt per tick: looping here could spin forever.
                            if max < 0 {
                                return Status::Running;
                            }
                        }
                    }
                }
            }
            State::Repeat { cycles } => {
                let max = match port_int(core, id, 0) {
                    Ok(m) => m,
                    Err(e) => return fail(core, e),
                };
                if max == 0 {
                    return Status::Success;
                }
                loop {
                    match self.children[0].tick(core) {
                        Status::Running => return Status::Running,
                        Status::Failure => {
                            *cycles = 0;
                            return Status::Failure;
                        }
                        Status::Success => {
                            *cycles += 1;
                            if max >= 0 && *cycles >= max {
                                *cycles = 0;
                                return Status::Success;
                            }
                            if max < 0 {
                                return Status::Running;
                            }
                        }
                    }
                }
            }
            State::KeepRunningUntilFailure => match self.children[0].tick(core) {
                Status::Failure => Status::Failure,
                _ => Status::Running,
            },
            State::Timeout { started } => {
                let limit = match port_int(core, id, 0) {
                    Ok(m) => Duration::from_millis(m.max(0) as u64),
                    Err(e) => return fail(core, e),
                };
                let t0 = *started.get_or_insert(core.env.now);
                if core.env.now.saturating_sub(t0) >= limit {
                    self.children[0].halt(core);
                    self.reset_state();
                    return fail(core, format!("timed out after {} ms", limit.as_millis()));
                }
                let s = self.children[0].tick(core);
                if s != Status::Running {
                    self.reset_state();
                }
                s
            }
            State::Delay { started, waited } => {
                if !*waited {
                    let delay = match port_int(core, id, 0) {
                        Ok(m) => Duration::from_millis(m.max(0) as u64),
                        Err(e) => return fail(core, e),
                    };
                    let t0 = *started.get_or_insert(core.env.now);
                    if core.env.now.saturating_sub(t0) < delay {
                        return Status::Running;
                    }
                    *waited = true;
                }
                let s = self.children[0].tick(core);
                if s != Status::Running {
                    self.reset_state();
                }
                s
            }
            State::RunOnce { result } => {
                if let Some(r) = *result {
                    let skip = core.input(id, 0).and_then(|v| v.as_bool()).unwrap_or(true);
                    return if skip { Status::Success } else { r };
                }
                let s = self.children[0].tick(core);
                if s != Status::Running {
                    *result = Some(s);
                }
                s
            }
            State::Loop { .. } => self.tick_loop(core, id),
        }
    }

    fn tick_parallel(&mut self, core: &mut Core, id: u32) -> Status {
        let n = self.children.len() as i64;
        let threshold = |v: i64| if v < 0 { (n + v + 1).max(0) } else { v } as usize;
        let (need_success, need_failure) = match (port_int(core, id, 0), port_int(core, id, 1)) {
            (Ok(s), Ok(f)) => (threshold(s), threshold(f)),
            (Err(e), _) | (_, Err(e)) => return fail(core, e),
        };
        let State::Parallel {
            done,
            successes,
            failures,
        } = &mut self.state
        else {
            unreachable!()
        };
        let mut done = std::mem::take(done);
        let (mut ok, mut bad) = (*successes, *failures);
        let mut result = None;
        for (child, finished) in self.children.iter_mut().zip(done.iter_mut()) {
            if *finished {
                continue;
            }
            match child.tick(core) {
                Status::Running => continue,
                Status::Success => ok += 1,
                Status::Failure => bad += 1,
            }
            *finished = true;
            if ok >= need_success {
                result = Some(Status::Success);
            } else if bad >= need_failure || (n as usize) - bad < need_success {
                result = Some(Status::Failure);
            }
            if result.is_some() {
                break;
            }
        }
        self.state = State::Parallel {
            done,
            successes: ok,
            failures: bad,
        };
        match result {
            Some(r) => {
                self.halt(core);
                r
            }
            None => Status::Running,
        }
    }

    fn tick_loop(&mut self, core: &mut Core, id: u32) -> Status {
        let State::Loop {
            queue,
            child_running,
        } = &mut self.state
        else {
            unreachable!()
        };
        if !*child_running {
            let q = queue.get_or_insert_with(|| match core.input(id, 0) {
                Some(Value::List(l)) => l.iter().cloned().collect(),
                _ => VecDeque::new(),
            });
            match q.pop_front() {
                Some(v) => {
                    let rest = Value::List(Arc::new(q.iter().cloned().collect()));
                    // The queue port is inout: a blackboard queue shrinks as it is consumed.
                    let wrote = core
                        .set_output(id, 0, rest)
                        .and_then(|_| core.set_output(id, 1, v));
                    if let Err(e) = wrote {
                        return fail(core, e);
                    }
                }
                None => {
                    *queue = None;
                    return match core.input(id, 2).as_ref().and_then(Value::as_str) {
                        Some("FAILURE") => Status::Failure,
                        _ => Status::Success,
                    };
                }
            }
        }
        let s = self.children[0].tick(core);
        let State::Loop {
            queue,
            child_running,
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
