//! The blackboard: typed slots shared by the nodes of a tree.
//!
//! Keys are resolved to slot indices when a tree is built, so a read or write in a tick is
//! an index, never a string lookup. A subtree's scoped blackboard is a set of private slots
//! plus the slots its invocation remaps to its parent's keys: scoping is resolved at build
//! time too (see `file::compile`), and at run time there is one flat table.

use super::value::{Type, Value};

/// A write refused because the value's type does not fit the slot's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("blackboard key `{key}` is {}, it cannot hold {}", slot.with_article(), value.with_article())]
pub struct TypeMismatch {
    pub key: String,
    pub slot: Type,
    pub value: Type,
}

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

/// Finds the slots written since the last look, by their versions (no value is copied).
#[derive(Debug, Default)]
pub struct ChangeTracker {
    /// The version of each slot at the last look; `None` before its value was first seen.
    seen: Vec<Option<u64>>,
}

impl ChangeTracker {
    /// The slots written since the previous call (every slot holding a value, the first
    /// time), with their scoped names and new values.
    pub fn changed<'a>(
        &'a mut self,
        bb: &'a Blackboard,
    ) -> impl Iterator<Item = (SlotId, &'a str, &'a Value)> + 'a {
        self.seen.resize(bb.slots.len(), None);
        bb.slots
            .iter()
            .zip(self.seen.iter_mut())
            .enumerate()
            .filter_map(|(i, (slot, seen))| {
                let value = slot.value.as_ref()?;
                if *seen == Some(slot.version) {
                    return None;
                }
                *seen = Some(slot.version);
                Some((SlotId(i as u32), slot.name.as_str(), value))
            })
    }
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
            // An initial value counts as a write (BT.CPP's entries are set once).
            version: initial.is_some() as u64,
            value: initial,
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

    /// Writes a value. Validation proves every write of a built tree fits its slot; the
    /// check here keeps that true for values no validator saw (a plugin's leaf, a tool), so
    /// a slot never holds a value of another type than its own.
    pub fn set(&mut self, slot: SlotId, value: Value) -> Result<(), TypeMismatch> {
        let s = &mut self.slots[slot.0 as usize];
        if !value.fits(&s.ty) {
            return Err(TypeMismatch {
                key: s.name.clone(),
                slot: s.ty.clone(),
                value: value.ty(),
            });
        }
        s.value = Some(value.coerce(&s.ty));
        s.version += 1;
        Ok(())
    }

    /// Removes a slot's value (BT.CPP's UnsetBlackboard): reads then find it unset.
    pub fn unset(&mut self, slot: SlotId) {
        let s = &mut self.slots[slot.0 as usize];
        if s.value.take().is_some() {
            s.version += 1;
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_change_tracker_reports_initial_values_once_then_each_write() {
        let mut bb = Blackboard::new();
        let a = bb.add_slot("a", Type::Int, Some(Value::Int(1)));
        let b = bb.add_slot("b", Type::Int, None);
        let mut t = ChangeTracker::default();
        let names = |t: &mut ChangeTracker, bb: &Blackboard| {
            t.changed(bb)
                .map(|(_, n, _)| n.to_string())
                .collect::<Vec<_>>()
        };
        assert_eq!(names(&mut t, &bb), ["a"]);
        assert!(names(&mut t, &bb).is_empty());
        bb.set(b, Value::Int(2)).unwrap();
        assert_eq!(names(&mut t, &bb), ["b"]);
        bb.set(a, Value::Int(3)).unwrap();
        bb.set(a, Value::Int(4)).unwrap();
        assert_eq!(names(&mut t, &bb), ["a"]);
    }

    #[test]
    fn a_write_of_another_type_is_refused_and_the_slot_keeps_its_value() {
        let mut bb = Blackboard::new();
        let n = bb.add_slot("n", Type::Int, Some(Value::Int(1)));
        let e = bb.set(n, Value::Float(2.5)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "blackboard key `n` is an int, it cannot hold a float"
        );
        assert_eq!(bb.get(n), Some(&Value::Int(1)));
        assert_eq!(
            bb.version(n),
            1,
            "the initial value is one write, the refused one none"
        );
        let x = bb.add_slot("x", Type::Float, None);
        assert_eq!(bb.version(x), 0, "no initial value, no write");
        bb.set(x, Value::Int(2)).unwrap();
        assert_eq!(bb.get(x), Some(&Value::Float(2.0)), "ints widen to floats");
    }
}
