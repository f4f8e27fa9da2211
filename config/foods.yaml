# tines food catalog: one entry per food type for the simulated feeding world (tines-sim).
#
# Fields (all required unless marked optional):
#   name            unique snake_case id used by plate files.
#   set             train_hard | train_soft | unseen  (the paper's training split, Sec. 3.5).
#   shape           ellipsoid | slab | cylinder | stick | cube | floret | sphere | pod | irregular
#                   (floret = head of soft florets plus a firm stem, lying on its side).
#   size_mm         {x, y, z}: [mean, sd] in mm per axis; x = length, y = width, z = height /
#                   thickness above the plate. Drawn per item, clipped at half the mean.
#   colour          rgb: mean [R, G, B] 0-255; variation: per-item sd of each channel (0-255 units).
#   texture         pattern: smooth | speckle | stripes | seeds | florets | fibrous | mottled | net;
#                   scale_mm: feature size in mm; contrast: 0-1 strength of the pattern;
#                   sheen: 0-1 specular strength (wet, oily or waxy surfaces);
#                   accent (optional): [R, G, B] pattern colour (seeds, stripes, floret stem);
#                   defaults to 0.6 x the base colour.
#   stiffness       surface: effective contact stiffness of the outer layer, N/mm for the whole
#                   fork (shared by its 4 tines); core (optional): N/mm below the layer
#                   (defaults to surface); layer_mm (optional, default 0): layer thickness in mm.
#                   A floret's layer exists only on its head, shallow where the head springs
#                   from the stem (0.2 x layer_mm) and deep at the crown's far end (1.2 x);
#                   its stem is core. variation (optional, default 0.15): relative sd of each
#                   item's own draw of stiffness and pierce force (log-normal, shared factor)
#                   and of its layer thickness: no two slices are equally ripe or cooked.
#                   layer_variation (optional, default = variation): relative sd of the
#                   layer thickness alone (how far the heat got into a boiled cube).
#                   Once a tine has cut through the layer, a core firmer than the layer
#                   still resists the cut in proportion to its firmness (up to where the
#                   core gives way: 0.4 x pierce force x (core / surface - 1)).
#   pierce_force_n  total force (N) at which the tines break the skin (each tine at its quarter
#                   share); after that the force falls to a cutting level of 0.4 x pierce force.
#   fragility       0-1, propensity to tear or break (drives the damage rates below).
#   slipperiness    0-1, how easily the item slides on or off the tines (drives slip rates).
#   mass_g          mass in grams (adds to the F/T reading while on the fork).
#   frozen          (optional, default false) frozen solid.
#   slip_on_probe   (optional, default 0) probability per contact that the fork skates on the
#                   item while probing (item slides 3-7 mm, force drops and jitters).
#   label           vertical | angled: the primitive an annotator chooses (hard -> vertical,
#                   soft -> angled), judged without skewering.
#   outcomes        vertical / angled: probabilities of each result of one attempt with a
#                   well-centred four-tine insertion: success, miss, slip, unstable, damage,
#                   fail_to_pierce (each 0-1, omitted = 0, must sum to 1).
#                   The sim lowers success for off-centre insertions (x (1 - 0.6 e^2), e =
#                   offset / half width), two-tine insertions (x 0.85) and plate modifiers
#                   (slip_rate); fewer than 2 tines in is a miss (or fail_to_pierce when pressed).
#                   Documented expectations, checked by the tests over 2000 draws per entry:
#                   each sampled rate within +-0.04 of the value here; for every training food
#                   the labelled primitive succeeds at least 0.2 more often than the other.
#
# How the paper's mechanisms arise here (Sundaresan et al., CoRL 2022; quotes from the paper):
#
#   The probe.  Sec. 3.3/4.2: the fork descends from APPROACH_HEIGHT until contact "without
#   actually skewering" and HapticVisualNet reads "the first 26 ms of contact" at 1 kHz. The
#   skills' Probe descends at 0.2 m/s (the paper's probe covers APPROACH_HEIGHT in one 20 Hz
#   control step) and keeps pressing, to 6 mm below the item's top or 10 N, while those 26
#   samples come in: 5 mm of travel inside the window. Contact runs through the fork, its
#   mount and the arm (SimConfig fork_stiffness_n_per_mm, 4 N/mm) in series with the food,
#   so no reading rises faster than the fork allows, and each tine has its own height
#   (tine_height_sd_mm) so onsets are staggered; the sensor adds noise, bias and drift.
#   Measured with `cargo run --release -p tines-sim --example probe_stats 30` (window peak,
#   median): hard training foods 3.3-10 N, soft ones 0.5-1.6 N.
#
#   Thin banana.  Sec. 4.1: "the fork can easily penetrate a thin banana slice and touch the
#   plate during probing, yielding high contact readings when an angled skewer is still
#   preferable". Slices are 5.5 +- 1.5 mm thick. Soft flesh is nearly incompressible, and
#   a layer thinner than a tine's tip is wide cannot flow aside: once a tip is within that
#   width of the plate (SimConfig tine_confinement_mm, 2 mm) the flesh trapped under it
#   stiffens towards the plate (contact::trapped_flesh, the thin-layer effect of
#   indentation on a rigid base), so the plate is felt a tip's width early. A slice under
#   about 3.6 mm reads from onset as a raw carrot does (past 1 N within 2-4 samples; without
#   the trapped flesh 6-13 samples of a soft plateau first, a shape a learned haptic model
#   tells from a hard item, which the temporal shifts of training, -3..3 samples, do not
#   hide); 4-5 mm slices plateau 3-8 samples, then rise to 4-10 N; slices thicker than the
#   6 mm press plus 2 mm read 0.3-0.6 N. Window peaks (`probe_stats 30`, its press 10 mm
#   deep): banana p10/p50/p90 2.3/6.1/10.1 N, 80% above 3 N (without: 0.6/2.5/9.3, 40%);
#   thin kiwi, boiled zucchini and snow peas read a little higher at p90 too. Nothing in
#   the world knows "banana": thickness, softness and the plate do it.
#
#   Broccoli.  Sec. 4.1: broccoli "may yield low contact readings if the fork comes in
#   contact at the head instead of the stem"; Sec. 5 (plate 4): Haptic misreads the head as
#   angled, "leading to frequent failures to pierce". Raw florets: a 9 mm crown layer
#   (0.8 N/mm: springy florets, softer than the stem) over an 8 N/mm core, the layer
#   thinning towards the stem; probed where the skewering point lands (the mask centroid,
#   a few mm into the head) about a quarter read above 3 N (core reached inside the
#   window) and the rest 1.7-3 N, where mozzarella, kiwi and boiled squash read. Boiled
#   florets are mushy throughout (0.12 N/mm crown over a 0.5 N/mm stem: 0.7-1.5 N), so a
#   raw crown reads firmer than a boiled one, but like soft food (see plate 4 below).
#
#   Look-alikes.  Sec. 1: "visual similarity but textural contrast (raw vs. boiled carrots
#   ...)"; Sec. 5 (plate 3): "Vis ... achieves lowest performance on Plate 3". Raw and
#   boiled butternut squash differ in mean colour by about two items' own spread (boiled a
#   shade deeper) and in sheen by 0.1 (a wet surface): a weak cue under the world's
#   lighting variation, so the image alone is near chance between them.
#
#   Why haptics alone fail on plate 3.  The paper's plate 3 holds squash "ranging from raw
#   ... to overcooked" (appendix, HapticVis predictions), and Sec. 4.1 says the haptic-only
#   model learns "a naive solution of mapping high magnitude contact events to vertical
#   skewering and low readings to angled skewer". Boiling cooks a cube from the outside
#   in: the outer flesh is soft on every boiled cube (and looks cooked), but how deep the
#   heat got varies from cube to cube, so many keep a firmer middle. Boiled squash here is
#   a soft 5.5 mm layer (0.6 N/mm, sd 45% from cube to cube: layer_variation) over a 4 N/mm
#   core, half as firm as raw: the tines cut the soft layer and, on the cubes whose layer
#   is thin (about a third), meet the firmer middle inside the 26 ms window and read
#   3-5 N, where grapes and broccoli stems read, foods that want a vertical skewer -
#   although the soft outside still tears or slips under a vertical skewer (the food's
#   outcome table). The force
#   alone cannot tell such a cube from a grape or a floret; the image can (it looks like
#   squash, and a raw cube reads 10 N), so only the fusion gets it right. Nothing reads
#   the food's name: the layer, the core and the cut do it.
#
#   Why vision alone fails on plate 4.  Table 1 marks plate 4 (broccoli florets) visually
#   "Similar", and Sec. 1 names within-class look-alikes as vision's weakness. Raw florets
#   vary in colour with variety and freshness (colour sd 20, from dark blue-green to the
#   bright green of blanched florets); boiled ones are the same shape, on average only a
#   shade brighter (6 units, colour sd 18) and a little glossier (sheen 0.14 vs 0.1), so
#   the image alone is near chance between a raw and a boiled floret, and the training set
#   holds both (train_a, train_b). Their haptics resolve them: a raw head reads 1.7-3.6 N,
#   a boiled floret 0.7-1.5 N, once the image says "a floret"; while the image resolves
#   what the force alone misreads (a raw head's 1.7-3 N is where soft food reads).
#
#   A wrong primitive.  Sec. 3.2: a soft item "favors an angled fork approach to prevent
#   slip, while a raw carrot favors a vertical approach for piercing"; Sec. 1: a boiled
#   carrot needs the angle "to avoid breakage or dropping", a raw one "a more forceful
#   vertical approach to pierce"; Sec. 5 (plate 3): mispredictions "miss/damage soft-boiled
#   squash, or fail to penetrate hard raw squash"; appendix: a mispredicted angled skewer
#   "succeeds but results in an unstable skewer". So the outcome tables below give a wrong
#   primitive 0.08-0.15 success on every training food, its failures mostly damage and
#   slip (vertical into soft) or fail_to_pierce and unstable (angled into hard); the right
#   one 0.80-0.88 for a well-centred fork.
#
# Calibration against the paper's Table 1 (items acquired / attempts). Per attempt, a
# method that picks the right primitive with probability a succeeds about
# a x s_right + (1 - a) x s_wrong, where s_right ~ 0.70 once the sim's off-centre and
# two-tine losses are counted (HapticVis's measured success on plate 3 with near-perfect
# choices) and s_wrong ~ 0.10. The paper's plate 4 (raw broccoli) reads 8/13 = 62% for
# HapticVis and 7/17 = 41% for Haptic, i.e. a ~ 0.9 and ~ 0.5; plate 3 (squash) 8/11 =
# 73% HapticVis, 10/18 = 56% Vis (a ~ 0.6). Those choice rates are what the world's
# mechanisms give: about half of raw florets read soft at the skewering point (Haptic ~
# 0.5 on plate 4), the squash look-alikes leave vision at chance (Vis ~ 0.5 on plate 3).
# A policy that is never right expects under 0.2 per attempt on each of the six plates
# (tests/outcome.rs checks this and the per-food wrong-primitive rates with 400 draws
# each); the README's evaluation tables give the measured results.
#
# Per-plate modifiers (plates name one with `modifier:`):
#   slipperiness / sheen: added to every item's value; tint: RGB multiplier (1 = none);
#   slip_rate: extra probability that a skewered item slips off (taken from success).

