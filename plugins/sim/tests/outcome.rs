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

/// Wilson score interval for `k` successes in `n` at z (two-sided).
fn wilson(k: usize, n: usize, z: f64) -> (f64, f64) {
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    (c - h, c + h)
}

#[test]
fn a_wrong_primitive_fails_the_way_the_paper_describes_at_calibrated_rates() {
    // Sec. 5: a vertical skewer into soft food damages it or lets it slip off; an angled
    // one into hard food fails to pierce or leaves it unstable on the fork. 400 draws per
    // food: the catalog's wrong-primitive success must lie inside the 99.9% Wilson
    // interval of what the sampler produced, stay at or under 0.15 for every training
    // food, and those modes must make up most failures.
    let cat = catalog();
    let n = 400;
    for food in cat.foods.iter().filter(|f| f.set != FoodSet::Unseen) {
        let wrong = match food.label {
            Primitive::Vertical => Primitive::Angled,
            Primitive::Angled => Primitive::Vertical,
        };
        let mut rng = Rng::stream(7, &format!("wrong-{}", food.name));
        let (mut ok, mut paper_modes, mut failures) = (0, 0, 0);
        for _ in 0..n {
            match sample_outcome(food, &AttemptFeatures::ideal(wrong), &mut rng) {
                Outcome::Success => ok += 1,
                Outcome::Failure(m) => {
                    failures += 1;
                    let expected = match wrong {
                        Primitive::Vertical => {
                            matches!(m, FailureMode::Damage | FailureMode::Slip)
                        }
                        Primitive::Angled => {
                            matches!(m, FailureMode::FailToPierce | FailureMode::Unstable)
                        }
                    };
                    paper_modes += usize::from(expected);
                }
            }
        }
        let (lo, hi) = wilson(ok, n, 3.29);
        let want = food.rates(wrong).success;
        assert!(
            lo <= want && want <= hi,
            "{} {wrong:?}: catalog {want}, sampled {ok}/{n} [{lo:.3}, {hi:.3}]",
            food.name
        );
        assert!(
            want <= 0.15,
            "{}: a wrong primitive succeeds {want}",
            food.name
        );
        assert!(
            paper_modes * 10 >= failures * 6,
            "{} {wrong:?}: only {paper_modes}/{failures} failures in the paper's modes",
            food.name
        );
    }
}

#[test]
fn a_never_right_policy_clears_little_of_any_paper_plate() {
    // The check: with the old table a policy that always picks the wrong primitive
    // got 37% on plate 4. Expected per-attempt success of such a policy, from the catalog
    // and each plate's food mix, must stay under 0.2 on each of the paper's six plates.
    let cat = catalog();
    for p in ["plate1", "plate2", "plate3", "plate4", "plate5", "plate6"] {
        let plate = plate(p, &cat);
        let mut rng = Rng::stream(3, p);
        let mut total = 0.0;
        let draws = 50;
        for _ in 0..draws {
            let foods = plate.draw_foods(10, &mut rng);
            for &fi in &foods {
                let f = &cat.foods[fi];
                let wrong = match f.label {
                    Primitive::Vertical => Primitive::Angled,
                    Primitive::Angled => Primitive::Vertical,
                };
                total += f.rates(wrong).success / foods.len() as f64;
            }
        }
        let mean = total / draws as f64;
        assert!(
            mean < 0.2,
            "{p}: never-right policy expects {mean:.3} per attempt"
        );
    }
}
