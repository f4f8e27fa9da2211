//! The three results a node can return, as in BehaviorTree.CPP (without IDLE and SKIPPED:
//! idleness is tracked by the engine, and there is no skipped state, see the format reference).

use std::fmt;

/// Result of ticking a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Status {
    Success = 0,
    Failure = 1,
    Running = 2,
}

impl Status {
    pub fn is_done(self) -> bool {
        self != Status::Running
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Status::Success => "SUCCESS",
            Status::Failure => "FAILURE",
            Status::Running => "RUNNING",
        }
    }

    pub(crate) fn from_bonsai(s: bonsai_bt::Status) -> Self {
        match s {
            bonsai_bt::Status::Success => Status::Success,
            bonsai_bt::Status::Failure => Status::Failure,
            bonsai_bt::Status::Running => Status::Running,
        }
    }

    pub(crate) fn to_bonsai(self) -> bonsai_bt::Status {
        match self {
            Status::Success => bonsai_bt::Status::Success,
            Status::Failure => bonsai_bt::Status::Failure,
            Status::Running => bonsai_bt::Status::Running,
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
