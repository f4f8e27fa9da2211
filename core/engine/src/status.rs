//! Node statuses: `tines-value`'s, shared with the host and the plugin SDK.

pub use tines_value::Status;
