//! Ports: the declared inputs and outputs of a node kind, and their bound form in a tree.
//!
//! A node kind declares its ports ([`PortSpec`]); in a tree each port is bound either to a
//! literal or to a blackboard slot. A bound port is typed ([`Input<T>`], [`Output<T>`]), so
//! a leaf reads an `f64` or a `Pose`, never a string it must parse.

use std::marker::PhantomData;

use super::blackboard::{Blackboard, SlotId, TypeMismatch};
use super::value::{PortValue, Type, Value};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    Input,
    Output,
    InOut,
}

/// A port declared by a node kind.
#[derive(Clone, Debug)]
pub struct PortSpec {
    pub name: &'static str,
    pub direction: Direction,
    pub ty: Type,
    /// Used when the tree does not set the port; `None` makes the port required.
    pub default: Option<Value>,
    pub doc: &'static str,
    /// For a device port: whether the node sends commands to the device (and so may not
    /// share it with a parallel branch) or only reads its state.
    pub commands_device: bool,
    /// For a number: the inclusive range a literal must lie in, checked when the tree is
    /// validated.
    pub range: Option<(f64, f64)>,
    /// The port takes a literal only (counts, durations, options fixed when the tree is
    /// built), never a blackboard key.
    pub literal_only: bool,
    /// A vector with one entry per joint of the device bound to this other port, each
    /// within that joint's limits: checked against the rig when the tree is validated.
    pub joints_of: Option<&'static str>,
}

impl PortSpec {
    pub fn input(name: &'static str, ty: Type, doc: &'static str) -> Self {
        PortSpec {
            name,
            direction: Direction::Input,
            ty,
            default: None,
            doc,
            commands_device: false,
            range: None,
            literal_only: false,
            joints_of: None,
        }
    }

    /// One entry per joint of the device on port `device`, within its limits.
    pub fn one_per_joint_of(mut self, device: &'static str) -> Self {
        self.joints_of = Some(device);
        self
    }

    /// An input that takes a literal only.
    pub fn literal(name: &'static str, ty: Type, doc: &'static str) -> Self {
        PortSpec {
            literal_only: true,
            ..Self::input(name, ty, doc)
        }
    }

    pub fn output(name: &'static str, ty: Type, doc: &'static str) -> Self {
        PortSpec {
            direction: Direction::Output,
            ..Self::input(name, ty, doc)
        }
    }

    pub fn inout(name: &'static str, ty: Type, doc: &'static str) -> Self {
        PortSpec {
            direction: Direction::InOut,
            ..Self::input(name, ty, doc)
        }
    }

    /// A device the node commands (`kind` as in rig files: "hand", "arm", ...).
    pub fn commanded_device(name: &'static str, kind: &'static str, doc: &'static str) -> Self {
        PortSpec {
            commands_device: true,
            ..Self::input(name, Type::Device(kind), doc)
        }
    }

    /// A device the node only reads.
    pub fn read_device(name: &'static str, kind: &'static str, doc: &'static str) -> Self {
        Self::input(name, Type::Device(kind), doc)
    }

    /// Literals must lie in `lo..=hi`.
    pub fn with_range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }

    pub fn with_default(mut self, v: impl Into<Value>) -> Self {
        self.default = Some(v.into());
        self
    }
}

impl From<f64> for Value {
    fn from(x: f64) -> Self {
        Value::Float(x)
    }
}
impl From<i64> for Value {
    fn from(x: i64) -> Self {
        Value::Int(x)
    }
}
impl From<bool> for Value {
    fn from(x: bool) -> Self {
        Value::Bool(x)
    }
}
impl From<&str> for Value {
    fn from(x: &str) -> Self {
        Value::Str(x.into())
    }
}

/// How a port is bound in a built tree.
#[derive(Clone, Debug)]
pub enum Binding {
    Literal(Value),
    Slot(SlotId),
}

/// Why reading a port failed at run time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PortError {
    #[error("blackboard key `{0}` has no value yet")]
    Unset(String),
    #[error("blackboard key `{key}` holds a {found}, expected {expected}")]
    WrongType {
        key: String,
        found: Type,
        expected: Type,
    },
}

/// A typed input port bound to a literal or a slot.
#[derive(Debug, Clone)]
pub struct Input<T> {
    binding: Binding,
    _t: PhantomData<fn() -> T>,
}

impl<T: PortValue> Input<T> {
    pub fn new(binding: Binding) -> Self {
        Input {
            binding,
            _t: PhantomData,
        }
    }

    pub fn literal(v: T) -> Self {
        Self::new(Binding::Literal(v.into_value()))
    }

    /// Reads the value. Copies are cheap: strings, vectors and arrays are reference-counted.
    pub fn get(&self, bb: &Blackboard) -> Result<T, PortError> {
        let v = self.value(bb)?;
        T::from_value(v).ok_or_else(|| self.type_error(bb, v))
    }

    /// Reads the raw value without converting it.
    pub fn value<'a>(&'a self, bb: &'a Blackboard) -> Result<&'a Value, PortError> {
        match &self.binding {
            Binding::Literal(v) => Ok(v),
            Binding::Slot(s) => bb
                .get(*s)
                .ok_or_else(|| PortError::Unset(bb.name(*s).to_string())),
        }
    }

    /// The slot this port reads, if it is bound to one.
    pub fn slot(&self) -> Option<SlotId> {
        match self.binding {
            Binding::Slot(s) => Some(s),
            Binding::Literal(_) => None,
        }
    }

    fn type_error(&self, bb: &Blackboard, v: &Value) -> PortError {
        PortError::WrongType {
            key: self
                .slot()
                .map(|s| bb.name(s).to_string())
                .unwrap_or_default(),
            found: v.ty(),
            expected: T::port_type(),
        }
    }
}

/// A typed output port bound to a slot (or to nothing, when the tree ignores the output).
#[derive(Debug, Clone)]
pub struct Output<T> {
    slot: Option<SlotId>,
    _t: PhantomData<fn(T)>,
}

impl<T: PortValue> Output<T> {
    pub fn new(slot: Option<SlotId>) -> Self {
        Output {
            slot,
            _t: PhantomData,
        }
    }

    /// Writes the output, if the tree connected it. Refused (see [`Blackboard::set`]) only
    /// when the value does not fit the key, which validation rules out for typed ports.
    pub fn set(&self, bb: &mut Blackboard, v: T) -> Result<(), TypeMismatch> {
        match self.slot {
            Some(s) => bb.set(s, v.into_value()),
            None => Ok(()),
        }
    }

    pub fn slot(&self) -> Option<SlotId> {
        self.slot
    }
}
