//! Blackboard values and their types: the one value model of `tines-value`, which the host
//! and the plugin SDK use too (re-exported so `tines_engine::value::…` keeps working).

pub use tines_value::value::*;
