//! `ExplorePrimitive`: the primitive to try next when recording SPANet trials (see
//! [`crate::trials`]).

use tines_feeding::SPANET_PRIMITIVES;
use tines_sdk::prelude::*;

use super::{literal, meta};
use crate::dataset::{hash_str, mix};
use crate::trials::explore_choice;

#[derive(Clone, Copy)]
pub struct ExplorePrimitivePorts {
    explore_seed: Input<i64>,
    plate: OptionalInput<String>,
    seed: OptionalInput<String>,
    primitive: Output<String>,
    trial: Output<i64>,
}

pub struct ExplorePrimitive {
    p: ExplorePrimitivePorts,
    key: u64,
    n: u64,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<ExplorePrimitive>("ExplorePrimitive", Kind::Action, "Data collection for SPANet: the primitive to try next, uniformly in seeded shuffled blocks of the 6 (each tried equally often).")
}

impl Node for ExplorePrimitive {
    type Ports = ExplorePrimitivePorts;

    fn declare(d: &mut Declare) -> ExplorePrimitivePorts {
        ExplorePrimitivePorts {
            explore_seed: d.input::<i64>("explore_seed").default(0).doc("seed of the choice"),
            plate: d.input::<String>("plate").optional().doc("run key: plate name (or $VAR)"),
            seed: d.input::<String>("seed").optional().doc("run key: run seed (or $VAR)"),
            primitive: d.output::<String>("primitive").doc("vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"),
            trial: d.output::<i64>("trial").doc("0-based number of this choice in the run"),
        }
    }

    fn create(init: &Init, p: ExplorePrimitivePorts) -> Result<Self, NodeError> {
        let s = literal(init, p.explore_seed)?;
        let plate = meta(init, p.plate).unwrap_or_default();
        let seed = meta(init, p.seed).unwrap_or_default();
        let key = hash_str(hash_str(mix(s as u64), &plate), &seed);
        Ok(ExplorePrimitive { p, key, n: 0 })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let k = explore_choice(self.key, self.n);
        let trial = self.n as i64;
        self.n += 1;
        ctx.set(self.p.primitive, SPANET_PRIMITIVES[k].to_string())?;
        ctx.set(self.p.trial, trial)?;
        Ok(Status::Success)
    }
}
