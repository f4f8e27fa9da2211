//! The food catalog (`config/foods.yaml`).
//!
//! Why a data file: every physical and visual property of a food, and the acquisition
//! rates the outcome model draws from, must be reviewable and tunable by people who know
//! the food, without touching code. Loading is strict (`deny_unknown_fields`) and every
//! error names file, line and column, because a typo in a stiffness silently falling
//! back to a default would quietly change what the haptic classifier learns.

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// Shape families the geometry and renderer know how to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// Rounded lump (grape halves, mango chunks, mochi).
    Ellipsoid,
    /// Flat round slice (banana, zucchini, cucumber coins): flat top, rounded edge.
    Slab,
    /// Upright cylinder (a thick coin or pasta piece on its side reads as `stick`).
    Cylinder,
    /// Long piece lying on the plate (carrot / celery sticks, pasta).
    Stick,
    /// Diced cube with softened edges.
    Cube,
    /// Broccoli floret lying on its side: bumpy head (soft florets) plus a firm stem.
    Floret,
    /// Sphere resting on the plate (whole grape, frozen strawberry).
    Sphere,
    /// Flat elongated pod (snow pea).
    Pod,
    /// Lumpy chunk (dumpling, canned peach slice, frozen fruit).
    Irregular,
}

/// The primitive an annotator would choose (and the paper's class label).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Primitive {
    Vertical,
    Angled,
}

/// Which part of the paper's protocol a food belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FoodSet {
    TrainHard,
    TrainSoft,
    Unseen,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pattern {
    Smooth,
    Speckle,
    Stripes,
    Seeds,
    Florets,
    Fibrous,
    Mottled,
    Net,
}

