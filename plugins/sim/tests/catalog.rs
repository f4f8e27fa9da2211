mod common;
use common::*;
use tines_sim::{Catalog, Plate, Primitive};

/// The paper's foods labelled for vertical skewering.
const PAPER_VERTICAL: &[&str] = &[
    "raw_carrot",
    "raw_broccoli",
    "raw_zucchini",
    "raw_butternut_squash",
    "grape",
    "cheddar",
    "celery",
];

/// The paper's foods labelled for angled skewering.
const PAPER_ANGLED: &[&str] = &[
    "banana",
    "kiwi",
    "ripe_mango",
    "boiled_carrot",
    "boiled_broccoli",
    "boiled_zucchini",
    "boiled_butternut_squash",
    "avocado",
    "mozzarella",
];

/// The other foods the catalog must hold.
const REQUIRED_OTHERS: &[&str] = &[
    "pineapple",
    "mango",
    "dragonfruit",
    "cantaloupe",
    "honeydew",
    "pear",
    "pasta",
    "dumpling",
    "boiled_yam",
    "raw_yam",
    "boiled_sweet_potato",
    "raw_sweet_potato",
    "ice_cream_mochi",
    "snow_pea",
    "canned_peach",
    "firm_tofu",
    "silken_tofu",
    "frozen_mango",
    "frozen_pineapple",
    "frozen_strawberry",
    "raw_cucumber",
];

#[test]
fn catalog_covers_required_foods_with_paper_labels() {
    let cat = catalog();
    for name in PAPER_VERTICAL
        .iter()
        .chain(PAPER_ANGLED)
        .chain(REQUIRED_OTHERS)
    {
        assert!(cat.get(name).is_some(), "missing {name}");
    }
    for n in PAPER_VERTICAL {
        assert_eq!(cat.get(n).unwrap().label, Primitive::Vertical, "{n}");
    }
    for n in PAPER_ANGLED {
        assert_eq!(cat.get(n).unwrap().label, Primitive::Angled, "{n}");
    }
    assert!(cat.modifiers.contains_key("sauce") && cat.modifiers.contains_key("oil"));
    // Look-alikes differ only slightly in appearance.
    let (a, b) = (
        cat.get("firm_tofu").unwrap(),
        cat.get("silken_tofu").unwrap(),
    );
    assert_eq!(a.rgb, b.rgb);
    assert!(a.stiffness_surface > 5.0 * b.stiffness_surface);
    for (raw, boiled) in [
        ("raw_carrot", "boiled_carrot"),
        ("raw_butternut_squash", "boiled_butternut_squash"),
        ("raw_zucchini", "boiled_zucchini"),
    ] {
        let (r, bo) = (cat.get(raw).unwrap(), cat.get(boiled).unwrap());
        let d: f64 = (0..3).map(|i| (r.rgb[i] - bo.rgb[i]).abs()).sum();
        assert!(d < 40.0, "{raw}/{boiled} colour differs by {d}");
        assert!(r.shape == bo.shape);
    }
    // Plate 3's raw and boiled squash look alike (vision-only fails there, Sec. 5): mean
    // colours within about two items' own colour spread, sheen within 0.12.
    let (r, bo) = (
        cat.get("raw_butternut_squash").unwrap(),
        cat.get("boiled_butternut_squash").unwrap(),
    );
    let d: f64 = (0..3).map(|i| (r.rgb[i] - bo.rgb[i]).abs()).sum();
    assert!(
        d <= 2.0 * r.colour_variation,
        "squash colours differ by {d}"
    );
    assert!((r.sheen - bo.sheen).abs() <= 0.12);
    assert!(r.stiffness_surface > 5.0 * bo.stiffness_surface);
    // Boiled from the outside in: a soft outside over a middle firmer than the outside
    // and softer than raw (plate 3's haptic ambiguity), the outside's depth varying.
    assert!(bo.stiffness_core > 3.0 * bo.stiffness_surface);
    assert!(bo.stiffness_core < 0.75 * r.stiffness_surface);
    assert!(bo.layer_mm > 0.0 && bo.layer_variation > bo.stiffness_variation);
    // Cooked broccoli is a little brighter and glossier than raw, but raw florets vary in
    // colour enough that many look cooked (plate 4's visual look-alikes); same shape.
    let (r, bo) = (
        cat.get("raw_broccoli").unwrap(),
        cat.get("boiled_broccoli").unwrap(),
    );
    assert!(bo.rgb[1] > r.rgb[1] && bo.sheen > r.sheen);
    assert!(bo.rgb[1] - r.rgb[1] < r.colour_variation);
    assert!(r.shape == bo.shape);
}

