//! The node types, one file each (as BehaviorTree.CPP keeps one node per file), and the
//! ports several of them share. The algorithms they call live beside this folder:
//! [`crate::detection`] and [`crate::vision`] (perception), [`crate::motion`] (guarded
//! moves), [`crate::contact`] (the probe's force window), [`crate::primitives`] (the
//! skewering primitives), [`crate::dataset`] and [`crate::trials`] (the recorded data).

pub mod detect;
pub mod explore_primitive;
pub mod item_crop;
pub mod move_to;
pub mod on_fork;
pub mod operator;
pub mod probe;
pub mod record_sample;
pub mod record_trial;
pub mod recording_done;
pub mod scoop;
pub mod sensor;
pub mod servo;
pub mod skewer;
pub mod skewering_pose;
pub mod spanet_choose;

use tines_sdk::prelude::*;
use tines_sdk::value::ValueRef;

use crate::motion::Guarded;
use crate::vision::Detection;

pub(crate) use crate::motion::DEG;

/// The service-name port `i`, or `default`.
pub fn service_name(init: &Init, i: u32, default: &str) -> String {
    init.literal_str(i).unwrap_or_else(|| default.to_string())
}

/// The robot of service-name port `i`, behind the force guard's bookkeeping.
pub(crate) fn robot(init: &Init, i: u32) -> Result<Guarded, String> {
    Ok(Guarded::new(
        init.service::<Robot>(&service_name(init, i, "robot"))?,
    ))
}

/// The `force_limit` port every motion node declares.
pub(crate) fn force_port(d: NodeDecl) -> NodeDecl {
    d.port(
        PortDecl::input(
            "force_limit",
            Type::Float,
            "force guard passed to the robot, N (≤ 0: unguarded)",
        )
        .default(20.0),
    )
}

/// A list of numbers from port `i`.
pub fn numbers(ctx: &Ctx, i: u32) -> Option<Vec<f64>> {
    let v = ctx.input(i)?;
    match v {
        ValueRef::List(_) => Some(v.list_items().iter().filter_map(|x| x.as_f64()).collect()),
        _ => None,
    }
}

/// The detection `[u_min, v_min, u_max, v_max, score, cx, cy]` on port `i`.
pub(crate) fn item(ctx: &Ctx, i: u32) -> Result<Detection, String> {
    Detection::from_slice(&numbers(ctx, i).ok_or("no item given")?)
}

/// A literal string port; `$VAR` is read from the environment, `${VAR:-default}` too with
/// a default for when it is unset.
pub(crate) fn meta(init: &Init, i: u32) -> Option<String> {
    let v = init.literal_str(i)?;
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
        None => Some(v),
    }
}

/// A fallible tick's result as the SDK's tick returns it: an error fails the node with
/// its message.
pub(crate) fn status(ctx: &mut Ctx, r: Result<Status, String>) -> Status {
    r.unwrap_or_else(|e| ctx.fail(e))
}
