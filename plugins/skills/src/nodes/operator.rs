//! `RemoveFromFork` and `RemoveItem`: the Operator of the paper's protocol takes the bite
//! off the fork, or a failed item off the plate.

use tines_feeding::Operator;
use tines_sdk::prelude::*;

use super::{numbers, service_name, status};

pub struct RemoveFromFork {
    op: Operator,
}

pub fn remove_from_fork_decl() -> NodeDecl {
    NodeDecl::new::<RemoveFromFork>(
        "RemoveFromFork",
        Kind::Action,
        "The Operator takes the acquired bite off the fork.",
    )
    .port(PortDecl::input("operator", Type::String, "operator service").default_str("operator"))
}

impl NodeImpl for RemoveFromFork {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(RemoveFromFork {
            op: init.service::<Operator>(&service_name(init, 0, "operator"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        match self.op.remove_from_fork() {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(format!("operator could not remove the bite: {e}")),
        }
    }
}

pub struct RemoveItem {
    op: Operator,
}

pub fn remove_item_decl() -> NodeDecl {
    NodeDecl::new::<RemoveItem>("RemoveItem", Kind::Action, "The Operator removes the item at `pose` (or `point`) from the plate, after 3 failed attempts.")
        .port(PortDecl::input("operator", Type::String, "operator service").default_str("operator"))
        .port(PortDecl::input("pose", Type::Pose, "the item's skewering pose").optional())
        .port(PortDecl::input("point", Type::List, "or the point [x, y, z], m").optional())
}

impl NodeImpl for RemoveItem {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(RemoveItem {
            op: init.service::<Operator>(&service_name(init, 0, "operator"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = (|| {
            let point = match (ctx.pose(1), numbers(ctx, 2)) {
                (Some(p), _) => {
                    let t = p.translation.vector;
                    [t.x, t.y, t.z]
                }
                (None, Some(v)) if v.len() == 3 => [v[0], v[1], v[2]],
                _ => return Err("no pose or point [x, y, z] given".to_string()),
            };
            tracing::info!(x = point[0], y = point[1], "operator removes the item");
            self.op
                .remove_item_at(point)
                .map_err(|e| format!("operator could not remove the item: {e}"))?;
            Ok(Status::Success)
        })();
        status(ctx, r)
    }
}
