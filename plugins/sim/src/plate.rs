//! Plate files (`config/plates/*.yaml`) and the per-seed layout of items on a plate.
//!
//! Why positions are random per seed and not listed in the file: the paper's plates are
//! arranged by hand and never twice the same; a policy must not be tuned to one layout.
//! Items may touch (as on a real plate) but never interpenetrate deeply, because the
//! contact model treats each item as resting directly on the plate.

use crate::catalog::{Catalog, ConfigError, Modifier};
use crate::geometry::ItemGeom;
use crate::rng::Rng;
use serde::Deserialize;
use serde_saphyr::Spanned;
use std::path::Path;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EntryRaw {
    food: Spanned<String>,
    /// Relative share of the remaining items.
    #[serde(default)]
    weight: Option<f64>,
    /// Exact number of this food (placed before the weighted share).
    #[serde(default)]
    count: Option<usize>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlateRaw {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    items: Option<usize>,
    foods: Vec<EntryRaw>,
    #[serde(default)]
    modifier: Option<Spanned<String>>,
}

/// One line of a plate: a food and how many / how often.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateEntry {
    /// Index into `Catalog::foods`.
    pub food: usize,
    pub weight: f64,
    pub count: Option<usize>,
}

/// A plate definition, resolved against a catalog.
#[derive(Clone, Debug, PartialEq)]
pub struct Plate {
    pub name: String,
    pub description: String,
    pub items: Option<usize>,
    pub entries: Vec<PlateEntry>,
    pub modifier: Option<(String, Modifier)>,
}

impl Plate {
    pub fn load(path: impl AsRef<Path>, catalog: &Catalog) -> Result<Plate, ConfigError> {
        let p = path.as_ref();
        let name = p.display().to_string();
        let text = std::fs::read_to_string(p).map_err(|e| ConfigError::io(&name, e))?;
        Plate::from_yaml_str(&text, &name, catalog)
    }

    pub fn from_yaml_str(text: &str, file: &str, catalog: &Catalog) -> Result<Plate, ConfigError> {
        let raw: PlateRaw =
            serde_saphyr::from_str(text).map_err(|e| ConfigError::from_yaml(file, &e))?;
        if raw.foods.is_empty() {
            return Err(ConfigError {
                file: file.into(),
                line: 1,
                column: 1,
                message: "plate lists no foods".into(),
            });
        }
        let mut entries = Vec::new();
        for e in &raw.foods {
            let idx = catalog.index_of(&e.food.value).ok_or_else(|| {
                ConfigError::at(
                    file,
                    &e.food,
                    format!("unknown food `{}` (not in the catalog)", e.food.value),
                )
            })?;
            entries.push(PlateEntry {
                food: idx,
                weight: e.weight.unwrap_or(1.0).max(0.0),
                count: e.count,
            });
        }
        let modifier = match &raw.modifier {
            None => None,
            Some(m) => {
                let md = catalog.modifiers.get(&m.value).ok_or_else(|| {
                    ConfigError::at(
                        file,
                        m,
                        format!(
                            "unknown modifier `{}` (catalog has: {:?})",
                            m.value,
                            catalog.modifiers.keys().collect::<Vec<_>>()
                        ),
                    )
                })?;
                Some((m.value.clone(), md.clone()))
            }
        };
        Ok(Plate {
            name: raw.name,
            description: raw.description,
            items: raw.items,
            entries,
            modifier,
        })
    }

    /// How many items [`Plate::draw_foods`] places, without drawing them.
    pub fn item_count(&self, default_items: usize) -> usize {
        let counts: Vec<Option<usize>> = self.entries.iter().map(|e| e.count).collect();
        placed_items(self.items.unwrap_or(default_items), &counts)
    }

    /// Which foods (catalog indices) go on the plate, in placement order.
    pub fn draw_foods(&self, default_items: usize, rng: &mut Rng) -> Vec<usize> {
        let total = self.items.unwrap_or(default_items);
        let mut out = Vec::with_capacity(total);
        for e in &self.entries {
            if let Some(c) = e.count {
                out.extend(std::iter::repeat_n(e.food, c));
            }
        }
        let weighted: Vec<&PlateEntry> =
            self.entries.iter().filter(|e| e.count.is_none()).collect();
        let weights: Vec<f64> = weighted.iter().map(|e| e.weight).collect();
        if !weighted.is_empty() {
            // Cycle through the weighted foods first so that each appears at least once
            // when there is room, then draw the rest by weight.
            for e in &weighted {
                if out.len() < total && e.weight > 0.0 {
                    out.push(e.food);
                }
            }
            while out.len() < total {
                out.push(weighted[rng.weighted(&weights)].food);
            }
        }
        out
    }
}

