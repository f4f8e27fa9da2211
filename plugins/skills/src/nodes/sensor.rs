//! `TareSensor` and `SensorHealthy`: the force/torque sensor's zero and health.

use tines_sdk::prelude::*;

/// Both nodes' one port: the sensor.
#[derive(Clone, Copy)]
pub struct SensorPorts {
    sensor: Input<String>,
}

fn declare(d: &mut Declare) -> SensorPorts {
    SensorPorts {
        sensor: d
            .input::<String>("sensor")
            .default("ft")
            .doc("force/torque service"),
    }
}

fn healthy(ft: &ForceTorque) -> Result<(), NodeError> {
    match ft.health() {
        (FtHealth::Healthy, _) => Ok(()),
        (h, detail) => fail!("F/T sensor unhealthy ({h:?}): {detail}"),
    }
}

/// Tares (zeroes) the F/T sensor; a stale or faulted sensor is refused, since taring it
/// would zero an old reading.
pub struct TareSensor(ForceTorque);

pub fn tare_decl() -> NodeDecl {
    NodeDecl::of::<TareSensor>(
        "TareSensor",
        Kind::Action,
        "Tares (zeroes) the force/torque sensor; fails when it is not healthy (stale, faulted).",
    )
}

impl Node for TareSensor {
    type Ports = SensorPorts;

    fn declare(d: &mut Declare) -> SensorPorts {
        declare(d)
    }

    fn create(init: &Init, p: SensorPorts) -> Result<Self, NodeError> {
        Ok(TareSensor(init.service_from::<ForceTorque>(p.sensor)?))
    }

    fn tick(&mut self, _ctx: &mut Ctx) -> Result<Status, NodeError> {
        healthy(&self.0).context("cannot tare")?;
        self.0.tare().context("tare failed")?;
        Ok(Status::Success)
    }
}

/// A run whose F/T sensor died must not end SUCCESS: trees check this after a loop that
/// swallows its children's failures (the plate-clearing loop), so the reason reaches the end.
pub struct SensorHealthy(ForceTorque);

pub fn healthy_decl() -> NodeDecl {
    NodeDecl::of::<SensorHealthy>("SensorHealthy", Kind::Condition, "SUCCESS while the force/torque sensor is healthy; FAILURE naming why (stale, faulted, not started).")
}

impl Node for SensorHealthy {
    type Ports = SensorPorts;

    fn declare(d: &mut Declare) -> SensorPorts {
        declare(d)
    }

    fn create(init: &Init, p: SensorPorts) -> Result<Self, NodeError> {
        Ok(SensorHealthy(init.service_from::<ForceTorque>(p.sensor)?))
    }

    fn tick(&mut self, _ctx: &mut Ctx) -> Result<Status, NodeError> {
        healthy(&self.0)?;
        Ok(Status::Success)
    }
}
