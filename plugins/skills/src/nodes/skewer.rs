//! `Skewer`: the skewering primitive named by a port (HapticVisualNet's or SPANet's, see
//! the crate docs); the motion itself is [`crate::primitives::PrimitiveRun`].

use tines_sdk::prelude::*;

use super::skewer_ports::SkewerPorts;
use super::{robot, DEG};
use crate::primitives::{primitive, PrimitiveRun};

/// `Skewer`'s ports: the primitive by name, and the speeds and angles names stand for.
#[derive(Clone, Copy)]
pub struct NamedPorts {
    common: SkewerPorts,
    primitive: Input<String>,
    vertical_speed: Input<f64>,
    angled_speed: Input<f64>,
    angled_pitch: Input<f64>,
    tilt: Input<f64>,
}

pub struct Skewer(NamedPorts, PrimitiveRun);

pub fn decl() -> NodeDecl {
    NodeDecl::of::<Skewer>("Skewer", Kind::Action, "Runs the primitive named by `primitive`: vertical | angled (HapticVisualNet) or SPANet's vertical_0/90, tilted_vertical_0/90, tilted_angled_0/90 (roll relative to the item's major axis).")
}

impl Node for Skewer {
    type Ports = NamedPorts;

    fn declare(d: &mut Declare) -> NamedPorts {
        NamedPorts {
            common: SkewerPorts::declare(d),
            primitive: d
                .input::<String>("primitive")
                .default("vertical")
                .doc("which primitive"),
            vertical_speed: d
                .input::<f64>("vertical_speed")
                .default(0.17)
                .doc("speed of vertical primitives, m/s"),
            angled_speed: d
                .input::<f64>("angled_speed")
                .default(0.08)
                .doc("speed of angled primitives, m/s"),
            angled_pitch: d
                .input::<f64>("angled_pitch")
                .default(65.0)
                .doc("final pitch of angled primitives, degrees"),
            tilt: d
                .input::<f64>("tilt")
                .default(25.0)
                .doc("pitch held by SPANet's tilted primitives before insertion, degrees"),
        }
    }

    fn create(init: &Init, p: NamedPorts) -> Result<Self, NodeError> {
        let run = PrimitiveRun::new(robot(init, p.common.robot)?);
        // A literal name is checked when the tree loads.
        if let Some(name) = init.literal(p.primitive)? {
            primitive(name, 0.17, 0.08, 1.0, 0.4)?;
        }
        Ok(Skewer(p, run))
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.0;
        p.common.run(&mut self.1, ctx, "Dispatch", |ctx| {
            Ok(primitive(
                ctx.get(p.primitive)?,
                ctx.get(p.vertical_speed)?,
                ctx.get(p.angled_speed)?,
                ctx.get(p.angled_pitch)? * DEG,
                ctx.get(p.tilt)? * DEG,
            )?)
        })
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.1.stop();
        Ok(())
    }
}