#[test]
fn every_plate_file_loads_with_ten_items_by_default() {
    let cat = catalog();
    let dir = root().join("config/plates");
    // The shipped plates and those in subfolders (the fresh plates of config/plates/fresh).
    let yaml_in = |d: &std::path::Path| -> Vec<std::path::PathBuf> {
        std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
            .collect()
    };
    let mut names = yaml_in(&dir);
    for sub in std::fs::read_dir(&dir).unwrap() {
        let sub = sub.unwrap().path();
        if sub.is_dir() {
            names.extend(yaml_in(&sub));
        }
    }
    names.sort();
    assert!(
        names
            .iter()
            .any(|p| p.file_stem().unwrap() == "fresh_thin_banana"),
        "fresh plates: {names:?}"
    );
    let expected = [
        "plate1",
        "plate2",
        "plate3",
        "plate4",
        "plate5",
        "plate6",
        "frozen_fruit",
        "sauteed",
        "sauteed_soy",
    ];
    for e in expected {
        assert!(
            names.iter().any(|p| p.file_stem().unwrap() == e),
            "missing plate {e}"
        );
    }
    for p in names {
        let plate = Plate::load(&p, &cat).unwrap_or_else(|e| panic!("{e}"));
        let w = tines_sim::World::new(&cat, &plate, 1, tines_sim::SimConfig::default());
        let n = w.annotator().items().len();
        assert_eq!(n, plate.items.unwrap_or(10), "{}", p.display());
    }
    let p1 = plate("plate1", &cat);
    let w = tines_sim::World::new(&cat, &p1, 7, tines_sim::SimConfig::default());
    let foods: std::collections::BTreeSet<String> =
        w.annotator().items().into_iter().map(|i| i.food).collect();
    for f in [
        "banana",
        "raw_broccoli",
        "raw_zucchini",
        "raw_carrot",
        "grape",
        "raw_cucumber",
    ] {
        assert!(foods.contains(f), "plate1 lacks {f}");
    }
    assert!(plate("sauteed_soy", &cat).modifier.is_some());
}

#[test]
fn items_do_not_interpenetrate_deeply() {
    let cat = catalog();
    for name in ["plate1", "plate4", "sauteed_soy"] {
        let p = plate(name, &cat);
        for seed in 0..5 {
            let w = tines_sim::World::new(&cat, &p, seed, tines_sim::SimConfig::default());
            let items = w.annotator().items();
            let c = w.config().plate_center;
            for (i, a) in items.iter().enumerate() {
                let ra = a.size_m[0].max(a.size_m[1]) / 2.0;
                let dc = ((a.position[0] - c[0]).powi(2) + (a.position[1] - c[1]).powi(2)).sqrt();
                assert!(
                    dc < w.config().plate_radius_m + 0.01,
                    "{name} item off the plate"
                );
                for b in &items[i + 1..] {
                    let rb = b.size_m[0].max(b.size_m[1]) / 2.0;
                    let d = ((a.position[0] - b.position[0]).powi(2)
                        + (a.position[1] - b.position[1]).powi(2))
                    .sqrt();
                    assert!(
                        d > 0.5 * (ra + rb),
                        "{name} seed {seed}: items {} and {} too deep",
                        a.id,
                        b.id
                    );
                }
            }
        }
    }
}

#[test]
fn malformed_catalog_reports_line_and_column() {
    let text = "foods:\n  - name: x\n    set: train_hard\n    shape: blob\n";
    let e = Catalog::from_yaml_str(text, "bad.yaml").unwrap_err();
    assert_eq!(e.file, "bad.yaml");
    assert_eq!(e.line, 4, "{e}");
    assert!(e.column > 0);
    let s = e.to_string();
    assert!(s.starts_with("bad.yaml:4:"), "{s}");
    assert!(s.contains("blob") || s.contains("variant"), "{s}");

    let unknown = "foods: []\nmodifiers: {}\nextra: 1\n";
    let e = Catalog::from_yaml_str(unknown, "u.yaml").unwrap_err();
    assert_eq!(e.line, 3, "{e}");

    // Rates that do not sum to one point at the offending map.
    let good = std::fs::read_to_string(root().join("config/foods.yaml")).unwrap();
    let bad = good.replacen(
        "vertical: {success: 0.88, miss: 0.02, slip: 0.04",
        "vertical: {success: 0.98, miss: 0.02, slip: 0.04",
        1,
    );
    let line = bad
        .lines()
        .position(|l| l.contains("success: 0.98"))
        .unwrap() as u64
        + 1;
    let e = Catalog::from_yaml_str(&bad, "foods.yaml").unwrap_err();
    assert_eq!(e.line, line, "{e}");
    assert!(e.message.contains("sum to 1"));

    let cat = catalog();
    let e =
        Plate::from_yaml_str("name: p\nfoods:\n  - {food: unicorn}\n", "p.yaml", &cat).unwrap_err();
    assert_eq!(e.line, 3, "{e}");
    assert!(e.message.contains("unicorn"));
}
