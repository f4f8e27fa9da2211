//! The blackboard: typed entries in flat slots.
//!
//! Port references (`{key}`) are resolved to slot indices when a tree loads, SubTree
//! remapping included, so a node-tick reads an entry by index and never hashes a name.

use crate::value::{Value, ValueType};

/// Index of a blackboard entry.
pub type SlotId = u32;

/// How one port of one node instance is fed.
#[derive(Clone, Debug)]
pub enum Binding {
    /// A constant from the tree file (or the port's default).
    Literal(Value),
    /// A blackboard entry.
    Slot(SlotId),
    /// An optional port left out, with no default.
    Unbound,
}

#[derive(Clone, Debug)]
pub(crate) struct SlotInfo {
    /// Scoped name for messages and `show`, e.g. `acquire_one/target`.
    pub name: String,
    pub ty: ValueType,
}

/// All entries of one loaded tree.
#[derive(Debug, Default)]
pub struct Blackboard {
    values: Vec<Option<Value>>,
    /// Writes so far, per entry: what WasEntryUpdated and SkipUnlessUpdated compare.
    writes: Vec<u64>,
    info: Vec<SlotInfo>,
}

impl Blackboard {
    pub(crate) fn new(info: Vec<SlotInfo>) -> Self {
        Blackboard {
            values: vec![None; info.len()],
            writes: vec![0; info.len()],
            info,
        }
    }

    pub fn get(&self, slot: SlotId) -> Option<&Value> {
        self.values.get(slot as usize).and_then(Option::as_ref)
    }

    /// Stores `value`, converting int to float where the entry is a float. A value of
    /// another type is refused: the loader checked the wiring, so this only catches a
    /// node that writes something other than what its manifest declared.
    pub fn set(&mut self, slot: SlotId, value: Value) -> Result<(), String> {
        let info = &self.info[slot as usize];
        match value.coerce(info.ty) {
            Ok(v) => {
                self.values[slot as usize] = Some(v);
                self.writes[slot as usize] += 1;
                Ok(())
            }
            Err(v) => Err(format!(
                "entry `{}` holds {} but a {} was written",
                info.name,
                info.ty,
                v.ty()
            )),
        }
    }

    /// Stores a value the caller already converted to the entry's type (scripts do):
    /// [`Self::set`] without its conversion.
    #[inline]
    pub(crate) fn put(&mut self, slot: SlotId, value: Value) {
        debug_assert!(value.ty().fits(self.info[slot as usize].ty));
        self.values[slot as usize] = Some(value);
        self.writes[slot as usize] += 1;
    }

    /// Empties an entry (UnsetBlackboard): it reads as never written.
    pub fn clear(&mut self, slot: SlotId) {
        self.values[slot as usize] = None;
    }

    /// The scoped name of entry `slot`, for messages.
    pub fn slot_name(&self, slot: SlotId) -> &str {
        self.info
            .get(slot as usize)
            .map_or("?", |i| i.name.as_str())
    }

    /// How many times entry `slot` was written; `None` while it holds nothing.
    pub fn sequence(&self, slot: SlotId) -> Option<u64> {
        self.get(slot)?;
        Some(self.writes[slot as usize])
    }

    /// Looks an entry up by its scoped name (root-tree entries have plain names).
    pub fn slot_by_name(&self, name: &str) -> Option<SlotId> {
        self.info
            .iter()
            .position(|i| i.name == name)
            .map(|i| i as SlotId)
    }

    pub fn get_by_name(&self, name: &str) -> Option<&Value> {
        self.slot_by_name(name).and_then(|s| self.get(s))
    }

    pub fn set_by_name(&mut self, name: &str, value: Value) -> Result<(), String> {
        let slot = self
            .slot_by_name(name)
            .ok_or_else(|| format!("no blackboard entry `{name}`"))?;
        self.set(slot, value)
    }

    /// (name, type, value) of every entry, for printing.
    pub fn entries(&self) -> impl Iterator<Item = (&str, ValueType, Option<&Value>)> {
        self.info
            .iter()
            .zip(&self.values)
            .map(|(i, v)| (i.name.as_str(), i.ty, v.as_ref()))
    }
}
