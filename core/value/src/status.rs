//! The results a node can return, as in BehaviorTree.CPP 4 (without IDLE: idleness is
//! tracked by the engine).
//!
//! SKIPPED means "this node did not run": a precondition said so, or a decorator such as
//! SkipUnlessUpdated decided. Parents step over a skipped child, and a control node all
//! of whose children were skipped is skipped itself. A skipped node stays idle.

use std::fmt;

/// Result of ticking a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Status {
    Success = 0,
    Failure = 1,
    Running = 2,
    Skipped = 3,
}

impl Status {
    /// SUCCESS, FAILURE or SKIPPED: the node is not RUNNING after this tick.
    pub fn is_done(self) -> bool {
        self != Status::Running
    }

    /// SUCCESS or FAILURE: the node ran and finished (BehaviorTree.CPP's
    /// `isStatusCompleted`); SKIPPED is not completed.
    pub fn is_completed(self) -> bool {
        matches!(self, Status::Success | Status::Failure)
    }

    /// Reads `SUCCESS`, `FAILURE`, `RUNNING` or `SKIPPED` (as status ports are written).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "SUCCESS" => Status::Success,
            "FAILURE" => Status::Failure,
            "RUNNING" => Status::Running,
            "SKIPPED" => Status::Skipped,
            _ => return None,
        })
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Status::Success => "SUCCESS",
            Status::Failure => "FAILURE",
            Status::Running => "RUNNING",
            Status::Skipped => "SKIPPED",
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
