//! Tine-food contact: the force each tine feels as it presses into an item, through a
//! compliant fork.
//!
//! Why this shape of model: the probe's 26 ms window is what the classifier sees, so the
//! rising edge matters more than anything else. Force grows with depth through a surface
//! layer and then the core (N/mm for the whole fork, shared by the tines); once a tine's
//! share exceeds its share of the pierce force the skin gives way and the force falls to a
//! cutting level. A tine that reaches the plate through a thin slice meets the plate's
//! stiffness, which is why a thin banana slice reads "hard" (paper, Sec. 4.1: "the fork can
//! easily penetrate a thin banana slice and touch the plate during probing, yielding high
//! contact readings"); an unpierced item squashed flat stiffens the same way. A floret's
//! head is a soft layer over a stiff core whose thickness varies over the head, which is
//! why a head reads "soft" where the florets are deep though it wants a vertical skewer
//! (Sec. 4.1: broccoli "may yield low contact readings if the fork comes in contact at the
//! head instead of the stem").
//!
//! The fork, its 3-D-printed mount and the arm's controller are a spring in series with
//! all of this (`SimConfig::fork_stiffness_n_per_mm`): the tines lag the commanded pose by
//! the total force over that stiffness. [`solve_deflection`] finds that lag each physics
//! step, so stiff foods and the plate all read with a slope no steeper than the fork's and
//! a hard cube and a bottomed-out banana slice look alike to the sensor.

use crate::catalog::Food;
use crate::rng::Rng;

/// Number of tines on the fork.
pub const TINES: usize = 4;
/// Tine offsets across the fork (fork-frame y), m.
pub const TINE_OFFSETS: [f64; TINES] = [-0.0075, -0.0025, 0.0025, 0.0075];
/// Tine length, m.
pub const TINE_LENGTH: f64 = 0.025;
/// Per-tine share of the whole-fork stiffnesses and forces.
const SHARE: f64 = 1.0 / TINES as f64;

/// Per-tine memory of the skin state inside one item.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TineState {
    pub pierced: bool,
    /// Food-side depth (mm) at which the skin gave way, and the force (per tine, N) it took.
    pub pierce_depth_mm: f64,
    pub pierce_force: f64,
    /// Deepest food-side penetration reached, mm.
    pub max_depth_mm: f64,
}

/// One item's mechanical parameters: the catalog's values times this item's own draw
/// (no two banana slices or squash cubes are equally ripe or equally cooked).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ItemPhysics {
    /// N/mm, whole fork, of the outer layer and of the core below it.
    pub k_surface: f64,
    pub k_core: f64,
    /// Outer layer thickness, mm (scaled per point by [`crate::geometry::ItemGeom::layer_scale`]).
    pub layer_mm: f64,
    /// Whole-fork force at which the skin gives way, N.
    pub pierce_n: f64,
}

impl ItemPhysics {
    /// The catalog's mean values.
    pub fn nominal(food: &Food) -> Self {
        ItemPhysics {
            k_surface: food.stiffness_surface,
            k_core: food.stiffness_core,
            layer_mm: food.layer_mm,
            pierce_n: food.pierce_force_n,
        }
    }

    /// One item's draw: stiffness and pierce force share a log-normal factor of relative
    /// sd `food.stiffness_variation`; the layer thickness gets its own.
    pub fn draw(food: &Food, rng: &mut Rng) -> Self {
        let n = Self::nominal(food);
        let sd = food.stiffness_variation.max(0.0);
        let k = (sd * rng.gaussian()).clamp(-2.5 * sd, 2.5 * sd).exp();
        let core = (0.5 * sd * rng.gaussian()).exp();
        let lsd = food.layer_variation.max(0.0);
        let layer = (lsd * rng.gaussian()).clamp(-2.5 * lsd, 2.5 * lsd).exp();
        ItemPhysics {
            k_surface: n.k_surface * k,
            k_core: n.k_core * k * core,
            layer_mm: n.layer_mm * layer,
            pierce_n: n.pierce_n * k.powf(0.8),
        }
    }
}

/// Elastic force for the whole fork at food-side depth `d_mm` below the item's top, where
/// the outer layer is `layer_mm` thick.
pub fn elastic_force(phys: &ItemPhysics, layer_mm: f64, d_mm: f64) -> f64 {
    if layer_mm <= 0.0 {
        return phys.k_core * d_mm;
    }
    phys.k_surface * d_mm.min(layer_mm) + phys.k_core * (d_mm - layer_mm).max(0.0)
}

/// Extra resistance (N, one tine) of a core firmer than the outer layer once the tine has
/// cut through the layer: tissue resists a cut in proportion to its firmness, so a boiled
/// cube whose heat did not reach the middle, or a firm centre under a soft shell, reads
/// firmer as soon as the tines reach it. It grows with the depth past the layer like the
/// core's elastic response and levels off where the core would give way (its cutting force
/// scaled by the stiffness ratio); non-decreasing in `d_mm`. Zero for homogeneous foods.
pub fn core_resistance(phys: &ItemPhysics, layer_mm: f64, d_mm: f64) -> f64 {
    if layer_mm <= 0.0 || phys.k_core <= phys.k_surface || phys.k_surface <= 0.0 {
        return 0.0;
    }
    let past = (d_mm - layer_mm).max(0.0);
    let ratio = phys.k_core / phys.k_surface - 1.0;
    ((phys.k_core - phys.k_surface) * SHARE * past).min(0.4 * phys.pierce_n * SHARE * ratio)
}

