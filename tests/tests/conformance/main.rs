//! The conformance suite: BehaviorTree.CPP 4.10's behaviour cases (from its gtests:
//! reactive, sequence, fallback, parallel, decorators, subtree, blackboard, skipping,
//! switch, loop, entry updates, try-catch, wake-ups) written as tines trees, in our own
//! words, plus every example of the issue that asked for them. Expected results come
//! from BehaviorTree.CPP's sources and tests, not from what tines happened to do.

mod harness;

mod blackboard;
mod controls;
mod decorators;
mod issue;
mod parallel;
mod reactive;
mod sequence;
mod skipping;
mod subtree;
mod wakeup;
