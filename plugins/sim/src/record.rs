//! The experimenter's record: ground truth about every attempt.
//!
//! Why a separate, write-only-from-the-world log: in the paper a person notes whether each
//! bite was acquired and why it failed; the robot never sees that sheet. Keeping it out of
//! the sensor API makes it impossible for a behaviour-tree node to peek at the answer, while
//! evaluation tools can still serialise it (one JSON object per line) next to the run.

use crate::catalog::Primitive;
use crate::outcome::{FailureMode, Outcome};
use serde::{Deserialize, Serialize};

/// One skewering attempt as the experimenter saw it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttemptRecord {
    /// 0-based attempt number in this run.
    pub index: usize,
    /// Simulated time at which the attempt was judged (scoop or lift), seconds.
    pub t_s: f64,
    /// Item id on the plate: the item skewered, or the one the tines came down beside,
    /// below its top (within `miss_attribution_mm`); None when the fork hit bare plate
    /// away from all.
    pub item: Option<u32>,
    /// Catalog name of the food ("" when no item).
    pub food: String,
    /// Primitive the fork actually performed, from its pitch during insertion.
    pub primitive: Primitive,
    /// The label an annotator would have chosen for this food.
    pub label: Option<Primitive>,
    pub outcome: Outcome,
    pub failure: Option<FailureMode>,
    pub success: bool,
    /// Attempts on this item so far, this one included.
    pub attempts_on_item: u32,
    pub tines_inserted: u8,
    /// Tine-midpoint offset from the item centre, mm.
    pub lateral_error_mm: f64,
    /// Whether the attempt ended in a scoop (pitch >= 70 deg) rather than a plain lift.
    pub scooped: bool,
    /// Peak contact force during the attempt, N (true, not sensed).
    pub peak_force_n: f64,
    /// The item's thickness above the plate, mm (NaN when no item): thin slices bottom
    /// out under the probe.
    #[serde(default)]
    pub item_thickness_mm: f64,
    /// Where on a broccoli floret the fork first touched (`head` or `stem`); None for
    /// other shapes. The paper's haptic-only failure: a head reads soft.
    #[serde(default)]
    pub contact_region: Option<String>,
}

/// Something the operator did, kept in the record for completeness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum OperatorEvent {
    RemovedFromFork {
        t_s: f64,
        item: u32,
        food: String,
    },
    RemovedFromPlate {
        t_s: f64,
        item: u32,
        food: String,
        failed_attempts: u32,
    },
}

/// The complete ground-truth log of a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ExperimenterRecord {
    pub attempts: Vec<AttemptRecord>,
    pub operator_events: Vec<OperatorEvent>,
}

impl ExperimenterRecord {
    /// Items acquired / attempts, as in the paper's Table 1.
    pub fn summary(&self) -> (usize, usize) {
        (
            self.attempts.iter().filter(|a| a.success).count(),
            self.attempts.len(),
        )
    }
}
