//! Tine-food contact: the force each tine feels as it presses into an item.
//!
//! Why this shape of model: the probe's 26 ms window is what the classifier sees, so the
//! rising edge matters more than anything else. Force grows with depth through a surface
//! layer and then the core (N/mm for the whole fork, shared by the tines); once a tine's
//! share exceeds its share of the pierce force the skin gives way and the force falls to a
//! cutting level. A tine that reaches the plate through a thin slice meets the plate's
//! stiffness (plus arm compliance), which is why a thin banana slice reads "hard"; an
//! unpierced item squashed flat stiffens the same way. A floret's head is a thick soft
//! layer over a stiff core, which is why it reads "soft" though it wants a vertical skewer.

use crate::catalog::Food;
use crate::geometry::ItemGeom;

/// Number of tines on the fork.
pub const TINES: usize = 4;
/// Tine offsets across the fork (fork-frame y), m.
pub const TINE_OFFSETS: [f64; TINES] = [-0.0075, -0.0025, 0.0025, 0.0075];
/// Tine length, m.
pub const TINE_LENGTH: f64 = 0.025;

/// Per-tine memory of the skin state inside one item.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TineState {
    pub pierced: bool,
    /// Depth (mm) at which the skin gave way, and the force (per tine, N) it took.
    pub pierce_depth_mm: f64,
    pub pierce_force: f64,
    /// Deepest penetration reached, mm.
    pub max_depth_mm: f64,
}

/// Elastic force for the whole fork at depth `d_mm` below the item's top.
pub fn elastic_force(food: &Food, layer_weight: f64, d_mm: f64) -> f64 {
    let layer = food.layer_mm * layer_weight;
    if layer <= 0.0 {
        return food.stiffness_core * d_mm;
    }
    food.stiffness_surface * d_mm.min(layer) + food.stiffness_core * (d_mm - layer).max(0.0)
}

/// Where a tine tip is relative to an item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipInItem {
    /// Item-frame footprint coordinates, m.
    pub u: f64,
    pub v: f64,
    /// Penetration below the item's top surface, mm (negative = above).
    pub d_mm: f64,
    /// Item thickness at (u, v), mm.
    pub h_mm: f64,
}

/// Force on one tine (N, pushing the fork up) at `tip`; `plate_k` is the plate stiffness
/// (N/mm, whole fork). Updates the tine's skin state; returns 0 and resets the state when
/// the tine is out of the item.
pub fn tine_force(
    food: &Food,
    geom: &ItemGeom,
    tip: TipInItem,
    plate_k: f64,
    st: &mut TineState,
) -> f64 {
    let TipInItem { u, v, d_mm, h_mm } = tip;
    if d_mm <= 0.0 {
        if d_mm < -0.5 {
            *st = TineState::default();
        }
        return 0.0;
    }
    let share = 1.0 / TINES as f64;
    st.max_depth_mm = st.max_depth_mm.max(d_mm);
    let lw = geom.layer_weight(u, v);
    if !st.pierced {
        let mut f = elastic_force(food, lw, d_mm) * share;
        // An unpierced item squashed towards the plate stiffens sharply.
        let squash = d_mm - 0.85 * h_mm;
        if squash > 0.0 {
            f += plate_k * share * squash;
        }
        if f > food.pierce_force_n * share {
            st.pierced = true;
            st.pierce_depth_mm = d_mm;
            st.pierce_force = f;
        }
        f
    } else {
        let cut = 0.4 * food.pierce_force_n * share;
        let past = (d_mm - st.pierce_depth_mm).max(0.0);
        let friction = 0.03 * food.stiffness_surface * share * past;
        cut + friction + (st.pierce_force - cut).max(0.0) * (-past / 0.6).exp()
    }
}
