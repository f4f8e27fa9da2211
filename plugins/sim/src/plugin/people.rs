//! `SimOperator` and `SimAnnotator`: the people of the paper's protocol, played by the
//! world through the `tines-feeding` interfaces.
//!
//! Why here and not in the device services: these are the only services that act on or
//! read ground truth (what is on the fork, which food lies where and how a person would
//! label it). On hardware a person does these jobs, so trees that use them for protocol
//! bookkeeping run unchanged there; perception and skill nodes must not use them.

use std::sync::{Arc, Mutex};

use tines_feeding::{AnnotatorService, ItemAnnotation, OperatorService};
use tines_sdk::services::CustomService;
use tines_sdk::Init;

use super::devices::DeviceConfig;
use super::world::{advance, lookup_world, WorldState};
use crate::Primitive;

/// The `SimOperator` service (interface Operator).
pub struct SimOperator {
    world: Arc<Mutex<WorldState>>,
}

impl CustomService for SimOperator {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: DeviceConfig = init.config()?;
        Ok(SimOperator {
            world: lookup_world(init, &cfg.world)?,
        })
    }
}

impl OperatorService for SimOperator {
    fn remove_from_fork(&self) -> Result<(), String> {
        let (mut g, _) = advance(&self.world);
        g.world
            .operator()
            .remove_from_fork()
            .map(|_| ())
            .ok_or_else(|| "the operator finds nothing on the fork".to_string())
    }

    fn remove_item_at(&self, point: [f64; 3]) -> Result<(), String> {
        if !point.iter().all(|v| v.is_finite()) {
            return Err(format!(
                "remove_item_at needs a finite point, got {point:?}"
            ));
        }
        let (mut g, _) = advance(&self.world);
        g.world
            .operator()
            .remove_item_at(point)
            .map(|_| ())
            .ok_or_else(|| {
                format!(
                    "the operator finds no item on the plate at ({:.3}, {:.3})",
                    point[0], point[1]
                )
            })
    }
}

/// The `SimAnnotator` service (interface Annotator).
pub struct SimAnnotator {
    world: Arc<Mutex<WorldState>>,
}

impl CustomService for SimAnnotator {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: DeviceConfig = init.config()?;
        Ok(SimAnnotator {
            world: lookup_world(init, &cfg.world)?,
        })
    }
}

impl AnnotatorService for SimAnnotator {
    fn label_at(&self, point: [f64; 3]) -> Result<String, String> {
        if !point.iter().all(|v| v.is_finite()) {
            return Err(format!("label_at needs a finite point, got {point:?}"));
        }
        let (g, _) = advance(&self.world);
        match g.world.annotator().annotate_at(point) {
            Some(Primitive::Vertical) => Ok("vertical".into()),
            Some(Primitive::Angled) => Ok("angled".into()),
            None => Err(format!(
                "no item on the plate at ({:.3}, {:.3})",
                point[0], point[1]
            )),
        }
    }

    /// The world's truth about the item under `point`: dataset metadata written at
    /// data-creation time, like the label (no node or model reads it).
    fn item_at(&self, point: [f64; 3]) -> Result<Option<ItemAnnotation>, String> {
        if !point.iter().all(|v| v.is_finite()) {
            return Err(format!("item_at needs a finite point, got {point:?}"));
        }
        let (g, _) = advance(&self.world);
        match g.world.annotator().item_at(point) {
            Some(t) => Ok(Some(ItemAnnotation {
                food: t.food,
                height_m: t.height_m,
            })),
            None => Err(format!(
                "no item on the plate at ({:.3}, {:.3})",
                point[0], point[1]
            )),
        }
    }
}