/// Mean and standard deviation, millimetres.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct MeanSd(pub f64, pub f64);

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeMm {
    pub x: MeanSd,
    pub y: MeanSd,
    pub z: MeanSd,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Colour {
    pub rgb: [f64; 3],
    #[serde(default)]
    pub variation: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Texture {
    pub pattern: Pattern,
    pub scale_mm: f64,
    pub contrast: f64,
    #[serde(default)]
    pub sheen: f64,
    /// Secondary colour for the pattern (seeds, stripes); defaults to a darker base.
    #[serde(default)]
    pub accent: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stiffness {
    /// N/mm, whole fork, of the outer layer.
    pub surface: f64,
    /// N/mm below the layer (defaults to `surface`).
    #[serde(default)]
    pub core: Option<f64>,
    /// Thickness of the outer layer, mm (0 = homogeneous).
    #[serde(default)]
    pub layer_mm: f64,
    /// Relative sd of the per-item draw of stiffness and pierce force (log-normal; also
    /// used for the layer thickness). Default 0.15.
    #[serde(default = "default_stiffness_variation")]
    pub variation: f64,
    /// Relative sd of the per-item layer thickness when it varies more than the
    /// stiffness does (e.g. how far the heat got into a boiled cube). Default: `variation`.
    #[serde(default)]
    pub layer_variation: Option<f64>,
}

fn default_stiffness_variation() -> f64 {
    0.15
}

/// Probabilities of each result of one attempt with a well-centred fork.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    pub success: f64,
    #[serde(default)]
    pub miss: f64,
    #[serde(default)]
    pub slip: f64,
    #[serde(default)]
    pub unstable: f64,
    #[serde(default)]
    pub damage: f64,
    #[serde(default)]
    pub fail_to_pierce: f64,
}

impl Rates {
    pub fn sum(&self) -> f64 {
        self.success + self.miss + self.slip + self.unstable + self.damage + self.fail_to_pierce
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutcomesRaw {
    vertical: Spanned<Rates>,
    angled: Spanned<Rates>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FoodRaw {
    name: Spanned<String>,
    set: FoodSet,
    shape: Shape,
    size_mm: SizeMm,
    colour: Colour,
    texture: Texture,
    stiffness: Stiffness,
    pierce_force_n: f64,
    fragility: f64,
    slipperiness: f64,
    mass_g: f64,
    #[serde(default)]
    frozen: bool,
    #[serde(default)]
    slip_on_probe: f64,
    label: Primitive,
    outcomes: OutcomesRaw,
}

/// Optional per-plate surface modifier (sauce, oil).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Modifier {
    /// Added to each item's slipperiness (0-1).
    pub slipperiness: f64,
    /// Added to each item's sheen (0-1).
    pub sheen: f64,
    /// Colour multiplied into items (1 = unchanged).
    #[serde(default = "one3")]
    pub tint: [f64; 3],
    /// Extra slip probability per attempt.
    #[serde(default)]
    pub slip_rate: f64,
}

fn one3() -> [f64; 3] {
    [1.0; 3]
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CatalogRaw {
    foods: Vec<FoodRaw>,
    #[serde(default)]
    modifiers: BTreeMap<String, Modifier>,
}

/// One food type, as documented in the header of `config/foods.yaml`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Food {
    pub name: String,
    pub set: FoodSet,
    pub shape: Shape,
    pub size_mm: [[f64; 2]; 3],
    pub rgb: [f64; 3],
    pub colour_variation: f64,
    pub pattern: Pattern,
    pub texture_scale_mm: f64,
    pub texture_contrast: f64,
    pub sheen: f64,
    pub accent: [f64; 3],
    pub stiffness_surface: f64,
    pub stiffness_core: f64,
    pub layer_mm: f64,
    /// Relative sd of the per-item stiffness / pierce-force / layer draw.
    pub stiffness_variation: f64,
    /// Relative sd of the per-item layer thickness draw.
    pub layer_variation: f64,
    pub pierce_force_n: f64,
    pub fragility: f64,
    pub slipperiness: f64,
    pub mass_g: f64,
    pub frozen: bool,
    pub slip_on_probe: f64,
    pub label: Primitive,
    pub vertical: Rates,
    pub angled: Rates,
}

impl Food {
    pub fn rates(&self, p: Primitive) -> &Rates {
        match p {
            Primitive::Vertical => &self.vertical,
            Primitive::Angled => &self.angled,
        }
    }
}

impl PartialEq for MeanSd {
    fn eq(&self, o: &Self) -> bool {
        self.0 == o.0 && self.1 == o.1
    }
}

/// The loaded catalog.
#[derive(Clone, Debug)]
pub struct Catalog {
    pub foods: Vec<Food>,
    pub modifiers: BTreeMap<String, Modifier>,
}

/// A catalog or plate file that failed to load, located in its source.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub file: String,
    /// 1-based; 0 when unknown (e.g. the file could not be read).
    pub line: u64,
    pub column: u64,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    pub(crate) fn from_yaml(file: &str, e: &serde_saphyr::Error) -> Self {
        let (line, column) = e
            .location()
            .map(|l| (l.line(), l.column()))
            .unwrap_or((0, 0));
        // The library's Display may repeat the location and a snippet; keep the first line.
        let full = e.to_string();
        let message = full.lines().next().unwrap_or("invalid YAML").to_string();
        ConfigError {
            file: file.to_string(),
            line,
            column,
            message,
        }
    }

    pub(crate) fn at<T>(file: &str, s: &Spanned<T>, message: String) -> Self {
        ConfigError {
            file: file.to_string(),
            line: s.referenced.line(),
            column: s.referenced.column(),
            message,
        }
    }

    pub(crate) fn io(file: &str, e: std::io::Error) -> Self {
        ConfigError {
            file: file.to_string(),
            line: 0,
            column: 0,
            message: format!("cannot read: {e}"),
        }
    }
}

impl Catalog {
    pub fn load(path: impl AsRef<Path>) -> Result<Catalog, ConfigError> {
        let p = path.as_ref();
        let name = p.display().to_string();
        let text = std::fs::read_to_string(p).map_err(|e| ConfigError::io(&name, e))?;
        Catalog::from_yaml_str(&text, &name)
    }

    /// Parses catalog text; `file` is only used in error messages.
    pub fn from_yaml_str(text: &str, file: &str) -> Result<Catalog, ConfigError> {
        let raw: CatalogRaw =
            serde_saphyr::from_str(text).map_err(|e| ConfigError::from_yaml(file, &e))?;
        let mut foods = Vec::with_capacity(raw.foods.len());
        for f in raw.foods {
            if foods.iter().any(|g: &Food| g.name == f.name.value) {
                return Err(ConfigError::at(
                    file,
                    &f.name,
                    format!("duplicate food name `{}`", f.name.value),
                ));
            }
            for (which, r) in [
                ("vertical", &f.outcomes.vertical),
                ("angled", &f.outcomes.angled),
            ] {
                let s = r.value.sum();
                if (s - 1.0).abs() > 0.011 {
                    return Err(ConfigError::at(
                        file,
                        r,
                        format!(
                            "outcome rates of `{}` ({which}) must sum to 1, got {s:.3}",
                            f.name.value
                        ),
                    ));
                }
                let v = &r.value;
                if [
                    v.success,
                    v.miss,
                    v.slip,
                    v.unstable,
                    v.damage,
                    v.fail_to_pierce,
                ]
                .iter()
                .any(|x| *x < 0.0)
                {
                    return Err(ConfigError::at(
                        file,
                        r,
                        "outcome rates must be non-negative".into(),
                    ));
                }
            }
            let bad_num = |x: f64| !x.is_finite() || x < 0.0;
            if bad_num(f.stiffness.surface)
                || bad_num(f.stiffness.variation)
                || f.stiffness.variation > 1.0
                || f.stiffness
                    .layer_variation
                    .is_some_and(|v| bad_num(v) || v > 1.0)
                || bad_num(f.pierce_force_n)
                || bad_num(f.mass_g)
                || f.size_mm.z.0 <= 0.0
            {
                return Err(ConfigError::at(
                    file,
                    &f.name,
                    format!("`{}`: physical parameters must be positive", f.name.value),
                ));
            }
            let accent = f.texture.accent.unwrap_or([
                f.colour.rgb[0] * 0.6,
                f.colour.rgb[1] * 0.6,
                f.colour.rgb[2] * 0.6,
            ]);
            foods.push(Food {
                name: f.name.value.clone(),
                set: f.set,
                shape: f.shape,
                size_mm: [
                    [f.size_mm.x.0, f.size_mm.x.1],
                    [f.size_mm.y.0, f.size_mm.y.1],
                    [f.size_mm.z.0, f.size_mm.z.1],
                ],
                rgb: f.colour.rgb,
                colour_variation: f.colour.variation,
                pattern: f.texture.pattern,
                texture_scale_mm: f.texture.scale_mm.max(0.2),
                texture_contrast: f.texture.contrast,
                sheen: f.texture.sheen,
                accent,
                stiffness_surface: f.stiffness.surface,
                stiffness_core: f.stiffness.core.unwrap_or(f.stiffness.surface),
                layer_mm: f.stiffness.layer_mm,
                stiffness_variation: f.stiffness.variation,
                layer_variation: f.stiffness.layer_variation.unwrap_or(f.stiffness.variation),
                pierce_force_n: f.pierce_force_n,
                fragility: f.fragility,
                slipperiness: f.slipperiness,
                mass_g: f.mass_g,
                frozen: f.frozen,
                slip_on_probe: f.slip_on_probe,
                label: f.label,
                vertical: f.outcomes.vertical.value,
                angled: f.outcomes.angled.value,
            });
        }
        Ok(Catalog {
            foods,
            modifiers: raw.modifiers,
        })
    }

    pub fn get(&self, name: &str) -> Option<&Food> {
        self.foods.iter().find(|f| f.name == name)
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.foods.iter().position(|f| f.name == name)
    }
}
