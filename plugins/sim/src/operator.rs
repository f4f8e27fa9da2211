//! The human roles of the paper: operator and annotator.
//!
//! Why they are separate handles: these are the only ways to read or change the world's
//! true state (true poses, true food names, the fork's contents). A plugin wrapper exposes
//! them to experiment scripts and dataset tools, never to perception or skill nodes, so
//! everything above the Robot / Camera / ForceTorque interfaces runs unchanged on hardware,
//! where a person does these jobs.

use crate::catalog::Primitive;
use crate::record::OperatorEvent;
use crate::world::{Item, ItemState, World};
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

    /// Removes by hand the item a tree asks to remove at robot-frame point (x, y): of the
    /// items within `operator_reach_mm` of the point, the one the person saw fail most
    /// (the one the tree's failed attempts were on; nearest the point on a tie), else the
    /// topmost under the point. A damaged item can lie beside or under the neighbour the
    /// robot's point falls on; the person removes the food that failed, not the neighbour.
    pub fn remove_item_at(&mut self, point: [f64; 3]) -> Option<String> {
        let reach = self.world.cfg.operator_reach_mm.max(0.0) * 1e-3;
        let failed = items_near(self.world, point, reach)
            .filter(|&(_, _, failed)| failed > 0)
            .max_by(|a, b| (a.2, -a.1).partial_cmp(&(b.2, -b.1)).expect("finite gaps"))
            .map(|(i, ..)| i);
        let i = failed.or_else(|| item_under(self.world, point))?;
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

/// The topmost item on the plate under `point`.
fn item_under(w: &World, point: [f64; 3]) -> Option<usize> {
    items_under(w, point)
        .max_by(|a, b| a.1.partial_cmp(&b.1).expect("finite heights"))
        .map(|(i, ..)| i)
}

/// Every item on the plate whose outline is within `reach` of `point`: (index, gap to
/// its outline, 0 inside it, m, failed attempts).
fn items_near(
    w: &World,
    point: [f64; 3],
    reach: f64,
) -> impl Iterator<Item = (usize, f64, u32)> + '_ {
    on_plate_in_item_frame(w, point).filter_map(move |(i, it, u, v)| {
        let gap = if it.geom.top(u, v).is_some() {
            0.0
        } else {
            (u.hypot(v) - it.geom.boundary(v.atan2(u))).max(0.0)
        };
        (gap <= reach).then_some((i, gap, it.failed))
    })
}

/// Every item on the plate whose footprint holds `point`: (index, height there).
fn items_under(w: &World, point: [f64; 3]) -> impl Iterator<Item = (usize, f64)> + '_ {
    on_plate_in_item_frame(w, point).filter_map(|(i, it, u, v)| Some((i, it.geom.top(u, v)?)))
}

/// Every item on the plate with `point` in its own frame: (index, item, u, v), m.
fn on_plate_in_item_frame(
    w: &World,
    point: [f64; 3],
) -> impl Iterator<Item = (usize, &Item, f64, f64)> + '_ {
    w.items.iter().enumerate().filter_map(move |(i, it)| {
        if it.state != ItemState::OnPlate {
            return None;
        }
        let dx = point[0] - it.place.x;
        let dy = point[1] - it.place.y;
        let (s, c) = it.place.yaw.sin_cos();
        Some((i, it, c * dx + s * dy, -s * dx + c * dy))
    })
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

#[cfg(test)]
mod tests {
    use crate::{Catalog, Plate, SimConfig, World};

    /// Two items overlapping under the removal point: the person removes the one that
    /// failed, though the other lies on top.
    #[test]
    fn where_items_overlap_the_operator_removes_the_one_that_failed() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
        let cat = Catalog::load(format!("{root}/config/foods.yaml")).unwrap();
        let text = "name: t\nitems: 2\nfoods:\n  - {food: banana, count: 1}\n  - {food: raw_carrot, count: 1}\n";
        let plate = Plate::from_yaml_str(text, "t.yaml", &cat).unwrap();
        let mut w = World::new(&cat, &plate, 0, SimConfig::default());
        let (banana, carrot) = (0, 1);
        assert_eq!(cat.foods[w.items[banana].food].name, "banana");
        w.items[carrot].place = w.items[banana].place;
        w.items[banana].geom.h *= 0.3;
        w.items[banana].failed = 3;
        let at = [w.items[banana].place.x, w.items[banana].place.y, 0.0];
        assert_eq!(
            w.annotator().item_at(at).unwrap().food,
            "raw_carrot",
            "the carrot is on top"
        );
        assert_eq!(w.operator().remove_item_at(at).as_deref(), Some("banana"));
        assert_eq!(
            w.operator().remove_item_at(at).as_deref(),
            Some("raw_carrot")
        );
        assert_eq!(w.operator().remove_item_at(at), None);
    }

    /// The robot's point falls on a carrot never attempted; the banana it failed on three
    /// times lies beside it: the person removes the banana, not the carrot (one run in
    /// 1200 of a 50-seed sweep ended SUCCESS with a damaged banana left, haptic, plate 1,
    /// seed 23). Beyond `operator_reach_mm`, or with no failures, the item under the point.
    #[test]
    fn the_operator_removes_the_failed_item_beside_the_point_not_the_neighbour_under_it() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
        let cat = Catalog::load(format!("{root}/config/foods.yaml")).unwrap();
        let text = "name: t\nitems: 2\nfoods:\n  - {food: banana, count: 1}\n  - {food: raw_carrot, count: 1}\n";
        let plate = Plate::from_yaml_str(text, "t.yaml", &cat).unwrap();
        let (banana, carrot) = (0, 1);
        let world = |gap_mm: f64, failed: u32| {
            let mut w = World::new(&cat, &plate, 0, SimConfig::default());
            // The banana's outline `gap_mm` from the carrot's centre, along x.
            let mut place = w.items[carrot].place;
            place.yaw = 0.0;
            place.x += w.items[banana].geom.boundary(std::f64::consts::PI) + gap_mm * 1e-3;
            w.items[banana].place = place;
            w.items[banana].failed = failed;
            w
        };
        let on_carrot = |w: &World| [w.items[carrot].place.x, w.items[carrot].place.y, 0.0];
        let mut w = world(5.0, 3);
        let at = on_carrot(&w);
        assert_eq!(w.annotator().item_at(at).unwrap().food, "raw_carrot");
        assert_eq!(w.operator().remove_item_at(at).as_deref(), Some("banana"));
        let mut w = world(5.0, 0);
        let at = on_carrot(&w);
        assert_eq!(
            w.operator().remove_item_at(at).as_deref(),
            Some("raw_carrot")
        );
        let reach = SimConfig::default().operator_reach_mm;
        let mut w = world(reach + 60.0, 3);
        let at = on_carrot(&w);
        assert_eq!(
            w.operator().remove_item_at(at).as_deref(),
            Some("raw_carrot")
        );
    }
}
