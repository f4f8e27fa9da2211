//! Test leaves that both the engine's tests and the workspace tests register: `Async`,
//! `Emit`, and the one-call registration they share. tests/lib.rs includes this file by
//! path, so that the two harnesses keep one copy (each keeps its own record of events).

use std::sync::Arc;

use tines_engine::{
    Node, NodeInit, NodeKind, NodeSpec, PortSpec, Registry, Status, TickCtx, Value, ValueType,
};

/// Where a test leaf reports what it did: `what` is `tick` or `halt`, `id` its `id` port.
pub trait Events: Send + Sync + 'static {
    fn event(&self, what: &str, id: &str);
}

/// The literal in port 0 (the test leaves' `id`), or "" when there is none.
pub fn id_of(init: &NodeInit) -> String {
    init.literal(0)
        .and_then(|v| v.as_str())
        .unwrap_or_default()
        .to_string()
}

/// Registers a test leaf under the origin `tests` (a bad spec is a broken test: panics).
pub fn leaf(
    reg: &mut Registry,
    spec: NodeSpec,
    make: impl Fn(&NodeInit) -> Box<dyn Node> + Send + Sync + 'static,
) {
    reg.register_leaf(
        spec,
        Arc::new(move |init: &NodeInit| Ok(make(init))),
        "tests",
    )
    .unwrap();
}

/// `Async { id, ticks, result }`: RUNNING for `ticks` ticks (forever when negative), then
/// `result`; starts over when halted, as an asynchronous action does.
struct Async<E: Events> {
    id: String,
    events: Arc<E>,
    done: i64,
}

impl<E: Events> Node for Async<E> {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        self.events.event("tick", &self.id);
        let ticks = ctx.int(1).unwrap_or(1);
        if ticks < 0 || self.done < ticks {
            self.done += 1;
            return Status::Running;
        }
        self.done = 0;
        if ctx.str(2).unwrap_or("SUCCESS") == "FAILURE" {
            Status::Failure
        } else {
            Status::Success
        }
    }

    fn halt(&mut self, _: &mut TickCtx<'_>) {
        self.done = 0;
        self.events.event("halt", &self.id);
    }
}

/// `Emit { value, out }`: writes the float `value` to `out` (as a perception node would).
struct Emit;

impl Node for Emit {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let v = ctx.f64(0).unwrap_or(0.0);
        match ctx.set(1, Value::Float(v)) {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

/// Registers `Async` (reporting to `events`) and `Emit`.
pub fn register_async_and_emit<E: Events>(reg: &mut Registry, events: &Arc<E>) {
    let events = events.clone();
    leaf(
        reg,
        NodeSpec::new(
            "Async",
            NodeKind::Action,
            "RUNNING for `ticks` ticks, then `result`",
            vec![
                PortSpec::input("id", ValueType::String, "counter key"),
                PortSpec::input("ticks", ValueType::Int, "ticks spent RUNNING")
                    .with_default(Value::Int(1)),
                PortSpec::input("result", ValueType::String, "final status")
                    .with_default(Value::string("SUCCESS")),
            ],
        ),
        move |init| {
            Box::new(Async {
                id: id_of(init),
                events: events.clone(),
                done: 0,
            })
        },
    );
    leaf(
        reg,
        NodeSpec::new(
            "Emit",
            NodeKind::Action,
            "writes `value` to `out`",
            vec![
                PortSpec::input("value", ValueType::Float, "what to write"),
                PortSpec::output("out", ValueType::Float, "where"),
            ],
        ),
        |_| Box::new(Emit),
    );
}
