//! # tines-skills
//!
//! The bite-acquisition skills of the HapticVisualNet pipeline (Sundaresan et al., CoRL
//! 2022) and the SPANet baseline, as tines node types. The plugin sees only what a robot
//! would: the `Robot`, `Camera` and `ForceTorque` services and the `Operator` of the
//! paper's protocol. It never sees ground truth (and must not depend on `tines-sim`).
//!
//! Every service a node uses is a port with the conventional name as default (`robot`,
//! `overhead_camera`, `wrist_camera`, `ft`, `operator`); every numeric parameter is a
//! port whose default is the paper's value where it gives one, so trees and config
//! change them without a rebuild. `tines nodes` lists them all.
//!
//! | node | kind | what |
//! |---|---|---|
//! | `Detect` | action | food items in the overhead frame → `items`, `count`; FAILURE when none |
//! | `SkeweringPose` | action | skewering point and roll γ̂ of one item → `pose`, `roll`, `point`, `plate_z` |
//! | `MoveTo` | action | guarded move to `height` above `pose` |
//! | `Servo` | action | wrist-camera servoing until the tine midpoint is over the item |
//! | `Probe` | action | contact probe: `force_window` f32 \[26\], `image` u8 \[200,200,3\], `contact_z` |
//! | `VerticalSkewer`, `AngledSkewer`, `Skewer` | action | the skewering primitives |
//! | `Scoop` | action | pitch to β = 80° and lift |
//! | `SpanetChoose` | action | the open-loop baseline's choice of 6 primitives, from appearance |
//! | `OnFork` | condition | after a 5 s hold, is food on the fork? |
//! | `RemoveFromFork`, `RemoveItem` | action | the Operator takes the bite off / removes a failed item |
//! | `TareSensor` | action | tares the F/T sensor (fails when it is not healthy) |
//! | `SensorHealthy` | condition | is the F/T sensor healthy? FAILURE names why |
//! | `RecordSample` | action | annotator's label + probe data → dataset (see [`dataset`]) |
//! | `RecordingDone` | action | marks the recording run (plate, seed) finished |
//! | `ItemCrop`, `ExplorePrimitive`, `RecordTrial` | action | SPANet's pre-contact item image; trying primitives and recording the trials (see [`trials`]) |
//!
//! ## Detections
//!
//! `Detect` writes `items`, a list with one entry per item, each a list of 7 numbers
//! `[u_min, v_min, u_max, v_max, score, cx, cy]`: the box in overhead-image pixels
//! (`u_max`, `v_max` exclusive), a score in [0, 1] (the fraction of its box the item
//! fills), and the mask centroid. The detector ([`detection`]) works on the overhead depth:
//! the plate is the most populated flat level above the table (a plane fit plus a radial
//! profile for the rim), food is what stands `min_height` above it and below `max_height`
//! (the fork is higher), and touching items are separated by a persistence watershed on
//! edge distance plus height (`split_mm`, `height_weight`); colour only adds the thin edges
//! of items and serves a camera without depth (`use_depth: false`). Detect writes `count`
//! 0 and fails when it sees the plate and no food on it; when it sees no plate it fails
//! without writing `count`, so a tree can tell an empty plate from a blind camera.
//!
//! **ONNX detector contract** (for a learned `DetectOnnx` with the same outputs): input
//! `image` u8 `[H, W, 3]` RGB, the overhead frame as captured; outputs `boxes` f32 `[N, 4]`
//! (u_min, v_min, u_max, v_max in input pixels) and `scores` f32 `[N]`; the node keeps
//! boxes with score ≥ its `min_score` port, applies non-maximum suppression, and writes
//! the same `items` (cx, cy the box centre) and `count`, failing when none remain.
//!
//! ## Skewering pose
//!
//! `SkeweringPose` detects again, takes the item whose box overlaps the given one most (or
//! that lies under its centre, after a failed attempt pushed it), and as keypoint the pixel
//! nearest the centroid among those at least 60% as deep inside the item as its innermost
//! one (so a thin slice or a crescent is skewered inside), its median depth over a 5×5 window,
//! and deprojects it to (x̂, ŷ, ẑ) in the robot frame (ẑ is the item's top). The major axis
//! comes from the mask's second moments; γ̂ turns the fork's tine row (its y axis) onto
//! it, wrapped to (−90°, 90°]. The output pose's orientation is the rotation γ̂ about z.
//!
//! ## Servo and the ServoNet contract
//!
//! The classical `Servo` finds the tine tips in the wrist RGB-D frame (of the regions of
//! steel-coloured pixels nearer than `fork_near`, the nearest one, since a white plate or
//! a pale item close below can pass the same tests; the tips are its lowest rows, since
//! the camera's up is the handle) and the item (points within `search_radius` of the skewering point, above
//! the plate, below the fork), deprojects both, and moves the fork in x/y by the
//! difference (at most `max_step` per iteration) until the tips, projected to the food's
//! height, are within `tolerance_px` of the food centre. This corrects the fork's shift in
//! its mount. **ServoNet contract** (for a learned variant): input f32 `[1, 3, 200, 200]`,
//! the wrist crop as for `Probe` in [0, 1]; output f32 `[1, 2, 200, 200]` heatmaps,
//! channel 0 the fork-tine midpoint, channel 1 the nearest food pixel; the argmax of each
//! is the pixel, mapped back through the crop.
//!
//! ## Probe
//!
//! From `approach_height` (APPROACH_HEIGHT, 1 cm) above the item top the fork descends at
//! `speed` (the sensor tared first); contact onset is the first of two successive tared
//! force magnitudes above `contact_threshold`. Once `samples` (26) samples from onset are
//! in, the robot is stopped: the fork stays still and in contact. The image is the wrist
//! frame cropped to `[crop_x, crop_y, crop_size]` (default `[60, 20, 200]`, the sim's
//! wrist crop) and resized to 200×200 (nearest neighbour), u8 H×W×3 RGB. The probe fails
//! if the sensor is not healthy, if its newest sample is older than `stale_after` (checked
//! on every tick of the approach and the descent, so a stall is noticed within
//! `stale_after` wherever it happens), if there is no contact by `press_depth` below the
//! item top, or if the force guard trips.
//!
//! ## Primitives
//!
//! From where the fork is, down to `plate_z + clearance` (or `max_depth` below the item
//! top): vertical = Δβ 0° at 0.17 m/s; angled = tilting gradually to 65° during insertion
//! at 0.08 m/s. Both stop early at the force limit, which is not a failure
//! (`stopped_by: force`). `Skewer` also takes SPANet's names: `vertical_0/90` (vertical),
//! `tilted_vertical_0/90` (pitched to `tilt` first, then straight down at the vertical
//! speed), `tilted_angled_0/90` (pitched to `tilt` first, then tilting on to 65° at the
//! angled speed); `_0` keeps the roll γ̂ (tines along the major axis), `_90` adds 90°.
//!
//! ## SPANet baseline heuristic
//!
//! `SpanetChoose` uses the item's pixels in the pre-contact overhead frame: a textured
//! item (brightness SD ≥ `texture_min`, e.g. broccoli florets) → `vertical`; otherwise a
//! pale item (mean saturation < `pale_max`, e.g. banana, melon) → `tilted_angled`;
//! otherwise → `tilted_vertical`. Roll `_0` for elongated items (axis ratio ≥
//! `elongation_min`), `_90` for round ones, whose axis is arbitrary. A baseline, no more.
//!
//! ## Force guards
//!
//! Every motion passes its `force_limit` port (default 20 N, as ada_feeding's approach
//! threshold) to the robot, which stops within a control period; MoveTo, Servo, Probe and
//! Scoop's lift then fail with a reason naming the force. Long motions return RUNNING and
//! poll `robot.state()`; `halt` calls `robot.stop()`.

pub mod contact;
pub mod dataset;
pub mod detection;
pub mod motion;
pub mod nodes;
pub mod perception;
pub mod primitives;
pub mod probing;
pub mod trials;
pub mod vision;
pub mod wrist;

use nodes::*;

tines_sdk::export_plugin! {
    name: "skills",
    version: env!("CARGO_PKG_VERSION"),
    nodes: [
        detect::decl(),
        skewering_pose::decl(),
        move_to::decl(),
        servo::decl(),
        probe::decl(),
        fixed_skewer::vertical_decl(),
        fixed_skewer::angled_decl(),
        skewer::decl(),
        scoop::decl(),
        spanet_choose::decl(),
        on_fork::decl(),
        operator::remove_from_fork_decl(),
        operator::remove_item_decl(),
        sensor::tare_decl(),
        sensor::healthy_decl(),
        record_sample::decl(),
        recording_done::decl(),
        item_crop::decl(),
        explore_primitive::decl(),
        record_trial::decl(),
    ],
    services: [],
}
