//! `TareSensor` and `SensorHealthy`: the force/torque sensor's zero and health.

use tines_sdk::prelude::*;

use super::{service_name, status};

/// Tares (zeroes) the F/T sensor; a stale or faulted sensor is refused, since taring it
/// would zero an old reading.
pub struct TareSensor {
    ft: ForceTorque,
}

pub fn tare_sensor_decl() -> NodeDecl {
    NodeDecl::new::<TareSensor>(
        "TareSensor",
        Kind::Action,
        "Tares (zeroes) the force/torque sensor; fails when it is not healthy (stale, faulted).",
    )
    .port(PortDecl::input("sensor", Type::String, "force/torque service").default_str("ft"))
}

impl NodeImpl for TareSensor {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(TareSensor {
            ft: init.service::<ForceTorque>(&service_name(init, 0, "ft"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = (|| {
            let (h, detail) = self.ft.health();
            if h != FtHealth::Healthy {
                return Err(format!(
                    "cannot tare: F/T sensor unhealthy ({h:?}): {detail}"
                ));
            }
            self.ft.tare().map_err(|e| format!("tare failed: {e}"))?;
            Ok(Status::Success)
        })();
        status(ctx, r)
    }
}

/// A run whose F/T sensor died must not end SUCCESS: trees check this after a loop that
/// swallows its children's failures (the plate-clearing loop), so the reason reaches the end.
pub struct SensorHealthy {
    ft: ForceTorque,
}

pub fn sensor_healthy_decl() -> NodeDecl {
    NodeDecl::new::<SensorHealthy>("SensorHealthy", Kind::Condition, "SUCCESS while the force/torque sensor is healthy; FAILURE naming why (stale, faulted, not started).")
        .port(PortDecl::input("sensor", Type::String, "force/torque service").default_str("ft"))
}

impl NodeImpl for SensorHealthy {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(SensorHealthy {
            ft: init.service::<ForceTorque>(&service_name(init, 0, "ft"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        match self.ft.health() {
            (FtHealth::Healthy, _) => Status::Success,
            (h, detail) => ctx.fail(format!("F/T sensor unhealthy ({h:?}): {detail}")),
        }
    }
}