/// One tine inside (or just above) one item at this physics step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TineContact {
    /// Index of the item in the world, and of the tine.
    pub item: usize,
    pub tine: usize,
    /// Item-frame footprint coordinates, m.
    pub u: f64,
    pub v: f64,
    /// Commanded penetration below the item's top, mm (before the fork's deflection).
    pub d_cmd_mm: f64,
    /// Item thickness at (u, v), mm.
    pub h_mm: f64,
    /// Outer layer thickness at (u, v), mm.
    pub layer_mm: f64,
}

/// Extra force (N, one tine) of the flesh trapped between a tine's tip and the plate once
/// the tip is within `confine_mm` of it, pierced or not: soft tissue is nearly incompressible, and a layer
/// thinner than the tip is wide cannot flow aside, so it stiffens towards the plate's own
/// stiffness as it thins (the thin-layer effect of indentation on a rigid substrate). It
/// grows as the square of how far the tip is inside that zone, reaching half the zone
/// depth times the plate's per-tine stiffness at the plate, and stays there below it
/// (where the plate itself takes over); non-decreasing in `d_mm`. This is why the fork
/// "can easily penetrate a thin banana slice and touch the plate during probing, yielding
/// high contact readings" (paper, Sec. 4.1): the plate is felt a tip's width early.
pub fn trapped_flesh(h_mm: f64, d_mm: f64, plate_k: f64, confine_mm: f64) -> f64 {
    if confine_mm <= 0.0 {
        return 0.0;
    }
    let inside = (d_mm - (h_mm - confine_mm)).clamp(0.0, confine_mm);
    plate_k * SHARE * inside * inside / (2.0 * confine_mm)
}

/// Force on one tine (N, pushing the fork up) at food-side depth `d_mm`, given the skin
/// state, without changing it. Non-decreasing in `d_mm`, so the deflection solve is
/// well posed. `confine_mm`: see [`trapped_flesh`].
pub fn tine_force_at(
    phys: &ItemPhysics,
    layer_mm: f64,
    h_mm: f64,
    d_mm: f64,
    plate_k: f64,
    confine_mm: f64,
    st: &TineState,
) -> f64 {
    if d_mm <= 0.0 {
        return 0.0;
    }
    if !st.pierced {
        let f = elastic_force(phys, layer_mm, d_mm) * SHARE;
        // An unpierced item squashed towards the plate stiffens sharply, and the flesh
        // under the tip is trapped against it.
        let squash = plate_k * SHARE * (d_mm - 0.85 * h_mm).max(0.0);
        f + squash.max(trapped_flesh(h_mm, d_mm, plate_k, confine_mm))
    } else {
        let cut = 0.4 * phys.pierce_n * SHARE;
        let past = (d_mm - st.pierce_depth_mm).max(0.0);
        let friction = 0.03 * phys.k_surface * SHARE * past;
        // The skin's resistance fades over the first ~0.6 mm past the pierce point; it is
        // a function of how far the tine has already gone, so it never pulls the fork in.
        let gone = (st.max_depth_mm - st.pierce_depth_mm).max(0.0);
        let fading = (st.pierce_force - cut).max(0.0) * (-gone / 0.6).exp();
        cut + friction
            + fading
            + core_resistance(phys, layer_mm, d_mm)
            + trapped_flesh(h_mm, d_mm, plate_k, confine_mm)
    }
}

/// Force on one tine at food-side depth `d_mm`, updating its skin state (pierce, deepest
/// point); resets the state once the tine is clearly out of the item.
pub fn tine_force(
    phys: &ItemPhysics,
    c: &TineContact,
    d_mm: f64,
    plate_k: f64,
    confine_mm: f64,
    st: &mut TineState,
) -> f64 {
    if d_mm <= 0.0 {
        if d_mm < -0.5 {
            *st = TineState::default();
        }
        return 0.0;
    }
    let f = tine_force_at(phys, c.layer_mm, c.h_mm, d_mm, plate_k, confine_mm, st);
    st.max_depth_mm = st.max_depth_mm.max(d_mm);
    if !st.pierced && f > phys.pierce_n * SHARE {
        st.pierced = true;
        st.pierce_depth_mm = d_mm;
        st.pierce_force = f;
    }
    f
}

