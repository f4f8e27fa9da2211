//! The node types, one file each (as BehaviorTree.CPP keeps one node per file), and the
//! ports several of them share. The algorithms they call live beside this folder:
//! [`crate::detection`], [`crate::vision`] and [`crate::perception`] (what the cameras
//! show), [`crate::motion`] (guarded moves), [`crate::contact`] (the probe's force
//! window), [`crate::primitives`] (the skewering primitives), [`crate::dataset`] and
//! [`crate::trials`] (the recorded data).

pub mod detect;
pub mod explore_primitive;
pub mod fixed_skewer;
pub mod item_crop;
pub mod move_to;
pub mod on_fork;
pub mod operator;
pub mod probe;
pub mod probe_ports;
pub mod record_sample;
pub mod record_trial;
pub mod recording_done;
pub mod scoop;
pub mod sensor;
pub mod servo;
pub mod skewer;
pub mod skewer_ports;
pub mod skewering_pose;
pub mod spanet_choose;

use tines_sdk::ports::{InputPort, PortType};
use tines_sdk::prelude::*;

use crate::motion::Guarded;
use crate::vision::Detection;

pub(crate) use crate::motion::DEG;

/// The `robot` port of every motion node.
pub(crate) fn robot_port(d: &mut Declare) -> Input<String> {
    d.input::<String>("robot")
        .default("robot")
        .doc("robot service")
}

/// The `force_limit` port of every motion node.
pub(crate) fn force_limit_port(d: &mut Declare) -> Input<f64> {
    d.input::<f64>("force_limit")
        .default(20.0)
        .doc("force guard passed to the robot, N (≤ 0: unguarded)")
}

/// The robot the `robot` port names, behind the force guard's bookkeeping.
pub(crate) fn robot(init: &Init, port: Input<String>) -> Result<Guarded, NodeError> {
    Ok(Guarded::new(init.service_from::<Robot>(port)?))
}

/// The detection `[u_min, v_min, u_max, v_max, score, cx, cy]` an `item` port holds.
pub(crate) fn item(ctx: &Ctx, port: Input<Vec<f64>>) -> Result<Detection, NodeError> {
    Ok(Detection::from_slice(&ctx.get(port)?)?)
}

/// A literal string port's value; `$VAR` is read from the environment, `${VAR:-default}`
/// too with a default for when it is unset (unset or empty without one: `None`).
pub(crate) fn expand_env(v: &str) -> Option<String> {
    let env = |var: &str| std::env::var(var).ok().filter(|s| !s.is_empty());
    if let Some((var, default)) = v
        .strip_prefix("${")
        .and_then(|r| r.strip_suffix('}'))
        .and_then(|r| r.split_once(":-"))
    {
        return env(var).or_else(|| Some(default.to_string()));
    }
    match v.strip_prefix('$') {
        Some(var) => env(var),
        None => Some(v.to_string()),
    }
}

/// A port read when the tree loads, so it must be a literal (or left at its default).
pub(crate) fn literal<T: PortType>(init: &Init, port: Input<T>) -> Result<T::View<'_>, NodeError> {
    init.literal(port)?.ok_or_else(|| {
        NodeError::new(format!(
            "port `{}` must be a literal (it is read when the tree loads)",
            port.name()
        ))
    })
}

/// A string port's literal with `$VAR` expanded ([`expand_env`]); `None` when it is not a
/// literal string, not given, or names an unset variable.
pub(crate) fn meta(init: &Init, port: impl InputPort<Value = String>) -> Option<String> {
    expand_env(init.literal(port).ok().flatten()?)
}
