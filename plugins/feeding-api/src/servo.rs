//! The decision of one visual-servoing iteration, shared by every servo node (the
//! classical one in `skills`, ServoNet in `learned`): they differ in how they measure the
//! offset between the tines and the food, not in what they do with it. So they share
//! one port set, [`ServoPorts`], declared here once.

use tines_sdk::{Ctx, Declare, Input, NodeError, OptionalInput, Output, Pose};

/// The ports every servo node has, declared once: a servo node's `declare` calls
/// [`ServoPorts::declare`] and adds its own (ServoNet: the model and its crop).
#[derive(Clone, Copy, Debug)]
pub struct ServoPorts {
    pub robot: Input<String>,
    pub camera: Input<String>,
    pub pose: Input<Pose>,
    pub plate_z: OptionalInput<f64>,
    pub max_iterations: Input<i64>,
    pub tolerance_px: Input<f64>,
    pub max_step: Input<f64>,
    pub search_radius: Input<f64>,
    pub speed: Input<f64>,
    pub fork_near: Input<f64>,
    pub strict: Input<bool>,
    pub force_limit: Input<f64>,
    pub corrected: Output<Pose>,
    pub error_px: Output<f64>,
}

impl ServoPorts {
    pub fn declare(d: &mut Declare) -> Self {
        ServoPorts {
            robot: d
                .input::<String>("robot")
                .default("robot")
                .doc("robot service"),
            camera: d
                .input::<String>("camera")
                .default("wrist_camera")
                .doc("wrist RGB-D camera service"),
            pose: d.input::<Pose>("pose").doc("the item's skewering pose"),
            plate_z: d
                .input::<f64>("plate_z")
                .optional()
                .doc("plate surface height, m (default: the lowest point near the item)"),
            max_iterations: d
                .input::<i64>("max_iterations")
                .default(5)
                .doc("corrections at most"),
            tolerance_px: d.input::<f64>("tolerance_px").default(3.0).doc(
                "done when the tine midpoint is this close to the food in the wrist image, px",
            ),
            max_step: d
                .input::<f64>("max_step")
                .default(0.01)
                .doc("largest correction per iteration, m"),
            search_radius: d
                .input::<f64>("search_radius")
                .default(0.02)
                .doc("the item is looked for this far around the pose, m"),
            speed: d
                .input::<f64>("speed")
                .default(0.05)
                .doc("correction speed, m/s"),
            fork_near: d
                .input::<f64>("fork_near")
                .default(0.15)
                .doc("tine pixels are nearer to the wrist camera than this, m"),
            strict: d
                .input::<bool>("strict")
                .default(false)
                .doc("fail when not converged after max_iterations (else succeed with a warning)"),
            force_limit: d
                .input::<f64>("force_limit")
                .default(20.0)
                .doc("force guard passed to the robot, N (≤ 0: unguarded)"),
            corrected: d
                .output::<Pose>("corrected")
                .doc("the pose shifted by the corrections made"),
            error_px: d
                .output::<f64>("error_px")
                .doc("the last measured error, px"),
        }
    }

    /// The loop's limits as the ports give them this tick.
    pub fn limits(&self, ctx: &Ctx) -> Result<ServoLimits, NodeError> {
        Ok(ServoLimits {
            tolerance_px: ctx.get(self.tolerance_px)?,
            max_iterations: ctx.get(self.max_iterations)?,
            strict: ctx.get(self.strict)?,
            max_step: ctx.get(self.max_step)?,
        })
    }
}

/// Limits of a servo loop, from the node's ports.
#[derive(Clone, Copy, Debug)]
pub struct ServoLimits {
    /// Done when the measured error is at most this, px.
    pub tolerance_px: f64,
    /// Corrections before giving up.
    pub max_iterations: i64,
    /// Fail (rather than carry on with a warning) when not converged.
    pub strict: bool,
    /// Largest correction per iteration, m.
    pub max_step: f64,
}

/// What to do after a measurement.
#[derive(Clone, Debug, PartialEq)]
pub enum ServoStep {
    /// Within tolerance (or out of iterations, not strict): the servo succeeds.
    Done,
    /// Out of iterations and strict: the servo fails with this reason.
    Failed(String),
    /// Move the fork by (dx, dy) m, at most `max_step` long.
    Move(f64, f64),
}

/// Decides from the error `err_px` and the offset (dx, dy) m that would bring the tines
/// over the food; `iteration` counts corrections and restarts at 0 when the loop ends.
pub fn decide(iteration: &mut i64, err_px: f64, dx: f64, dy: f64, lim: &ServoLimits) -> ServoStep {
    if err_px <= lim.tolerance_px {
        *iteration = 0;
        return ServoStep::Done;
    }
    if *iteration >= lim.max_iterations {
        *iteration = 0;
        if lim.strict {
            return ServoStep::Failed(format!(
                "servo did not converge: {err_px:.1} px after {} corrections",
                lim.max_iterations
            ));
        }
        tracing::warn!(error_px = err_px, "servo stopped at max_iterations");
        return ServoStep::Done;
    }
    *iteration += 1;
    let s = (lim.max_step / dx.hypot(dy).max(1e-12)).min(1.0);
    ServoStep::Move(dx * s, dy * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: ServoLimits = ServoLimits {
        tolerance_px: 3.0,
        max_iterations: 2,
        strict: true,
        max_step: 0.01,
    };

    #[test]
    fn converges_steps_and_gives_up() {
        let mut it = 0;
        assert_eq!(decide(&mut it, 2.0, 0.1, 0.0, &LIM), ServoStep::Done);
        let ServoStep::Move(x, y) = decide(&mut it, 9.0, 0.03, 0.04, &LIM) else {
            panic!("a step")
        };
        assert!(
            (x - 0.006).abs() < 1e-12 && (y - 0.008).abs() < 1e-12,
            "clamped to max_step along the offset: {x} {y}"
        );
        assert_eq!(
            decide(&mut it, 9.0, 0.001, 0.0, &LIM),
            ServoStep::Move(0.001, 0.0),
            "a short offset is taken whole"
        );
        assert!(
            matches!(decide(&mut it, 9.0, 0.001, 0.0, &LIM), ServoStep::Failed(m) if m.contains("after 2 corrections"))
        );
        assert_eq!(it, 0, "the loop restarts");
        let lax = ServoLimits {
            strict: false,
            ..LIM
        };
        it = 2;
        assert_eq!(decide(&mut it, 9.0, 0.001, 0.0, &lax), ServoStep::Done);
    }
}