/// Deflection of the compliant fork (mm, tines pushed back along the approach) at which
/// the fork's spring force `fork_k · δ` balances the contact force the tines feel at
/// `δ`. `force_at(δ)` must be non-increasing in `δ` (deeper contact never pushes less),
/// so the balance is unique and lies in [0, min(max_mm, force_at(0) / fork_k)]. Regula
/// falsi with the Illinois fix: the force is piecewise linear in δ, so a handful of steps
/// reach a tenth of a micrometre (the physics runs this every contact step).
pub fn solve_deflection(fork_k: f64, max_mm: f64, force_at: impl Fn(f64) -> f64) -> f64 {
    if fork_k <= 0.0 || !fork_k.is_finite() || max_mm <= 0.0 {
        return 0.0;
    }
    let f0 = force_at(0.0);
    if f0 <= 0.0 {
        return 0.0;
    }
    // g(δ) = fork_k·δ − F(δ): increasing, g(0) < 0 ≤ g(hi).
    let g = |d: f64| fork_k * d - force_at(d);
    let (mut lo, mut hi) = (0.0, max_mm.min(f0 / fork_k));
    let (mut glo, mut ghi) = (-f0, g(hi));
    if ghi <= 0.0 {
        return hi;
    }
    let mut side = 0i8;
    for _ in 0..40 {
        let mid = (lo * ghi - hi * glo) / (ghi - glo);
        let gm = g(mid);
        if gm.abs() < 1e-6 || hi - lo < 1e-4 {
            return mid;
        }
        if gm < 0.0 {
            lo = mid;
            glo = gm;
            if side == -1 {
                ghi *= 0.5;
            }
            side = -1;
        } else {
            hi = mid;
            ghi = gm;
            if side == 1 {
                glo *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_firm_core_resists_the_cut_and_levels_off() {
        let phys = ItemPhysics {
            k_surface: 0.6,
            k_core: 4.0,
            layer_mm: 3.0,
            pierce_n: 1.8,
        };
        assert_eq!(core_resistance(&phys, 3.0, 2.9), 0.0);
        let mut last = 0.0;
        for i in 0..100 {
            let f = core_resistance(&phys, 3.0, 3.0 + i as f64 * 0.1);
            assert!(f >= last);
            last = f;
        }
        let cap = 0.4 * 1.8 * SHARE * (4.0 / 0.6 - 1.0);
        assert!((last - cap).abs() < 1e-12, "{last} vs {cap}");
        let homogeneous = ItemPhysics {
            k_core: 0.6,
            ..phys
        };
        assert_eq!(core_resistance(&homogeneous, 3.0, 8.0), 0.0);
        assert_eq!(core_resistance(&phys, 0.0, 8.0), 0.0);
    }

    #[test]
    fn trapped_flesh_rises_smoothly_to_the_plate_and_holds() {
        // 20 N/mm plate, 2 mm zone, 3 mm slice: nothing above 1 mm deep, then a square
        // rise to half the zone times the per-tine plate stiffness at the plate.
        let f = |d: f64| trapped_flesh(3.0, d, 20.0, 2.0);
        assert_eq!(f(0.5), 0.0);
        assert_eq!(f(1.0), 0.0);
        assert!((f(2.0) - 20.0 * SHARE * 0.25).abs() < 1e-12, "{}", f(2.0));
        assert!((f(3.0) - 20.0 * SHARE).abs() < 1e-12, "{}", f(3.0));
        assert_eq!(f(3.0), f(4.0));
        let mut last = 0.0;
        for i in 0..400 {
            let v = f(i as f64 * 0.01);
            assert!(v >= last);
            last = v;
        }
        assert_eq!(trapped_flesh(3.0, 2.9, 20.0, 0.0), 0.0);
        // Unpierced or pierced, a tine near the plate feels it.
        let phys = ItemPhysics {
            k_surface: 0.25,
            k_core: 0.25,
            layer_mm: 0.0,
            pierce_n: 0.6,
        };
        let pierced = TineState {
            pierced: true,
            pierce_depth_mm: 1.0,
            pierce_force: 0.15,
            max_depth_mm: 2.5,
        };
        let (free, near) = (TineState::default(), 2.5);
        for st in [free, pierced] {
            let with = tine_force_at(&phys, 0.0, 3.0, near, 20.0, 2.0, &st);
            let without = tine_force_at(&phys, 0.0, 3.0, near, 20.0, 0.0, &st);
            assert!(with > without + 1.0, "{st:?}: {with} vs {without}");
        }
    }

    #[test]
    fn deflection_balances_the_spring() {
        // Linear contact k_c = 8 N/mm entered 3 mm (commanded), fork 4 N/mm in series:
        // δ = k_c·3 / (k_c + k_f) = 2 mm, force 8 N.
        let d = solve_deflection(4.0, 3.0, |d| 8.0 * (3.0 - d).max(0.0));
        assert!((d - 2.0).abs() < 1e-4, "{d}");
        // Piecewise: a soft layer then a stiff core, and a rigid fork gives no deflection.
        let f = |d: f64| {
            let x = (5.0 - d).max(0.0);
            0.3 * x.min(2.0) + 9.0 * (x - 2.0).max(0.0)
        };
        let d = solve_deflection(4.0, 5.0, f);
        assert!(
            (4.0 * d - f(d)).abs() < 1e-3,
            "{d}: {} vs {}",
            4.0 * d,
            f(d)
        );
        assert_eq!(solve_deflection(0.0, 5.0, f), 0.0);
        assert_eq!(solve_deflection(4.0, 5.0, |_| 0.0), 0.0);
    }
}
