//! Classification of incoming records by `rdt_sequence`.
//!
//! UDP gives no ordering or delivery guarantee, so every record is sorted
//! into one of a few cases relative to the highest sequence number seen so
//! far (`highest`), using wrapping arithmetic so the 32-bit counter may roll
//! over (about 7 days at 7 kHz):
//!
//! * `highest + 1`: in order.
//! * `highest + 1 + k` (k > 0, up to 2³¹ ahead): a gap; `k` records were
//!   skipped. The record becomes the new `highest`.
//! * at or behind `highest`, within [`WINDOW`] records, and already seen
//!   with the same `ft_sequence`: a duplicate. The caller drops it, since
//!   its data was already delivered.
//! * behind `highest`, within the window, not seen: reordered (late). The
//!   caller still delivers it, because it is valid data, but counts it; it
//!   does not become `latest`, which always follows the newest record.
//! * behind by more than the window, or "seen" with a different
//!   `ft_sequence` (the box's own sample counter): the stream was restarted
//!   (e.g. the box rebooted, or a second start request reset the RDT
//!   counter). The tracker resynchronises on the new numbering instead of
//!   calling every following record a duplicate or a reordered packet.
//!
//! The window is a ring of the last [`WINDOW`] sequence numbers with their
//! `ft_sequence`, so each record costs O(1) and no allocation.

/// How far behind the newest record a late record is still recognised
/// (about 146 ms at 7 kHz).
pub(crate) const WINDOW: usize = 1024;

/// What one record was, relative to the stream so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SeqEvent {
    /// The first record of the stream.
    First,
    /// Exactly the next sequence number.
    InOrder,
    /// Newer than expected; this many sequence numbers were skipped.
    Gap(u32),
    /// Older than the newest record and not seen before.
    Reordered,
    /// Already seen.
    Duplicate,
    /// Numbering restarted; tracking starts again from this record.
    Reset,
}

impl SeqEvent {
    /// Whether the record is now the newest one of the stream.
    pub(crate) fn is_newest(self) -> bool {
        matches!(
            self,
            SeqEvent::First | SeqEvent::InOrder | SeqEvent::Gap(_) | SeqEvent::Reset
        )
    }
}

#[derive(Clone, Copy, Default)]
struct Slot {
    valid: bool,
    rdt: u32,
    ft: u32,
}

pub(crate) struct SequenceTracker {
    highest: Option<u32>,
    slots: Vec<Slot>,
}

impl SequenceTracker {
    pub(crate) fn new() -> Self {
        SequenceTracker {
            highest: None,
            slots: vec![Slot::default(); WINDOW],
        }
    }

    fn slot(&mut self, rdt: u32) -> &mut Slot {
        // WINDOW divides 2^32, so this indexing is consistent across wrap.
        &mut self.slots[rdt as usize % WINDOW]
    }

    fn remember(&mut self, rdt: u32, ft: u32) {
        *self.slot(rdt) = Slot {
            valid: true,
            rdt,
            ft,
        };
    }

    fn reset(&mut self, rdt: u32, ft: u32) {
        self.slots.fill(Slot::default());
        self.highest = Some(rdt);
        self.remember(rdt, ft);
    }

    pub(crate) fn observe(&mut self, rdt: u32, ft: u32) -> SeqEvent {
        let Some(highest) = self.highest else {
            self.reset(rdt, ft);
            return SeqEvent::First;
        };
        let ahead = rdt.wrapping_sub(highest);
        if ahead != 0 && ahead < (1 << 31) {
            self.highest = Some(rdt);
            self.remember(rdt, ft);
            return if ahead == 1 {
                SeqEvent::InOrder
            } else {
                SeqEvent::Gap(ahead - 1)
            };
        }
        let behind = highest.wrapping_sub(rdt) as usize;
        if behind >= WINDOW {
            self.reset(rdt, ft);
            return SeqEvent::Reset;
        }
        let slot = *self.slot(rdt);
        if slot.valid && slot.rdt == rdt {
            if slot.ft == ft {
                SeqEvent::Duplicate
            } else {
                self.reset(rdt, ft);
                SeqEvent::Reset
            }
        } else {
            self.remember(rdt, ft);
            SeqEvent::Reordered
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use SeqEvent::*;

    /// Feeds (rdt, ft) pairs where ft = rdt + 1000 unless given.
    fn run(seqs: &[u32]) -> Vec<SeqEvent> {
        let mut t = SequenceTracker::new();
        seqs.iter()
            .map(|&s| t.observe(s, s.wrapping_add(1000)))
            .collect()
    }

    #[test]
    fn in_order() {
        assert_eq!(run(&[5, 6, 7]), [First, InOrder, InOrder]);
    }

    #[test]
    fn gaps_count_skipped_numbers() {
        assert_eq!(
            run(&[1, 2, 5, 6, 16]),
            [First, InOrder, Gap(2), InOrder, Gap(9)]
        );
    }

    #[test]
    fn swap_is_one_gap_then_one_reordered() {
        assert_eq!(run(&[1, 3, 2, 4]), [First, Gap(1), Reordered, InOrder]);
    }

    #[test]
    fn duplicates_of_newest_and_of_older() {
        assert_eq!(
            run(&[1, 2, 2, 3, 1, 3]),
            [First, InOrder, Duplicate, InOrder, Duplicate, Duplicate]
        );
    }

    #[test]
    fn late_record_seen_twice_is_reordered_then_duplicate() {
        assert_eq!(run(&[1, 3, 2, 2]), [First, Gap(1), Reordered, Duplicate]);
    }

    #[test]
    fn wraps_around_u32() {
        assert_eq!(
            run(&[u32::MAX - 1, u32::MAX, 0, 1, 3]),
            [First, InOrder, InOrder, InOrder, Gap(1)]
        );
        assert_eq!(run(&[u32::MAX, 1, 0]), [First, Gap(1), Reordered]);
    }

    #[test]
    fn far_behind_is_a_restart() {
        assert_eq!(
            run(&[100_000, 100_001, 1, 2]),
            [First, InOrder, Reset, InOrder]
        );
    }

    #[test]
    fn restart_with_small_numbers_detected_by_ft_sequence() {
        let mut t = SequenceTracker::new();
        // Old stream 1..=3 with ft 10..; new stream restarts at 1 with new ft.
        assert_eq!(t.observe(1, 10), First);
        assert_eq!(t.observe(2, 11), InOrder);
        assert_eq!(t.observe(3, 12), InOrder);
        assert_eq!(t.observe(1, 20), Reset);
        assert_eq!(t.observe(2, 21), InOrder);
        assert_eq!(t.observe(3, 22), InOrder);
    }

    #[test]
    fn window_edge() {
        let mut t = SequenceTracker::new();
        t.observe(0, 0);
        assert_eq!(t.observe(WINDOW as u32 + 1, 5), Gap(WINDOW as u32));
        // Exactly WINDOW - 1 behind: still tracked, never seen -> reordered.
        assert_eq!(t.observe(2, 2), Reordered);
        // WINDOW behind: treated as a restart.
        assert_eq!(t.observe(1, 1), Reset);
    }
}