modifiers:
  sauce: {slipperiness: 0.3, sheen: 0.45, tint: [0.78, 0.62, 0.45], slip_rate: 0.18}
  oil: {slipperiness: 0.15, sheen: 0.35, tint: [1.0, 0.97, 0.9], slip_rate: 0.08}

foods:
  # ---------------- training, hard (label vertical) ----------------
  - name: raw_carrot
    set: train_hard
    shape: stick
    size_mm: {x: [32, 4], y: [11, 1.5], z: [10, 1.2]}
    colour: {rgb: [236, 118, 32], variation: 10}
    texture: {pattern: fibrous, scale_mm: 2.0, contrast: 0.25, sheen: 0.15}
    stiffness: {surface: 6.0}
    pierce_force_n: 12
    fragility: 0.05
    slipperiness: 0.1
    mass_g: 5
    label: vertical
    outcomes:
      vertical: {success: 0.88, miss: 0.02, slip: 0.04, unstable: 0.03, fail_to_pierce: 0.03}
      angled: {success: 0.10, miss: 0.03, slip: 0.10, unstable: 0.17, fail_to_pierce: 0.60}
  - name: raw_broccoli
    set: train_hard
    shape: floret
    size_mm: {x: [40, 5], y: [28, 3], z: [24, 3]}
    colour: {rgb: [60, 120, 42], variation: 20}
    texture: {pattern: florets, scale_mm: 1.7, contrast: 0.65, sheen: 0.1, accent: [150, 186, 98]}
    stiffness: {surface: 0.8, core: 8.0, layer_mm: 9}
    pierce_force_n: 12
    fragility: 0.1
    slipperiness: 0.1
    mass_g: 8
    label: vertical
    outcomes:
      vertical: {success: 0.80, miss: 0.04, slip: 0.05, unstable: 0.08, damage: 0.01, fail_to_pierce: 0.02}
      angled: {success: 0.10, miss: 0.05, slip: 0.10, unstable: 0.20, damage: 0.05, fail_to_pierce: 0.50}
  - name: raw_zucchini
    set: train_hard
    shape: slab
    size_mm: {x: [28, 3], y: [28, 3], z: [9, 1.2]}
    colour: {rgb: [214, 222, 160], variation: 8}
    texture: {pattern: seeds, scale_mm: 3.5, contrast: 0.5, sheen: 0.2, accent: [190, 196, 132]}
    stiffness: {surface: 4.0}
    pierce_force_n: 8
    fragility: 0.05
    slipperiness: 0.15
    mass_g: 6
    label: vertical
    outcomes:
      vertical: {success: 0.88, miss: 0.02, slip: 0.05, unstable: 0.03, fail_to_pierce: 0.02}
      angled: {success: 0.12, miss: 0.03, slip: 0.12, unstable: 0.18, fail_to_pierce: 0.55}
  - name: raw_butternut_squash
    set: train_hard
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [16, 2]}
    colour: {rgb: [242, 160, 52], variation: 8}
    texture: {pattern: smooth, scale_mm: 2.0, contrast: 0.3, sheen: 0.1}
    stiffness: {surface: 8.0}
    pierce_force_n: 14
    fragility: 0.03
    slipperiness: 0.05
    mass_g: 7
    label: vertical
    outcomes:
      vertical: {success: 0.87, miss: 0.02, slip: 0.03, unstable: 0.03, fail_to_pierce: 0.05}
      angled: {success: 0.08, miss: 0.03, slip: 0.07, unstable: 0.17, fail_to_pierce: 0.65}
  - name: grape
    set: train_hard
    shape: sphere
    size_mm: {x: [19, 1.5], y: [19, 1.5], z: [19, 1.5]}
    colour: {rgb: [150, 180, 70], variation: 12}
    texture: {pattern: smooth, scale_mm: 3.0, contrast: 0.25, sheen: 0.6}
    stiffness: {surface: 3.0}
    pierce_force_n: 7
    fragility: 0.15
    slipperiness: 0.4
    mass_g: 5
    label: vertical
    outcomes:
      vertical: {success: 0.80, miss: 0.06, slip: 0.06, unstable: 0.04, damage: 0.02, fail_to_pierce: 0.02}
      angled: {success: 0.12, miss: 0.08, slip: 0.14, unstable: 0.20, damage: 0.04, fail_to_pierce: 0.42}
  - name: cheddar
    set: train_hard
    shape: cube
    size_mm: {x: [18, 2], y: [18, 2], z: [15, 2]}
    colour: {rgb: [245, 190, 70], variation: 6}
    texture: {pattern: smooth, scale_mm: 1.5, contrast: 0.15, sheen: 0.15}
    stiffness: {surface: 5.0}
    pierce_force_n: 9
    fragility: 0.1
    slipperiness: 0.05
    mass_g: 5
    label: vertical
    outcomes:
      vertical: {success: 0.88, miss: 0.02, slip: 0.02, unstable: 0.03, damage: 0.03, fail_to_pierce: 0.02}
      angled: {success: 0.12, miss: 0.03, slip: 0.08, unstable: 0.17, damage: 0.05, fail_to_pierce: 0.55}
  - name: celery
    set: train_hard
    shape: stick
    size_mm: {x: [30, 4], y: [14, 2], z: [8, 1.2]}
    colour: {rgb: [150, 196, 96], variation: 10}
    texture: {pattern: fibrous, scale_mm: 1.2, contrast: 0.5, sheen: 0.25, accent: [110, 160, 70]}
    stiffness: {surface: 5.0}
    pierce_force_n: 10
    fragility: 0.05
    slipperiness: 0.15
    mass_g: 4
    label: vertical
    outcomes:
      vertical: {success: 0.85, miss: 0.03, slip: 0.04, unstable: 0.04, fail_to_pierce: 0.04}
      angled: {success: 0.10, miss: 0.04, slip: 0.10, unstable: 0.16, fail_to_pierce: 0.60}
  # ---------------- training, soft (label angled) ----------------
  - name: banana
    set: train_soft
    shape: slab
    size_mm: {x: [27, 2], y: [27, 2], z: [5.5, 1.5]}
    colour: {rgb: [242, 230, 178], variation: 8}
    texture: {pattern: seeds, scale_mm: 2.5, contrast: 0.6, sheen: 0.2, accent: [160, 128, 80]}
    stiffness: {surface: 0.25}
    pierce_force_n: 0.6
    fragility: 0.5
    slipperiness: 0.5
    mass_g: 3
    label: angled
    outcomes:
      vertical: {success: 0.10, miss: 0.03, slip: 0.45, unstable: 0.12, damage: 0.30}
      angled: {success: 0.85, miss: 0.03, slip: 0.06, unstable: 0.04, damage: 0.02}
  - name: kiwi
    set: train_soft
    shape: slab
    size_mm: {x: [32, 3], y: [28, 3], z: [8, 1.2]}
    colour: {rgb: [128, 170, 52], variation: 10}
    texture: {pattern: seeds, scale_mm: 2.2, contrast: 0.9, sheen: 0.35, accent: [30, 24, 18]}
    stiffness: {surface: 0.5}
    pierce_force_n: 1.5
    fragility: 0.4
    slipperiness: 0.45
    mass_g: 6
    label: angled
    outcomes:
      vertical: {success: 0.12, miss: 0.03, slip: 0.40, unstable: 0.13, damage: 0.32}
      angled: {success: 0.82, miss: 0.03, slip: 0.08, unstable: 0.04, damage: 0.03}
  - name: ripe_mango
    set: train_soft
    shape: ellipsoid
    size_mm: {x: [26, 3], y: [22, 3], z: [14, 2]}
    colour: {rgb: [250, 170, 40], variation: 10}
    texture: {pattern: fibrous, scale_mm: 2.5, contrast: 0.15, sheen: 0.5}
    stiffness: {surface: 0.4}
    pierce_force_n: 1.0
    fragility: 0.5
    slipperiness: 0.55
    mass_g: 8
    label: angled
    outcomes:
      vertical: {success: 0.12, miss: 0.03, slip: 0.40, unstable: 0.10, damage: 0.35}
      angled: {success: 0.82, miss: 0.03, slip: 0.08, unstable: 0.04, damage: 0.03}
  - name: boiled_carrot
    set: train_soft
    shape: stick
    size_mm: {x: [32, 4], y: [11, 1.5], z: [10, 1.2]}
    colour: {rgb: [230, 112, 36], variation: 10}
    texture: {pattern: fibrous, scale_mm: 2.0, contrast: 0.18, sheen: 0.3}
    stiffness: {surface: 0.5}
    pierce_force_n: 1.5
    fragility: 0.45
    slipperiness: 0.3
    mass_g: 5
    label: angled
    outcomes:
      vertical: {success: 0.12, miss: 0.03, slip: 0.30, unstable: 0.10, damage: 0.45}
      angled: {success: 0.85, miss: 0.03, slip: 0.06, unstable: 0.03, damage: 0.03}
  - name: boiled_broccoli
    set: train_soft
    shape: floret
    size_mm: {x: [40, 5], y: [28, 3], z: [23, 3]}
    colour: {rgb: [66, 126, 44], variation: 18}
    texture: {pattern: florets, scale_mm: 1.7, contrast: 0.65, sheen: 0.14, accent: [152, 187, 99]}
    stiffness: {surface: 0.12, core: 0.5, layer_mm: 9}
    pierce_force_n: 1.5
    fragility: 0.5
    slipperiness: 0.2
    mass_g: 8
    label: angled
    outcomes:
      vertical: {success: 0.14, miss: 0.04, slip: 0.27, unstable: 0.15, damage: 0.40}
      angled: {success: 0.80, miss: 0.04, slip: 0.07, unstable: 0.06, damage: 0.03}
  - name: boiled_zucchini
    set: train_soft
    shape: slab
    size_mm: {x: [28, 3], y: [28, 3], z: [8, 1.2]}
    colour: {rgb: [206, 214, 150], variation: 8}
    texture: {pattern: seeds, scale_mm: 3.5, contrast: 0.45, sheen: 0.35, accent: [180, 186, 124]}
    stiffness: {surface: 0.45}
    pierce_force_n: 1.2
    fragility: 0.5
    slipperiness: 0.35
    mass_g: 6
    label: angled
    outcomes:
      vertical: {success: 0.12, miss: 0.03, slip: 0.35, unstable: 0.10, damage: 0.40}
      angled: {success: 0.83, miss: 0.03, slip: 0.07, unstable: 0.04, damage: 0.03}
  - name: boiled_butternut_squash
    set: train_soft
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [15, 2]}
    colour: {rgb: [238, 152, 48], variation: 8}
    texture: {pattern: smooth, scale_mm: 2.0, contrast: 0.3, sheen: 0.2}
    stiffness: {surface: 0.6, core: 4.0, layer_mm: 5.5, layer_variation: 0.45}
    pierce_force_n: 1.8
    fragility: 0.5
    slipperiness: 0.25
    mass_g: 7
    label: angled
    outcomes:
      vertical: {success: 0.12, miss: 0.03, slip: 0.30, unstable: 0.10, damage: 0.45}
      angled: {success: 0.84, miss: 0.03, slip: 0.06, unstable: 0.04, damage: 0.03}
  - name: avocado
    set: train_soft
    shape: ellipsoid
    size_mm: {x: [26, 3], y: [20, 2], z: [14, 2]}
    colour: {rgb: [190, 200, 96], variation: 10}
    texture: {pattern: mottled, scale_mm: 6.0, contrast: 0.4, sheen: 0.45, accent: [150, 170, 60]}
    stiffness: {surface: 0.35}
    pierce_force_n: 0.9
    fragility: 0.6
    slipperiness: 0.55
    mass_g: 7
    label: angled
    outcomes:
      vertical: {success: 0.10, miss: 0.03, slip: 0.37, unstable: 0.10, damage: 0.40}
      angled: {success: 0.80, miss: 0.03, slip: 0.09, unstable: 0.04, damage: 0.04}
  - name: mozzarella
    set: train_soft
    shape: cube
    size_mm: {x: [18, 2], y: [18, 2], z: [15, 2]}
    colour: {rgb: [246, 242, 226], variation: 5}
    texture: {pattern: smooth, scale_mm: 2.0, contrast: 0.12, sheen: 0.35}
    stiffness: {surface: 0.7}
    pierce_force_n: 2.0
    fragility: 0.3
    slipperiness: 0.3
    mass_g: 5
    label: angled
    outcomes:
      vertical: {success: 0.15, miss: 0.03, slip: 0.37, unstable: 0.10, damage: 0.35}
      angled: {success: 0.84, miss: 0.03, slip: 0.06, unstable: 0.04, damage: 0.03}
  # ---------------- unseen ----------------
  - name: raw_cucumber
    set: unseen
    shape: slab
    size_mm: {x: [30, 3], y: [30, 3], z: [8, 1.0]}
    colour: {rgb: [200, 226, 168], variation: 8}
    texture: {pattern: seeds, scale_mm: 3.0, contrast: 0.4, sheen: 0.4, accent: [168, 196, 130]}
    stiffness: {surface: 3.5}
    pierce_force_n: 6
    fragility: 0.08
    slipperiness: 0.3
    mass_g: 6
    label: vertical
    outcomes:
      vertical: {success: 0.85, miss: 0.02, slip: 0.06, unstable: 0.04, fail_to_pierce: 0.03}
      angled: {success: 0.14, miss: 0.03, slip: 0.15, unstable: 0.18, fail_to_pierce: 0.50}
  - name: pineapple
    set: unseen
    shape: cube
    size_mm: {x: [22, 3], y: [20, 3], z: [14, 2]}
    colour: {rgb: [246, 214, 80], variation: 10}
    texture: {pattern: fibrous, scale_mm: 1.2, contrast: 0.45, sheen: 0.45, accent: [226, 186, 56]}
    stiffness: {surface: 2.0}
    pierce_force_n: 4
    fragility: 0.15
    slipperiness: 0.4
    mass_g: 7
    label: vertical
    outcomes:
      vertical: {success: 0.82, miss: 0.03, slip: 0.07, unstable: 0.05, damage: 0.01, fail_to_pierce: 0.02}
      angled: {success: 0.18, miss: 0.03, slip: 0.20, unstable: 0.20, damage: 0.02, fail_to_pierce: 0.37}
  - name: mango
    set: unseen
    shape: ellipsoid
    size_mm: {x: [24, 3], y: [20, 3], z: [14, 2]}
    colour: {rgb: [252, 178, 48], variation: 10}
    texture: {pattern: fibrous, scale_mm: 2.5, contrast: 0.12, sheen: 0.45}
    stiffness: {surface: 0.9}
    pierce_force_n: 2.0
    fragility: 0.35
    slipperiness: 0.5
    mass_g: 7
    label: angled
    outcomes:
      vertical: {success: 0.18, miss: 0.03, slip: 0.37, unstable: 0.10, damage: 0.32}
      angled: {success: 0.82, miss: 0.03, slip: 0.08, unstable: 0.04, damage: 0.03}
  - name: dragonfruit
    set: unseen
    shape: cube
    size_mm: {x: [22, 3], y: [22, 3], z: [16, 2]}
    colour: {rgb: [236, 234, 228], variation: 6}
    texture: {pattern: seeds, scale_mm: 1.8, contrast: 0.95, sheen: 0.3, accent: [20, 20, 22]}
    stiffness: {surface: 0.5}
    pierce_force_n: 1.2
    fragility: 0.45
    slipperiness: 0.4
    mass_g: 7
    label: angled
    outcomes:
      vertical: {success: 0.15, miss: 0.03, slip: 0.35, unstable: 0.10, damage: 0.37}
      angled: {success: 0.83, miss: 0.03, slip: 0.07, unstable: 0.04, damage: 0.03}
  - name: cantaloupe
    set: unseen
    shape: cube
    size_mm: {x: [24, 3], y: [22, 3], z: [16, 2]}
    colour: {rgb: [250, 160, 90], variation: 10}
    texture: {pattern: mottled, scale_mm: 4.0, contrast: 0.2, sheen: 0.4}
    stiffness: {surface: 1.8}
    pierce_force_n: 3.0
    fragility: 0.2
    slipperiness: 0.35
    mass_g: 8
    label: vertical
    outcomes:
      vertical: {success: 0.82, miss: 0.03, slip: 0.07, unstable: 0.05, damage: 0.02, fail_to_pierce: 0.01}
      angled: {success: 0.20, miss: 0.03, slip: 0.20, unstable: 0.20, damage: 0.02, fail_to_pierce: 0.35}
  - name: honeydew
    set: unseen
    shape: cube
    size_mm: {x: [24, 3], y: [22, 3], z: [16, 2]}
    colour: {rgb: [200, 226, 150], variation: 8}
    texture: {pattern: mottled, scale_mm: 4.0, contrast: 0.15, sheen: 0.4}
    stiffness: {surface: 2.2}
    pierce_force_n: 3.5
    fragility: 0.15
    slipperiness: 0.35
    mass_g: 8
    label: vertical
    outcomes:
      vertical: {success: 0.84, miss: 0.03, slip: 0.06, unstable: 0.04, damage: 0.01, fail_to_pierce: 0.02}
      angled: {success: 0.18, miss: 0.03, slip: 0.20, unstable: 0.20, damage: 0.02, fail_to_pierce: 0.37}
  - name: pear
    set: unseen
    shape: ellipsoid
    size_mm: {x: [26, 3], y: [20, 2], z: [14, 2]}
    colour: {rgb: [240, 236, 200], variation: 8}
    texture: {pattern: speckle, scale_mm: 1.0, contrast: 0.2, sheen: 0.35, accent: [210, 200, 150]}
    stiffness: {surface: 3.0}
    pierce_force_n: 5
    fragility: 0.1
    slipperiness: 0.35
    mass_g: 7
    label: vertical
    outcomes:
      vertical: {success: 0.85, miss: 0.03, slip: 0.05, unstable: 0.04, fail_to_pierce: 0.03}
      angled: {success: 0.18, miss: 0.03, slip: 0.17, unstable: 0.20, fail_to_pierce: 0.42}
  - name: pasta
    set: unseen
    shape: stick
    size_mm: {x: [30, 3], y: [10, 1], z: [9, 1]}
    colour: {rgb: [240, 214, 150], variation: 6}
    texture: {pattern: stripes, scale_mm: 1.5, contrast: 0.25, sheen: 0.3}
    stiffness: {surface: 0.8}
    pierce_force_n: 1.8
    fragility: 0.3
    slipperiness: 0.4
    mass_g: 3
    label: angled
    outcomes:
      vertical: {success: 0.20, miss: 0.08, slip: 0.35, unstable: 0.12, damage: 0.25}
      angled: {success: 0.75, miss: 0.06, slip: 0.10, unstable: 0.06, damage: 0.03}
  - name: dumpling
    set: unseen
    shape: irregular
    size_mm: {x: [34, 3], y: [24, 2], z: [16, 2]}
    colour: {rgb: [238, 228, 206], variation: 8}
    texture: {pattern: smooth, scale_mm: 3.0, contrast: 0.25, sheen: 0.45}
    stiffness: {surface: 0.6, core: 1.2, layer_mm: 2}
    pierce_force_n: 2.5
    fragility: 0.8
    slipperiness: 0.45
    mass_g: 15
    label: angled
    outcomes:
      vertical: {success: 0.08, miss: 0.03, slip: 0.17, unstable: 0.10, damage: 0.62}
      angled: {success: 0.62, miss: 0.03, slip: 0.10, unstable: 0.07, damage: 0.18}
  - name: boiled_yam
    set: unseen
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [15, 2]}
    colour: {rgb: [238, 226, 190], variation: 8}
    texture: {pattern: speckle, scale_mm: 1.5, contrast: 0.15, sheen: 0.25}
    stiffness: {surface: 0.6}
    pierce_force_n: 1.5
    fragility: 0.5
    slipperiness: 0.2
    mass_g: 7
    label: angled
    outcomes:
      vertical: {success: 0.12, miss: 0.03, slip: 0.30, unstable: 0.12, damage: 0.43}
      angled: {success: 0.82, miss: 0.03, slip: 0.07, unstable: 0.05, damage: 0.03}
  - name: raw_yam
    set: unseen
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [15, 2]}
    colour: {rgb: [244, 236, 206], variation: 8}
    texture: {pattern: speckle, scale_mm: 1.5, contrast: 0.18, sheen: 0.15}
    stiffness: {surface: 7.0}
    pierce_force_n: 13
    fragility: 0.03
    slipperiness: 0.1
    mass_g: 7
    label: vertical
    outcomes:
      vertical: {success: 0.86, miss: 0.02, slip: 0.04, unstable: 0.03, fail_to_pierce: 0.05}
      angled: {success: 0.08, miss: 0.03, slip: 0.07, unstable: 0.17, fail_to_pierce: 0.65}
  - name: boiled_sweet_potato
    set: unseen
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [15, 2]}
    colour: {rgb: [232, 128, 52], variation: 8}
    texture: {pattern: smooth, scale_mm: 2.0, contrast: 0.3, sheen: 0.3}
    stiffness: {surface: 0.55}
    pierce_force_n: 1.4
    fragility: 0.55
    slipperiness: 0.2
    mass_g: 7
    label: angled
    outcomes:
      vertical: {success: 0.12, miss: 0.03, slip: 0.28, unstable: 0.12, damage: 0.45}
      angled: {success: 0.82, miss: 0.03, slip: 0.07, unstable: 0.05, damage: 0.03}
  - name: raw_sweet_potato
    set: unseen
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [15, 2]}
    colour: {rgb: [240, 140, 58], variation: 8}
    texture: {pattern: smooth, scale_mm: 2.0, contrast: 0.3, sheen: 0.12}
    stiffness: {surface: 7.5}
    pierce_force_n: 14
    fragility: 0.03
    slipperiness: 0.08
    mass_g: 7
    label: vertical
    outcomes:
      vertical: {success: 0.86, miss: 0.02, slip: 0.04, unstable: 0.03, fail_to_pierce: 0.05}
      angled: {success: 0.08, miss: 0.03, slip: 0.07, unstable: 0.17, fail_to_pierce: 0.65}
  # Mochi: a soft rice shell over ice cream at eating temperature (core 2 N/mm: with the
  # firm-core cut resistance a 3 N/mm core read 4.2 N median, 3.3 N now).
  - name: ice_cream_mochi
    set: unseen
    shape: ellipsoid
    size_mm: {x: [34, 3], y: [34, 3], z: [22, 2]}
    colour: {rgb: [246, 226, 232], variation: 10}
    texture: {pattern: smooth, scale_mm: 4.0, contrast: 0.1, sheen: 0.2}
    stiffness: {surface: 0.5, core: 2.0, layer_mm: 3}
    pierce_force_n: 3.0
    fragility: 0.4
    slipperiness: 0.5
    mass_g: 30
    label: angled
    outcomes:
      vertical: {success: 0.15, miss: 0.05, slip: 0.35, unstable: 0.15, damage: 0.20, fail_to_pierce: 0.10}
      angled: {success: 0.62, miss: 0.05, slip: 0.15, unstable: 0.10, damage: 0.05, fail_to_pierce: 0.03}
  - name: snow_pea
    set: unseen
    shape: pod
    size_mm: {x: [60, 6], y: [16, 2], z: [5, 0.8]}
    colour: {rgb: [96, 170, 60], variation: 10}
    texture: {pattern: fibrous, scale_mm: 3.0, contrast: 0.2, sheen: 0.45}
    stiffness: {surface: 3.0}
    pierce_force_n: 9
    fragility: 0.1
    slipperiness: 0.45
    mass_g: 3
    label: vertical
    outcomes:
      vertical: {success: 0.55, miss: 0.08, slip: 0.08, unstable: 0.07, fail_to_pierce: 0.22}
      angled: {success: 0.10, miss: 0.10, slip: 0.15, unstable: 0.15, fail_to_pierce: 0.50}
  - name: canned_peach
    set: unseen
    shape: irregular
    size_mm: {x: [30, 3], y: [20, 2], z: [10, 1.5]}
    colour: {rgb: [250, 180, 80], variation: 8}
    texture: {pattern: smooth, scale_mm: 3.0, contrast: 0.2, sheen: 0.75}
    stiffness: {surface: 0.5}
    pierce_force_n: 1.2
    fragility: 0.4
    slipperiness: 0.75
    mass_g: 10
    label: angled
    outcomes:
      vertical: {success: 0.10, miss: 0.04, slip: 0.55, unstable: 0.11, damage: 0.20}
      angled: {success: 0.60, miss: 0.04, slip: 0.25, unstable: 0.08, damage: 0.03}
  - name: firm_tofu
    set: unseen
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [15, 2]}
    colour: {rgb: [244, 238, 220], variation: 5}
    texture: {pattern: speckle, scale_mm: 0.8, contrast: 0.12, sheen: 0.2, accent: [228, 220, 196]}
    stiffness: {surface: 2.0}
    pierce_force_n: 3.5
    fragility: 0.2
    slipperiness: 0.25
    mass_g: 7
    label: vertical
    outcomes:
      vertical: {success: 0.84, miss: 0.03, slip: 0.05, unstable: 0.04, damage: 0.03, fail_to_pierce: 0.01}
      angled: {success: 0.20, miss: 0.03, slip: 0.17, unstable: 0.20, damage: 0.05, fail_to_pierce: 0.35}
  - name: silken_tofu
    set: unseen
    shape: cube
    size_mm: {x: [20, 2], y: [20, 2], z: [15, 2]}
    colour: {rgb: [244, 238, 220], variation: 5}
    texture: {pattern: speckle, scale_mm: 0.8, contrast: 0.12, sheen: 0.22, accent: [228, 220, 196]}
    stiffness: {surface: 0.15}
    pierce_force_n: 0.4
    fragility: 0.9
    slipperiness: 0.5
    mass_g: 7
    label: angled
    outcomes:
      vertical: {success: 0.05, miss: 0.03, slip: 0.25, unstable: 0.10, damage: 0.57}
      angled: {success: 0.55, miss: 0.03, slip: 0.17, unstable: 0.08, damage: 0.17}
  - name: frozen_mango
    set: unseen
    shape: irregular
    size_mm: {x: [26, 3], y: [22, 3], z: [15, 2]}
    colour: {rgb: [250, 196, 70], variation: 10}
    texture: {pattern: speckle, scale_mm: 0.7, contrast: 0.3, sheen: 0.15, accent: [252, 232, 190]}
    stiffness: {surface: 14.0}
    pierce_force_n: 30
    fragility: 0.02
    slipperiness: 0.35
    mass_g: 9
    frozen: true
    slip_on_probe: 0.35
    label: vertical
    outcomes:
      vertical: {success: 0.80, miss: 0.04, slip: 0.06, unstable: 0.03, fail_to_pierce: 0.07}
      angled: {success: 0.10, miss: 0.05, slip: 0.15, unstable: 0.10, fail_to_pierce: 0.60}
  - name: frozen_pineapple
    set: unseen
    shape: irregular
    size_mm: {x: [24, 3], y: [20, 3], z: [14, 2]}
    colour: {rgb: [246, 222, 110], variation: 10}
    texture: {pattern: fibrous, scale_mm: 1.2, contrast: 0.35, sheen: 0.1, accent: [252, 240, 200]}
    stiffness: {surface: 15.0}
    pierce_force_n: 32
    fragility: 0.02
    slipperiness: 0.35
    mass_g: 8
    frozen: true
    slip_on_probe: 0.35
    label: vertical
    outcomes:
      vertical: {success: 0.80, miss: 0.04, slip: 0.06, unstable: 0.03, fail_to_pierce: 0.07}
      angled: {success: 0.10, miss: 0.05, slip: 0.15, unstable: 0.10, fail_to_pierce: 0.60}
  - name: frozen_strawberry
    set: unseen
    shape: sphere
    size_mm: {x: [26, 3], y: [24, 3], z: [24, 3]}
    colour: {rgb: [200, 40, 48], variation: 12}
    texture: {pattern: seeds, scale_mm: 2.5, contrast: 0.7, sheen: 0.1, accent: [240, 210, 170]}
    stiffness: {surface: 13.0}
    pierce_force_n: 28
    fragility: 0.02
    slipperiness: 0.4
    mass_g: 14
    frozen: true
    slip_on_probe: 0.45
    label: vertical
    outcomes:
      vertical: {success: 0.76, miss: 0.06, slip: 0.08, unstable: 0.03, fail_to_pierce: 0.07}
      angled: {success: 0.08, miss: 0.07, slip: 0.15, unstable: 0.10, fail_to_pierce: 0.60}
  - name: sauteed_carrot
    set: unseen
    shape: slab
    size_mm: {x: [24, 3], y: [24, 3], z: [6, 1]}
    colour: {rgb: [222, 110, 40], variation: 12}
    texture: {pattern: mottled, scale_mm: 3.0, contrast: 0.25, sheen: 0.4, accent: [170, 80, 30]}
    stiffness: {surface: 1.5}
    pierce_force_n: 3.0
    fragility: 0.25
    slipperiness: 0.35
    mass_g: 4
    label: vertical
    outcomes:
      vertical: {success: 0.82, miss: 0.03, slip: 0.07, unstable: 0.04, damage: 0.03, fail_to_pierce: 0.01}
      angled: {success: 0.30, miss: 0.03, slip: 0.20, unstable: 0.15, damage: 0.02, fail_to_pierce: 0.30}
  - name: sauteed_broccoli
    set: unseen
    shape: floret
    size_mm: {x: [36, 4], y: [26, 3], z: [20, 3]}
    colour: {rgb: [60, 112, 40], variation: 12}
    texture: {pattern: florets, scale_mm: 1.6, contrast: 0.7, sheen: 0.3, accent: [140, 170, 88]}
    stiffness: {surface: 0.25, core: 2.5, layer_mm: 9}
    pierce_force_n: 4
    fragility: 0.25
    slipperiness: 0.3
    mass_g: 7
    label: vertical
    outcomes:
      vertical: {success: 0.78, miss: 0.04, slip: 0.07, unstable: 0.07, damage: 0.03, fail_to_pierce: 0.01}
      angled: {success: 0.15, miss: 0.05, slip: 0.15, unstable: 0.20, damage: 0.05, fail_to_pierce: 0.40}
  - name: sauteed_zucchini
    set: unseen
    shape: slab
    size_mm: {x: [28, 3], y: [28, 3], z: [7, 1]}
    colour: {rgb: [196, 200, 130], variation: 10}
    texture: {pattern: seeds, scale_mm: 3.5, contrast: 0.4, sheen: 0.45, accent: [160, 160, 100]}
    stiffness: {surface: 0.8}
    pierce_force_n: 2.0
    fragility: 0.35
    slipperiness: 0.4
    mass_g: 5
    label: angled
    outcomes:
      vertical: {success: 0.18, miss: 0.03, slip: 0.37, unstable: 0.10, damage: 0.32}
      angled: {success: 0.80, miss: 0.03, slip: 0.09, unstable: 0.05, damage: 0.03}
