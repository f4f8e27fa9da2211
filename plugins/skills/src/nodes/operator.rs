//! `RemoveFromFork` and `RemoveItem`: the Operator of the paper's protocol takes the bite
//! off the fork, or a failed item off the plate.

use tines_feeding::Operator;
use tines_sdk::prelude::*;

fn operator_port(d: &mut Declare) -> Input<String> {
    d.input::<String>("operator")
        .default("operator")
        .doc("operator service")
}

pub struct RemoveFromFork(Operator);

pub fn remove_from_fork_decl() -> NodeDecl {
    NodeDecl::of::<RemoveFromFork>(
        "RemoveFromFork",
        Kind::Action,
        "The Operator takes the acquired bite off the fork.",
    )
}

impl Node for RemoveFromFork {
    type Ports = Input<String>;

    fn declare(d: &mut Declare) -> Input<String> {
        operator_port(d)
    }

    fn create(init: &Init, operator: Input<String>) -> Result<Self, NodeError> {
        Ok(RemoveFromFork(init.service_from::<Operator>(operator)?))
    }

    fn tick(&mut self, _ctx: &mut Ctx) -> Result<Status, NodeError> {
        self.0
            .remove_from_fork()
            .context("operator could not remove the bite")?;
        Ok(Status::Success)
    }
}

#[derive(Clone, Copy)]
pub struct RemoveItemPorts {
    operator: Input<String>,
    pose: OptionalInput<Pose>,
    point: OptionalInput<Vec<f64>>,
}

pub struct RemoveItem {
    p: RemoveItemPorts,
    op: Operator,
}

pub fn remove_item_decl() -> NodeDecl {
    NodeDecl::of::<RemoveItem>("RemoveItem", Kind::Action, "The Operator removes the item at `pose` (or `point`) from the plate, after 3 failed attempts.")
}

impl Node for RemoveItem {
    type Ports = RemoveItemPorts;

    fn declare(d: &mut Declare) -> RemoveItemPorts {
        RemoveItemPorts {
            operator: operator_port(d),
            pose: d
                .input::<Pose>("pose")
                .optional()
                .doc("the item's skewering pose"),
            point: d
                .input::<Vec<f64>>("point")
                .optional()
                .doc("or the point [x, y, z], m"),
        }
    }

    fn create(init: &Init, p: RemoveItemPorts) -> Result<Self, NodeError> {
        Ok(RemoveItem {
            op: init.service_from::<Operator>(p.operator)?,
            p,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let point = match (ctx.get(self.p.pose)?, ctx.get(self.p.point)?) {
            (Some(p), _) => {
                let t = p.translation.vector;
                [t.x, t.y, t.z]
            }
            (None, Some(v)) if v.len() == 3 => [v[0], v[1], v[2]],
            _ => fail!("no pose or point [x, y, z] given"),
        };
        tracing::info!(x = point[0], y = point[1], "operator removes the item");
        self.op
            .remove_item_at(point)
            .context("operator could not remove the item")?;
        Ok(Status::Success)
    }
}
