//! Test-only node types (feature `test-nodes`): they hand configured services to this
//! crate's integration tests, which then drive them through the real host and the C
//! vtables. Never built into a release plugin.

use tines_sdk::abi;
use tines_sdk::prelude::*;
use tines_sdk::services::interface_of;

#[derive(Clone, Copy)]
pub struct ServiceRefPorts {
    service: Input<String>,
    interface: Input<String>,
    vtable: Output<i64>,
    handle: Output<i64>,
}

/// Writes the raw reference (function table and handle) of the service `name` of
/// interface `interface`, as integers, so a test in the same process can build a client.
pub struct SimTestServiceRef {
    p: ServiceRefPorts,
    found: Result<(i64, i64), String>,
}

impl Node for SimTestServiceRef {
    type Ports = ServiceRefPorts;

    fn declare(d: &mut Declare) -> ServiceRefPorts {
        ServiceRefPorts {
            service: d.input::<String>("service").doc("service name"),
            interface: d.input::<String>("interface").doc("interface name"),
            vtable: d.output::<i64>("vtable").doc("function table address"),
            handle: d.output::<i64>("handle").doc("handle address"),
        }
    }

    fn create(init: &Init, p: ServiceRefPorts) -> Result<Self, NodeError> {
        let name = init
            .literal(p.service)?
            .context("service must be a literal")?;
        let iface = init
            .literal(p.interface)?
            .context("interface must be a literal")?;
        let want = match iface {
            "Robot" => interface_of::<Robot>(),
            "Camera" => interface_of::<Camera>(),
            "ForceTorque" => interface_of::<ForceTorque>(),
            "Operator" => interface_of::<tines_feeding::Operator>(),
            "Annotator" => interface_of::<tines_feeding::Annotator>(),
            other => fail!("interface `{other}` is not one this test node knows"),
        };
        let host = tines_sdk::host::api().context("no host API")?;
        let mut r = abi::tines_service_ref {
            vtable: std::ptr::null(),
            handle: std::ptr::null_mut(),
        };
        let mut err = abi::tines_str::EMPTY;
        // SAFETY: every pointer is valid for the call.
        let ok =
            unsafe { (host.get_service)(abi::tines_str::borrow(name), &want, &mut r, &mut err) };
        let found = if ok {
            Ok((r.vtable as i64, r.handle as i64))
        } else {
            // SAFETY: the host's message, read before its next call.
            Err(unsafe { err.to_string_lossy() })
        };
        Ok(SimTestServiceRef { p, found })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (vt, h) = self.found.clone()?;
        ctx.set(self.p.vtable, vt)?;
        ctx.set(self.p.handle, h)?;
        Ok(Status::Success)
    }
}

pub fn service_ref_decl() -> NodeDecl {
    NodeDecl::of::<SimTestServiceRef>(
        "SimTestServiceRef",
        Kind::Action,
        "TEST ONLY: writes a configured service's raw reference as integers.",
    )
}
