mod common;
use common::*;
use tines_sim::catalog::FoodSet;
use tines_sim::outcome::{effective_rates, sample_outcome};
use tines_sim::rng::Rng;
use tines_sim::{AttemptFeatures, FailureMode, Outcome, Primitive};

#[test]
fn sampled_rates_match_catalog_for_every_food_and_primitive() {
    let cat = catalog();
    let n = 2000;
    for food in &cat.foods {
        for prim in [Primitive::Vertical, Primitive::Angled] {
            let mut rng = Rng::stream(42, &format!("{}-{prim:?}", food.name));
            let mut counts = [0usize; 6];
            for _ in 0..n {
                let k = match sample_outcome(food, &AttemptFeatures::ideal(prim), &mut rng) {
                    Outcome::Success => 0,
                    Outcome::Failure(FailureMode::Miss) => 1,
                    Outcome::Failure(FailureMode::Slip) => 2,
                    Outcome::Failure(FailureMode::Unstable) => 3,
                    Outcome::Failure(FailureMode::Damage) => 4,
                    Outcome::Failure(FailureMode::FailToPierce) => 5,
                };
                counts[k] += 1;
            }
            let r = food.rates(prim);
            let want = [
                r.success,
                r.miss,
                r.slip,
                r.unstable,
                r.damage,
                r.fail_to_pierce,
            ];
            for k in 0..6 {
                let got = counts[k] as f64 / n as f64;
                assert!(
                    (got - want[k]).abs() <= 0.04,
                    "{} {prim:?} category {k}: {got} vs {}",
                    food.name,
                    want[k]
                );
            }
        }
        if food.set != FoodSet::Unseen {
            let other = if food.label == Primitive::Vertical {
                Primitive::Angled
            } else {
                Primitive::Vertical
            };
            assert!(
                food.rates(food.label).success >= food.rates(other).success + 0.2,
                "{}",
                food.name
            );
        }
    }
}

#[test]
fn modulation_by_geometry_and_sauce() {
    let cat = catalog();
    let f = cat.get("raw_carrot").unwrap();
    let ideal = AttemptFeatures::ideal(Primitive::Vertical);
    let base = effective_rates(f, &ideal).success;
    let off = effective_rates(
        f,
        &AttemptFeatures {
            lateral_error: 0.8,
            ..ideal
        },
    )
    .success;
    let two = effective_rates(
        f,
        &AttemptFeatures {
            tines_inserted: 2,
            ..ideal
        },
    )
    .success;
    let sauce = effective_rates(
        f,
        &AttemptFeatures {
            extra_slip: cat.modifiers["sauce"].slip_rate,
            ..ideal
        },
    );
    assert!(off < base - 0.2 && two < base && sauce.success < base && sauce.slip > f.vertical.slip);
    let one = effective_rates(
        f,
        &AttemptFeatures {
            tines_inserted: 1,
            ..ideal
        },
    );
    assert_eq!(one.success, 0.0);
    let none = effective_rates(
        f,
        &AttemptFeatures {
            tines_inserted: 0,
            pressed: true,
            ..ideal
        },
    );
    assert_eq!(none.fail_to_pierce, 1.0);
    for r in [
        effective_rates(
            f,
            &AttemptFeatures {
                lateral_error: 0.5,
                tines_inserted: 2,
                extra_slip: 0.2,
                ..ideal
            },
        ),
        sauce,
    ] {
        assert!((r.sum() - 1.0).abs() < 1e-9);
    }
    // Angled fails to pierce hard items more; vertical damages fragile ones more.
    assert!(f.angled.fail_to_pierce > f.vertical.fail_to_pierce);
    let d = cat.get("dumpling").unwrap();
    assert!(d.vertical.damage > d.angled.damage && d.vertical.damage > 0.3);
    assert!(cat.get("snow_pea").unwrap().vertical.fail_to_pierce > 0.15);
}
