//! The acquisition outcome model.
//!
//! Why sampled rates instead of simulated tissue mechanics: whether a banana slice stays on
//! a fork through a scoop depends on fibres, juice and luck that no small sim can model
//! credibly. What matters for evaluating a policy is that the *right* primitive is more
//! likely to succeed, that near misses and sauces hurt, and that the numbers are written
//! down and reviewable: the catalog lists per-(food, primitive) rates for a well-centred
//! fork, and this module only modulates them by what the physics measured in the attempt
//! (how many tines went in, how far off-centre, plate modifiers).

use crate::catalog::{Food, Primitive, Rates};
use crate::rng::Rng;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum FailureMode {
    /// Fewer than two tines entered the item.
    Miss,
    /// Skewered but slipped off / dropped within 5 s of the scoop.
    Slip,
    /// Hanging on the fork in a way that would not survive transfer.
    Unstable,
    /// Broken, squashed or torn; stays on the plate.
    Damage,
    /// The tines did not get through the skin.
    FailToPierce,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Success,
    Failure(FailureMode),
}

/// What the physics measured about one attempt.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttemptFeatures {
    /// Primitive inferred from the fork pitch during insertion.
    pub primitive: Primitive,
    pub tines_inserted: u8,
    /// Tine-midpoint offset from the item centre over the item's half width (0 = centred).
    pub lateral_error: f64,
    /// The fork pressed on the item (or the plate) hard enough to count as a try.
    pub pressed: bool,
    /// Extra slip probability from a plate modifier (sauce, oil).
    pub extra_slip: f64,
}

impl AttemptFeatures {
    /// A well-centred four-tine insertion with no modifier: the catalog's rates apply as is.
    pub fn ideal(primitive: Primitive) -> Self {
        AttemptFeatures {
            primitive,
            tines_inserted: 4,
            lateral_error: 0.0,
            pressed: true,
            extra_slip: 0.0,
        }
    }
}

/// Rates after modulation by the attempt's features (sum to 1).
pub fn effective_rates(food: &Food, f: &AttemptFeatures) -> Rates {
    if f.tines_inserted == 0 {
        let mut r = Rates {
            success: 0.0,
            miss: 0.0,
            slip: 0.0,
            unstable: 0.0,
            damage: 0.0,
            fail_to_pierce: 0.0,
        };
        if f.pressed {
            r.fail_to_pierce = 1.0;
        } else {
            r.miss = 1.0;
        }
        return r;
    }
    if f.tines_inserted == 1 {
        return Rates {
            success: 0.0,
            miss: 0.7,
            slip: 0.0,
            unstable: 0.3,
            damage: 0.0,
            fail_to_pierce: 0.0,
        };
    }
    let mut r = *food.rates(f.primitive);
    // Off-centre insertions leave less material around the tines.
    let e = f.lateral_error.clamp(0.0, 1.0);
    let lost = r.success * 0.6 * e * e;
    r.success -= lost;
    r.miss += lost * 0.5;
    r.unstable += lost * 0.5;
    if f.tines_inserted == 2 {
        let lost = r.success * 0.15;
        r.success -= lost;
        r.unstable += lost;
    }
    let slip = r.success * f.extra_slip.clamp(0.0, 1.0);
    r.success -= slip;
    r.slip += slip;
    r
}

/// Draws the outcome of one attempt.
pub fn sample_outcome(food: &Food, f: &AttemptFeatures, rng: &mut Rng) -> Outcome {
    let r = effective_rates(food, f);
    let w = [
        r.success,
        r.miss,
        r.slip,
        r.unstable,
        r.damage,
        r.fail_to_pierce,
    ];
    match rng.weighted(&w) {
        0 => Outcome::Success,
        1 => Outcome::Failure(FailureMode::Miss),
        2 => Outcome::Failure(FailureMode::Slip),
        3 => Outcome::Failure(FailureMode::Unstable),
        4 => Outcome::Failure(FailureMode::Damage),
        _ => Outcome::Failure(FailureMode::FailToPierce),
    }
}