/// Items placed for a plate of `total` items whose entries have these exact counts:
/// every counted entry's count, then weighted draws (entries without a count) up to
/// `total`, none when no entry is weighted.
fn placed_items(total: usize, counts: &[Option<usize>]) -> usize {
    let fixed: usize = counts.iter().flatten().sum();
    if counts.iter().any(Option::is_none) {
        fixed.max(total)
    } else {
        fixed
    }
}

/// How many items the world places for the plate file at `path` (with `items` in place
/// of the file's `items:` when given, as the world's `items` setting does), read with
/// the file's own types but without a catalog: for tools that count items and do not
/// build a world.
pub fn item_count_of_file(
    path: &Path,
    items: Option<usize>,
    default_items: usize,
) -> Result<usize, ConfigError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::io(&name, e))?;
    let raw: PlateRaw =
        serde_saphyr::from_str(&text).map_err(|e| ConfigError::from_yaml(&name, &e))?;
    let counts: Vec<Option<usize>> = raw.foods.iter().map(|e| e.count).collect();
    Ok(placed_items(
        items.or(raw.items).unwrap_or(default_items),
        &counts,
    ))
}

/// Pose of an item on the plate: centre (robot frame, m) and yaw (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

/// Places items by rejection sampling inside the plate's flat area. Footprints are
/// approximated by circles; neighbours may overlap by up to 15% of the sum of radii.
pub fn layout(geoms: &[ItemGeom], center: [f64; 2], radius: f64, rng: &mut Rng) -> Vec<Placement> {
    let mut out: Vec<(Placement, f64)> = Vec::with_capacity(geoms.len());
    for g in geoms {
        let r = g.bound_radius();
        let mut best: Option<(Placement, f64)> = None;
        for attempt in 0..400 {
            let rr = (radius - r * 0.9).max(0.005);
            let ang = rng.range(0.0, std::f64::consts::TAU);
            let dist = rr * rng.uniform().sqrt();
            let p = Placement {
                x: center[0] + dist * ang.cos(),
                y: center[1] + dist * ang.sin(),
                yaw: rng.range(0.0, std::f64::consts::TAU),
            };
            // Worst normalised overlap with already placed items (<= 0 means clear).
            let overlap = out
                .iter()
                .map(|(q, rq)| {
                    let d = ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt();
                    ((r + rq) * 0.85 - d) / (r + rq)
                })
                .fold(f64::NEG_INFINITY, f64::max);
            if overlap <= 0.0 {
                best = Some((p, overlap));
                break;
            }
            if best.is_none_or(|b| overlap < b.1) {
                best = Some((p, overlap));
            }
            let _ = attempt;
        }
        let (p, _) = best.expect("at least one candidate");
        out.push((p, r));
    }
    out.into_iter().map(|(p, _)| p).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The count read from a file equals what the world draws, for every shipped plate
    /// and for plates whose counts and `items:` disagree.
    #[test]
    fn item_count_of_file_is_what_draw_foods_places() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
        let catalog = Catalog::load(root.join("foods.yaml")).unwrap();
        let dir = tines_scratch::fresh("plates");
        // The shipped plates and the fresh ones in config/plates/fresh.
        let mut files: Vec<std::path::PathBuf> = Vec::new();
        for d in [root.join("plates"), root.join("plates/fresh")] {
            files.extend(
                std::fs::read_dir(d)
                    .unwrap()
                    .map(|e| e.unwrap().path())
                    .filter(|p| p.extension().is_some_and(|x| x == "yaml")),
            );
        }
        let food = catalog.foods[0].name.clone();
        for (i, text) in [
            format!("name: a\nitems: 3\nfoods: [{{food: {food}, count: 5}}]\n"),
            format!("name: b\nitems: 8\nfoods: [{{food: {food}, count: 2}}]\n"),
            format!("name: c\nitems: 4\nfoods: [{{food: {food}, count: 2}}, {{food: {food}}}]\n"),
            format!("name: d\nfoods: [{{food: {food}}}]\n"),
        ]
        .iter()
        .enumerate()
        {
            let f = dir.join(format!("p{i}.yaml"));
            std::fs::write(&f, text).unwrap();
            files.push(f);
        }
        assert!(files.len() > 4);
        for f in &files {
            let plate = Plate::load(f, &catalog).unwrap();
            for items in [None, Some(1), Some(12)] {
                let mut p = plate.clone();
                p.items = items.or(p.items);
                let drawn = p.draw_foods(10, &mut Rng::new(3)).len();
                assert_eq!(p.item_count(10), drawn, "{}", f.display());
                assert_eq!(
                    item_count_of_file(f, items, 10).unwrap(),
                    drawn,
                    "{} items {items:?}",
                    f.display()
                );
            }
        }
        let missing = dir.join("missing.yaml");
        let e = item_count_of_file(&missing, None, 10).unwrap_err();
        assert!(e.to_string().contains("missing.yaml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
