//! The human roles of the paper: operator and annotator.
//!
//! Why they are separate handles: these are the only ways to read or change the world's
//! true state (true poses, true food names, the fork's contents). A plugin wrapper exposes
//! them to experiment scripts and dataset tools, never to perception or skill nodes, so
//! everything above the Robot / Camera / ForceTorque interfaces runs unchanged on hardware,
//! where a person does these jobs.

use crate::catalog::Primitive;
use crate::record::OperatorEvent;
use crate::world::{ItemState, World};
use serde::{Deserialize, Serialize};

/// Ground truth about one item (annotator / experimenter use only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ItemTruth {
    pub id: u32,
    pub food: String,
    pub label: Primitive,
    /// Centre of the footprint on the plate, robot frame, m (z = plate surface), or the
    /// item's centre while it is on the fork.
    pub position: [f64; 3],
    /// Highest point of the item above the plate, m.
    pub height_m: f64,
    /// Full footprint extents (length, width), m.
    pub size_m: [f64; 2],
    pub yaw: f64,
    pub on_fork: bool,
    pub damaged: bool,
    pub attempts: u32,
    pub failed_attempts: u32,
}

/// The person who clears the fork and the plate.
pub struct Operator<'a> {
    pub(crate) world: &'a mut World,
}

impl Operator<'_> {
    /// Takes an acquired item off the fork (as after a successful bite). Returns the food.
    pub fn remove_from_fork(&mut self) -> Option<String> {
        let t_s = self.world.t_ns() as f64 * 1e-9;
        let w = &mut *self.world;
        let i = w
            .items
            .iter()
            .position(|it| matches!(it.state, ItemState::OnFork { .. }))?;
        w.items[i].state = ItemState::Removed;
        let food = w.foods[w.items[i].food].name.clone();
        w.record
            .operator_events
            .push(OperatorEvent::RemovedFromFork {
                t_s,
                item: w.items[i].id,
                food: food.clone(),
            });
        Some(food)
    }

    /// Removes the item on the plate under robot-frame point (x, y) by hand.
    pub fn remove_item_at(&mut self, point: [f64; 3]) -> Option<String> {
        let i = item_under(self.world, point)?;
        Some(self.remove(i))
    }

    /// Removes an item that has failed 3 or more times (the paper's rule). Returns its food.
    pub fn remove_failed_item(&mut self) -> Option<String> {
        let w = &*self.world;
        let i = w
            .items
            .iter()
            .position(|it| it.state == ItemState::OnPlate && it.failed >= 3)?;
        Some(self.remove(i))
    }

    fn remove(&mut self, i: usize) -> String {
        let t_s = self.world.t_ns() as f64 * 1e-9;
        let w = &mut *self.world;
        w.items[i].state = ItemState::Removed;
        let food = w.foods[w.items[i].food].name.clone();
        w.record
            .operator_events
            .push(OperatorEvent::RemovedFromPlate {
                t_s,
                item: w.items[i].id,
                food: food.clone(),
                failed_attempts: w.items[i].failed,
            });
        food
    }

    /// Whether anything is on the fork (what the operator sees at a glance).
    pub fn fork_has_item(&self) -> bool {
        self.world
            .items
            .iter()
            .any(|it| matches!(it.state, ItemState::OnFork { .. }))
    }
}

fn item_under(w: &World, point: [f64; 3]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, it) in w.items.iter().enumerate() {
        if it.state != ItemState::OnPlate {
            continue;
        }
        let dx = point[0] - it.place.x;
        let dy = point[1] - it.place.y;
        let (s, c) = it.place.yaw.sin_cos();
        if let Some(h) = it.geom.top(c * dx + s * dy, -s * dx + c * dy) {
            if best.is_none_or(|b| h > b.1) {
                best = Some((i, h));
            }
        }
    }
    best.map(|b| b.0)
}

/// The person who labels data (vertical for hard, angled for soft) and knows where things are.
pub struct Annotator<'a> {
    pub(crate) world: &'a World,
}

impl Annotator<'_> {
    /// The label a person would give the item under robot-frame point (x, y).
    pub fn annotate_at(&self, point: [f64; 3]) -> Option<Primitive> {
        item_under(self.world, point).map(|i| self.world.foods[self.world.items[i].food].label)
    }

    /// Truth about the item under (x, y), if any.
    pub fn item_at(&self, point: [f64; 3]) -> Option<ItemTruth> {
        item_under(self.world, point).map(|i| self.truth(i))
    }

    /// Every item not yet removed.
    pub fn items(&self) -> Vec<ItemTruth> {
        (0..self.world.items.len())
            .filter(|&i| self.world.items[i].state != ItemState::Removed)
            .map(|i| self.truth(i))
            .collect()
    }

    /// Current shift of the fork in its mount (fork frame x, y), m.
    pub fn fork_shift(&self) -> [f64; 2] {
        self.world.drift
    }

    fn truth(&self, i: usize) -> ItemTruth {
        let w = self.world;
        let it = &w.items[i];
        let iso = w.item_iso(it);
        let hmax = (0..=8)
            .flat_map(|a| (0..=8).map(move |b| (a, b)))
            .filter_map(|(a, b)| {
                it.geom.top(
                    it.geom.a * (a as f64 / 4.0 - 1.0),
                    it.geom.b * (b as f64 / 4.0 - 1.0),
                )
            })
            .fold(0.0, f64::max);
        ItemTruth {
            id: it.id,
            food: w.foods[it.food].name.clone(),
            label: w.foods[it.food].label,
            position: [iso.translation.x, iso.translation.y, iso.translation.z],
            height_m: hmax,
            size_m: [it.geom.a * 2.0, it.geom.b * 2.0],
            yaw: it.place.yaw,
            on_fork: matches!(it.state, ItemState::OnFork { .. }),
            damaged: it.damaged,
            attempts: it.attempts,
            failed_attempts: it.failed,
        }
    }
}
