//! `VerticalSkewer` and `AngledSkewer`: HapticVisualNet's two fixed primitives (see the
//! crate docs); the motion itself is [`crate::primitives::PrimitiveRun`].

use tines_sdk::prelude::*;

use super::skewer_ports::SkewerPorts;
use super::{robot, DEG};
use crate::primitives::{Primitive, PrimitiveRun};

/// The ports of a fixed primitive (vertical or angled): its speed and final pitch.
#[derive(Clone, Copy)]
pub struct FixedPorts {
    common: SkewerPorts,
    speed: Input<f64>,
    pitch: Input<f64>,
}

impl FixedPorts {
    fn declare(d: &mut Declare, speed: f64, pitch: f64) -> Self {
        FixedPorts {
            common: SkewerPorts::declare(d),
            speed: d
                .input::<f64>("speed")
                .default(speed)
                .doc("insertion speed, m/s"),
            pitch: d
                .input::<f64>("pitch")
                .default(pitch)
                .doc("pitch at the end of insertion, degrees"),
        }
    }

    fn tick(&self, run: &mut PrimitiveRun, ctx: &mut Ctx, kind: &str) -> Result<Status, NodeError> {
        self.common.run(run, ctx, kind, |ctx| {
            Ok(Primitive {
                start_pitch: 0.0,
                end_pitch: ctx.get(self.pitch)? * DEG,
                speed: ctx.get(self.speed)?,
                roll_offset: 0.0,
            })
        })
    }
}

/// A fixed primitive: vertical (`ANGLED` false) or angled.
pub struct FixedSkewer<const ANGLED: bool>(FixedPorts, PrimitiveRun);
pub type VerticalSkewer = FixedSkewer<false>;
pub type AngledSkewer = FixedSkewer<true>;

pub fn vertical_decl() -> NodeDecl {
    NodeDecl::of::<VerticalSkewer>(
        "VerticalSkewer",
        Kind::Action,
        "Vertical skewer: Δβ = 0°, down at 0.17 m/s to the plate or the force limit.",
    )
}

pub fn angled_decl() -> NodeDecl {
    NodeDecl::of::<AngledSkewer>("AngledSkewer", Kind::Action, "Angled skewer: the fork tilts gradually to 65° while inserting at 0.08 m/s, to the plate or the force limit.")
}

impl<const ANGLED: bool> Node for FixedSkewer<ANGLED> {
    type Ports = FixedPorts;

    fn declare(d: &mut Declare) -> FixedPorts {
        // The paper's speeds (m/s) and final pitches (degrees).
        let (speed, pitch) = if ANGLED { (0.08, 65.0) } else { (0.17, 0.0) };
        FixedPorts::declare(d, speed, pitch)
    }

    fn create(init: &Init, p: FixedPorts) -> Result<Self, NodeError> {
        Ok(FixedSkewer(
            p,
            PrimitiveRun::new(robot(init, p.common.robot)?),
        ))
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let kind = if ANGLED { "Angled" } else { "Vertical" };
        self.0.tick(&mut self.1, ctx, kind)
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.1.stop();
        Ok(())
    }
}
