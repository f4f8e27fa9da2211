//! Test-only node types (feature `test-nodes`): they hand configured services to this
//! crate's integration tests, which then drive them through the real host and the C
//! vtables. Never built into a release plugin.

use tines_sdk::abi;
use tines_sdk::prelude::*;

/// Writes the raw reference (function table and handle) of the service `name` of
/// interface `interface`, as integers, so a test in the same process can build a client.
pub struct SimTestServiceRef {
    found: Option<(i64, i64)>,
    error: Option<String>,
}

impl SimTestServiceRef {
    const NAME: u32 = 0;
    const INTERFACE: u32 = 1;
    const VTABLE: u32 = 2;
    const HANDLE: u32 = 3;
}

impl NodeImpl for SimTestServiceRef {
    fn create(init: &Init) -> Result<Self, String> {
        let name = init
            .literal_str(Self::NAME)
            .ok_or("service must be a literal")?;
        let iface = init
            .literal_str(Self::INTERFACE)
            .ok_or("interface must be a literal")?;
        let host = tines_sdk::host::api().ok_or("no host API")?;
        let mut r = abi::tines_service_ref {
            vtable: std::ptr::null(),
            handle: std::ptr::null_mut(),
        };
        let ok = unsafe {
            (host.get_service)(
                abi::tines_str::borrow(&name),
                abi::tines_str::borrow(&iface),
                &mut r,
            )
        };
        if ok {
            Ok(SimTestServiceRef {
                found: Some((r.vtable as i64, r.handle as i64)),
                error: None,
            })
        } else {
            Ok(SimTestServiceRef {
                found: None,
                error: Some(format!("no service `{name}` implementing {iface}")),
            })
        }
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Some((vt, h)) = self.found else {
            return ctx.fail(self.error.clone().unwrap_or_default());
        };
        match ctx
            .set(Self::VTABLE, vt)
            .and_then(|_| ctx.set(Self::HANDLE, h))
        {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

pub fn service_ref_decl() -> NodeDecl {
    NodeDecl::new::<SimTestServiceRef>(
        "SimTestServiceRef",
        Kind::Action,
        "TEST ONLY: writes a configured service's raw reference as integers.",
    )
    .port(PortDecl::input("service", Type::String, "service name"))
    .port(PortDecl::input("interface", Type::String, "interface name"))
    .port(PortDecl::output(
        "vtable",
        Type::Int,
        "function table address",
    ))
    .port(PortDecl::output("handle", Type::Int, "handle address"))
}
