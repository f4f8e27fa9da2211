//! The skewering primitives: HapticVisualNet's vertical and angled skewers and SPANet's
//! six, by name (see the crate docs' Primitives section).

use tines_sdk::NodeError;

use crate::motion::{fork_pose, Guarded, Step, DEG};

/// A skewering primitive: optional in-place rotation to `start_pitch`, then a descent to
/// the plate while the pitch goes to `end_pitch`, at `speed`, roll γ̂ + `roll_offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    pub start_pitch: f64,
    pub end_pitch: f64,
    pub speed: f64,
    pub roll_offset: f64,
}

/// The primitive a name means, with the node's speeds and angles (radians).
pub fn primitive(
    name: &str,
    vertical_speed: f64,
    angled_speed: f64,
    angled_pitch: f64,
    tilt: f64,
) -> Result<Primitive, String> {
    let n = name.trim().to_ascii_lowercase().replace('-', "_");
    let (family, roll) = match n.rsplit_once('_') {
        Some((f, "0")) => (f.to_string(), 0.0),
        Some((f, "90")) => (f.to_string(), 90.0 * DEG),
        _ => (n.clone(), 0.0),
    };
    let p = match family.as_str() {
        "vertical" => Primitive { start_pitch: 0.0, end_pitch: 0.0, speed: vertical_speed, roll_offset: roll },
        "angled" => Primitive { start_pitch: 0.0, end_pitch: angled_pitch, speed: angled_speed, roll_offset: roll },
        "tilted_vertical" => Primitive { start_pitch: tilt, end_pitch: tilt, speed: vertical_speed, roll_offset: roll },
        "tilted_angled" => Primitive { start_pitch: tilt, end_pitch: angled_pitch, speed: angled_speed, roll_offset: roll },
        _ => {
            return Err(format!(
                "unknown primitive `{name}` (expected vertical, angled, vertical_0, vertical_90, tilted_vertical_0, tilted_vertical_90, tilted_angled_0, tilted_angled_90)"
            ))
        }
    };
    Ok(p)
}

/// Where a primitive runs, from the node's ports and the item's pose.
#[derive(Clone, Copy, Debug)]
pub struct Insertion {
    /// Height the tine tips go down to: the plate plus a clearance, or a depth below the
    /// item's top, m.
    pub floor: f64,
    /// The item's roll γ̂, rad (the primitive adds its offset).
    pub item_roll: f64,
    /// Angular speed of an in-place tilt, rad/s.
    pub tilt_speed: f64,
    /// Each motion fails if not finished within this, s.
    pub timeout: f64,
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Phase {
    Idle,
    Tilt,
    Insert,
}

/// What ended an insertion that did not fail: the plate height, or the force limit (the
/// paper's primitives stop early there; not a failure).
pub type StoppedBy = &'static str;

/// One primitive at a time on a guarded robot: an in-place turn to its start pitch and
/// roll when needed, then the insertion, the pitch going to its end pitch on the way.
pub struct PrimitiveRun {
    pub m: Guarded,
    phase: Phase,
    prim: Option<Primitive>,
}

impl PrimitiveRun {
    pub fn new(m: Guarded) -> Self {
        PrimitiveRun {
            m,
            phase: Phase::Idle,
            prim: None,
        }
    }

    /// Advances the run under the force guard `limit` (N, ≤ 0: unguarded): `Ok(None)`
    /// while it moves, `Ok(Some(_))` when done. From idle it asks `choose` for the
    /// primitive; `at` gives where it runs (asked when it starts and again when the
    /// insertion starts). `kind` names the node in the log.
    pub fn tick(
        &mut self,
        now: f64,
        kind: &str,
        limit: f64,
        choose: impl FnOnce() -> Result<Primitive, NodeError>,
        at: impl Fn() -> Result<Insertion, NodeError>,
    ) -> Result<Option<StoppedBy>, NodeError> {
        let r = self.advance(now, kind, limit, choose, at);
        if r.is_err() {
            self.stop();
        }
        r
    }

    fn advance(
        &mut self,
        now: f64,
        kind: &str,
        limit: f64,
        choose: impl FnOnce() -> Result<Primitive, NodeError>,
        at: impl Fn() -> Result<Insertion, NodeError>,
    ) -> Result<Option<StoppedBy>, NodeError> {
        match self.phase {
            Phase::Idle => {
                let prim = choose()?;
                self.prim = Some(prim);
                let s = at()?;
                let st = self.m.state()?;
                let roll = s.item_roll + prim.roll_offset;
                let needs_turn = (st.pose.pitch - prim.start_pitch).abs() > 1.0 * DEG
                    || (st.pose.roll - roll).abs() > 1.0 * DEG;
                tracing::info!(?prim, kind, "skewer");
                if !needs_turn {
                    return self.insert(now, &prim, &at()?, limit);
                }
                let target = fork_pose(st.pose.position, roll, prim.start_pitch);
                self.m
                    .start(now, target, 0.05, s.tilt_speed, limit, s.timeout)?;
                self.phase = Phase::Tilt;
                Ok(None)
            }
            Phase::Tilt => {
                if !self.m.poll_reached(now, "the skewer's tilt", limit)? {
                    return Ok(None);
                }
                let prim = self.prim.ok_or("no primitive chosen")?;
                self.insert(now, &prim, &at()?, limit)
            }
            Phase::Insert => match self.m.poll(now) {
                Step::Running => Ok(None),
                Step::Reached => {
                    self.phase = Phase::Idle;
                    Ok(Some("plate"))
                }
                Step::GuardTripped(f) => {
                    self.phase = Phase::Idle;
                    tracing::info!(force = f, limit, "skewer stopped early at the force limit");
                    Ok(Some("force"))
                }
                Step::Failed(e) => Err(e.into()),
            },
        }
    }

    fn insert(
        &mut self,
        now: f64,
        prim: &Primitive,
        s: &Insertion,
        limit: f64,
    ) -> Result<Option<StoppedBy>, NodeError> {
        let st = self.m.state()?;
        let q = st.pose.position;
        let dist = (q[2] - s.floor).max(1e-4);
        // Synchronise the tilt with the descent: the fork tilts gradually as it goes in.
        let dpitch = (prim.end_pitch - st.pose.pitch).abs();
        let ang = if dpitch > 1e-6 {
            dpitch * prim.speed / dist
        } else {
            1.0
        };
        let target = fork_pose([q[0], q[1], s.floor], st.pose.roll, prim.end_pitch);
        self.m
            .start(now, target, prim.speed, ang, limit, s.timeout)?;
        self.phase = Phase::Insert;
        Ok(None)
    }

    /// Stops the robot and forgets the run (a halt, or a failure).
    pub fn stop(&mut self) {
        self.m.stop();
        self.phase = Phase::Idle;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitive_names_parse() {
        let p = primitive("tilted-angled_90", 0.17, 0.08, 65.0 * DEG, 25.0 * DEG).unwrap();
        assert_eq!(
            p,
            Primitive {
                start_pitch: 25.0 * DEG,
                end_pitch: 65.0 * DEG,
                speed: 0.08,
                roll_offset: 90.0 * DEG
            }
        );
        assert_eq!(
            primitive("vertical", 0.17, 0.08, 1.0, 0.4)
                .unwrap()
                .end_pitch,
            0.0
        );
        assert_eq!(
            primitive("angled", 0.17, 0.08, 1.0, 0.4).unwrap().speed,
            0.08
        );
        assert!(primitive("sideways", 0.17, 0.08, 1.0, 0.4).is_err());
    }
}
