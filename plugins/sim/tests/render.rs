mod common;
use common::*;
use std::time::Duration;
use tines_sim::{ForkPose, SimConfig, World};

fn lower_fork(w: &mut World) {
    let it = w.annotator().items()[0].clone();
    let z = w.config().plate_surface_z + it.height_m + 0.03;
    w.move_to(
        ForkPose {
            position: [it.position[0] + 0.01, it.position[1], z],
            roll: 0.4,
            pitch: 0.2,
        },
        0.3,
        2.0,
        None,
    );
    w.step_for(Duration::from_secs(2));
}

/// The static-layer, shadow-map and frame caches must not change what a camera sees:
/// a world that rendered before gives the same pixels as one that never did.
#[test]
fn cached_frames_equal_fresh_frames() {
    let cat = catalog();
    let p = plate("sauteed_soy", &cat);
    let mut a = World::new(&cat, &p, 5, SimConfig::default());
    let mut b = World::new(&cat, &p, 5, SimConfig::default());
    let (o0, w0) = (a.overhead_frame(), a.wrist_frame());
    lower_fork(&mut a);
    lower_fork(&mut b);
    let (oa, wa) = (a.overhead_frame(), a.wrist_frame());
    let (ob, wb) = (b.overhead_frame(), b.wrist_frame());
    assert_eq!(oa, ob);
    assert_eq!(wa, wb);
    assert_ne!(
        o0.rgb, oa.rgb,
        "the lowered fork and its shadow show in the overhead frame"
    );
    assert_ne!(w0.rgb, wa.rgb);
    // Asked again with nothing changed: same pixels, new time stamp.
    a.step_for(Duration::from_millis(100));
    let again = a.overhead_frame();
    assert_eq!(again.rgb, oa.rgb);
    assert_eq!(again.depth, oa.depth);
    assert_eq!(again.t, oa.t + Duration::from_millis(100));
}
