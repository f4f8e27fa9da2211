//! `ExplorePrimitive`: the primitive to try next when recording SPANet trials (see
//! [`crate::trials`]).

use tines_feeding::SPANET_PRIMITIVES;
use tines_sdk::prelude::*;

use super::{meta, status};
use crate::dataset::{hash_str, mix};
use crate::trials::explore_choice;

pub struct ExplorePrimitive {
    key: u64,
    n: u64,
}

impl ExplorePrimitive {
    const EXPLORE_SEED: u32 = 0;
    const PLATE: u32 = 1;
    const SEED: u32 = 2;
    const PRIMITIVE: u32 = 3;
    const TRIAL: u32 = 4;
}

pub fn explore_primitive_decl() -> NodeDecl {
    NodeDecl::new::<ExplorePrimitive>(
        "ExplorePrimitive",
        Kind::Action,
        "Data collection for SPANet: the primitive to try next, uniformly in seeded shuffled blocks of the 6 (each tried equally often).",
    )
    .port(PortDecl::input("explore_seed", Type::Int, "seed of the choice").default(0i64))
    .port(PortDecl::input("plate", Type::String, "run key: plate name (or $VAR)").optional())
    .port(PortDecl::input("seed", Type::String, "run key: run seed (or $VAR)").optional())
    .port(PortDecl::output("primitive", Type::String, "vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"))
    .port(PortDecl::output("trial", Type::Int, "0-based number of this choice in the run"))
}

impl NodeImpl for ExplorePrimitive {
    fn create(init: &Init) -> Result<Self, String> {
        let s = init.literal_int(Self::EXPLORE_SEED).unwrap_or(0);
        let plate = meta(init, Self::PLATE).unwrap_or_default();
        let seed = meta(init, Self::SEED).unwrap_or_default();
        Ok(ExplorePrimitive {
            key: hash_str(hash_str(mix(s as u64), &plate), &seed),
            n: 0,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let k = explore_choice(self.key, self.n);
        let trial = self.n as i64;
        self.n += 1;
        let r = ctx
            .set(Self::PRIMITIVE, SPANET_PRIMITIVES[k])
            .and_then(|_| ctx.set(Self::TRIAL, trial))
            .map(|_| Status::Success);
        status(ctx, r)
    }
}
