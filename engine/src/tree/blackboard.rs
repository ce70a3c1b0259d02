//! The blackboard: typed slots shared by the nodes of a tree.
//!
//! Keys are resolved to slot indices when a tree is built, so a read or write in a tick is
//! an index, never a string lookup. A subtree's scoped blackboard is a set of private slots
//! plus the slots its invocation remaps to its parent's keys: scoping is resolved at build
//! time too (see `file::compile`), and at run time there is one flat table.

use super::value::{Type, Value};

/// Index of a blackboard slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SlotId(pub u32);

#[derive(Debug)]
struct Slot {
    name: String,
    ty: Type,
    value: Option<Value>,
    /// Bumped on every write; lets observers see changes without copying values.
    version: u64,
}

/// The typed slots of one tree instance.
#[derive(Debug, Default)]
pub struct Blackboard {
    slots: Vec<Slot>,
}

impl Blackboard {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a slot. `name` is its fully scoped name (`Pick/target` for a subtree's key).
    pub fn add_slot(
        &mut self,
        name: impl Into<String>,
        ty: Type,
        initial: Option<Value>,
    ) -> SlotId {
        self.slots.push(Slot {
            name: name.into(),
            ty,
            value: initial,
            version: 0,
        });
        SlotId(self.slots.len() as u32 - 1)
    }

    pub fn len(&self) -> usize {
        self.slots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    pub fn get(&self, slot: SlotId) -> Option<&Value> {
        self.slots[slot.0 as usize].value.as_ref()
    }

    /// Writes a value; the type was checked when the tree was built.
    pub fn set(&mut self, slot: SlotId, value: Value) {
        let s = &mut self.slots[slot.0 as usize];
        s.value = Some(value.coerce(&s.ty));
        s.version += 1;
    }

    pub fn name(&self, slot: SlotId) -> &str {
        &self.slots[slot.0 as usize].name
    }

    pub fn ty(&self, slot: SlotId) -> &Type {
        &self.slots[slot.0 as usize].ty
    }

    pub fn version(&self, slot: SlotId) -> u64 {
        self.slots[slot.0 as usize].version
    }

    /// Looks a slot up by its scoped name (for tests, reports and tools; not for ticks).
    pub fn find(&self, name: &str) -> Option<SlotId> {
        self.slots
            .iter()
            .position(|s| s.name == name)
            .map(|i| SlotId(i as u32))
    }

    /// Every slot with its scoped name and current value.
    pub fn entries(&self) -> impl Iterator<Item = (SlotId, &str, Option<&Value>)> {
        self.slots
            .iter()
            .enumerate()
            .map(|(i, s)| (SlotId(i as u32), s.name.as_str(), s.value.as_ref()))
    }

    /// The blackboard as a JSON object of the slots that hold a value.
    pub fn to_json(&self) -> serde_json::Value {
        let mut map = serde_json::Map::new();
        for (_, name, value) in self.entries() {
            if let Some(v) = value {
                map.insert(name.to_string(), v.to_json());
            }
        }
        serde_json::Value::Object(map)
    }
}
