//! The ports the three skewers (`VerticalSkewer`, `AngledSkewer`, `Skewer`) share, and
//! how they run a primitive ([`crate::primitives::PrimitiveRun`]) with them.

use tines_sdk::prelude::*;

use super::{force_limit_port, robot_port};
use crate::motion::roll_of;
use crate::primitives::{Insertion, Primitive, PrimitiveRun};

/// The ports the three skewers share.
#[derive(Clone, Copy)]
pub struct SkewerPorts {
    pub(super) robot: Input<String>,
    pose: Input<Pose>,
    plate_z: OptionalInput<f64>,
    clearance: Input<f64>,
    max_depth: Input<f64>,
    angular_speed: Input<f64>,
    timeout: Input<f64>,
    force_limit: Input<f64>,
    stopped_by: Output<String>,
}

impl SkewerPorts {
    pub(super) fn declare(d: &mut Declare) -> Self {
        SkewerPorts {
            robot: robot_port(d),
            pose: d
                .input::<Pose>("pose")
                .doc("skewering pose (ẑ item top, roll γ̂); x/y are where the fork is"),
            plate_z: d
                .input::<f64>("plate_z")
                .optional()
                .doc("plate surface height, m (default: pose z − max_depth)"),
            clearance: d
                .input::<f64>("clearance")
                .default(0.002)
                .doc("stop this far above the plate, m"),
            max_depth: d
                .input::<f64>("max_depth")
                .default(0.03)
                .doc("insertion depth below the item top when plate_z is not given, m"),
            angular_speed: d
                .input::<f64>("angular_speed")
                .default(1.0)
                .doc("rotation speed of an in-place tilt, rad/s"),
            timeout: d
                .input::<f64>("timeout")
                .default(10.0)
                .doc("fail if not finished within this, s"),
            force_limit: force_limit_port(d),
            stopped_by: d.output::<String>("stopped_by").doc(
                "`plate` (reached plate height) or `force` (the force limit stopped it early)",
            ),
        }
    }

    /// Where the primitive runs this tick.
    fn insertion(&self, ctx: &Ctx) -> Result<Insertion, NodeError> {
        let pose = ctx.get(self.pose)?;
        let floor = match ctx.get(self.plate_z)? {
            Some(z) => z + ctx.get(self.clearance)?,
            None => pose.translation.vector.z - ctx.get(self.max_depth)?,
        };
        Ok(Insertion {
            floor,
            item_roll: roll_of(&pose),
            tilt_speed: ctx.get(self.angular_speed)?,
            timeout: ctx.get(self.timeout)?,
        })
    }

    /// Runs the primitive `choose` gives; writes `stopped_by` when it is done.
    pub(super) fn run(
        &self,
        run: &mut PrimitiveRun,
        ctx: &mut Ctx,
        kind: &str,
        choose: impl FnOnce(&Ctx) -> Result<Primitive, NodeError>,
    ) -> Result<Status, NodeError> {
        let limit = ctx.get(self.force_limit)?;
        match run.tick(
            ctx.now(),
            kind,
            limit,
            || choose(ctx),
            || self.insertion(ctx),
        )? {
            Some(stopped_by) => {
                let _ = ctx.set(self.stopped_by, stopped_by.to_string());
                Ok(Status::Success)
            }
            None => Ok(Status::Running),
        }
    }
}
