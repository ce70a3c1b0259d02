//! Typed blackboard values and their types.
//!
//! Every port and every blackboard key has a [`Type`], fixed when a tree is built; a
//! [`Value`] is what a slot holds at run time. Strings and arrays are reference-counted so
//! copying a value out of the blackboard in a tick never allocates.

use std::any::Any;
use std::fmt;
use std::sync::Arc;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// A pose with the name of the frame it is expressed in.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    pub frame: Arc<str>,
    pub iso: Isometry3<f64>,
}

impl Pose {
    pub fn new(frame: &str, xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Pose {
            frame: frame.into(),
            iso: Isometry3::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
            ),
        }
    }
}

/// A force/torque pair, in newtons and newton-metres.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Wrench {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

/// A user type stored on the blackboard: any `serde` type registered with the registry.
pub trait DataValue: Any + Send + Sync + fmt::Debug {
    /// The value as RON text, for reports and traces.
    fn to_ron(&self) -> String;
    fn as_any(&self) -> &dyn Any;
}

impl<T> DataValue for T
where
    T: serde::Serialize + Any + Send + Sync + fmt::Debug,
{
    fn to_ron(&self) -> String {
        ron::to_string(self).unwrap_or_else(|e| format!("<unserializable: {e}>"))
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// A value held by a blackboard slot or a port literal.
#[derive(Clone, Debug)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(Arc<str>),
    /// A variant of a named enum type (see [`EnumType`]).
    Enum(&'static EnumType, u16),
    /// A vector of any length (joint positions, sensor readings).
    Vector(Arc<[f64]>),
    Vec3(Vector3<f64>),
    Pose(Pose),
    Wrench(Wrench),
    Array(Arc<[Value]>),
    /// A registered serde type, named by [`Type::Data`].
    Data(&'static str, Arc<dyn DataValue>),
}

impl PartialEq for Value {
    fn eq(&self, other: &Self) -> bool {
        use Value::*;
        match (self, other) {
            (Bool(a), Bool(b)) => a == b,
            (Int(a), Int(b)) => a == b,
            (Float(a), Float(b)) => a == b,
            (Str(a), Str(b)) => a == b,
            (Enum(t, a), Enum(u, b)) => t.name == u.name && a == b,
            (Vector(a), Vector(b)) => a == b,
            (Vec3(a), Vec3(b)) => a == b,
            (Pose(a), Pose(b)) => a == b,
            (Wrench(a), Wrench(b)) => a == b,
            (Array(a), Array(b)) => a == b,
            (Data(t, a), Data(u, b)) => t == u && a.to_ron() == b.to_ron(),
            _ => false,
        }
    }
}

/// A named enum type whose values can live on the blackboard and in ports.
#[derive(Debug, PartialEq, Eq)]
pub struct EnumType {
    pub name: &'static str,
    pub variants: &'static [&'static str],
}

impl EnumType {
    pub fn index_of(&self, variant: &str) -> Option<u16> {
        self.variants
            .iter()
            .position(|v| *v == variant)
            .map(|i| i as u16)
    }
}

/// The result a `Precondition` returns when its condition is false.
pub static STATUS_ENUM: EnumType = EnumType {
    name: "Status",
    variants: &["Success", "Failure", "Running", "Skipped"],
};

/// The type of a port or blackboard key.
#[derive(Clone, Debug, PartialEq)]
pub enum Type {
    Bool,
    Int,
    Float,
    Str,
    Enum(&'static EnumType),
    Vector,
    Vec3,
    Pose,
    Wrench,
    Array(Box<Type>),
    Data(&'static str),
    /// A device of the rig, named by a string literal; the string is its kind (`"hand"`).
    Device(&'static str),
    /// A condition over blackboard keys (see [`crate::tree::expr`]); literal only.
    Expr,
    /// A script: statements that assign blackboard keys (see [`crate::tree::expr`]).
    Script,
    /// A file path, held as a string. A relative path written in a tree file is resolved
    /// against that file's directory when the tree is validated, so a tree runs the same
    /// from any working directory.
    Path,
    /// Accepts any value (used by `SetBlackboard`'s `value`).
    Any,
}

impl Type {
    /// Whether a value of type `from` may be stored where `self` is expected.
    /// Integers widen to floats; nothing else converts implicitly.
    pub fn accepts(&self, from: &Type) -> bool {
        match (self, from) {
            (Type::Any, _) | (_, Type::Any) => true,
            (Type::Float, Type::Int) => true,
            (Type::Path, Type::Str) | (Type::Str, Type::Path) => true,
            (Type::Array(a), Type::Array(b)) => a.accepts(b),
            // A list of numbers written in a file is a vector (LoopDouble reads one).
            (Type::Array(a), Type::Vector) => **a == Type::Float,
            (a, b) => a == b,
        }
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Type::Bool => f.write_str("bool"),
            Type::Int => f.write_str("int"),
            Type::Float => f.write_str("float"),
            Type::Str => f.write_str("string"),
            Type::Enum(e) => write!(f, "{}", e.name),
            Type::Vector => f.write_str("vector"),
            Type::Vec3 => f.write_str("vec3"),
            Type::Pose => f.write_str("pose"),
            Type::Wrench => f.write_str("wrench"),
            Type::Array(t) => write!(f, "[{t}]"),
            Type::Data(n) => f.write_str(n),
            Type::Device(k) => write!(f, "{k} device"),
            Type::Expr => f.write_str("condition"),
            Type::Script => f.write_str("script"),
            Type::Path => f.write_str("path"),
            Type::Any => f.write_str("any"),
        }
    }
}

impl Type {
    /// The type's name with its article: "a float", "an int".
    pub fn with_article(&self) -> String {
        let name = self.to_string();
        let vowel = name.starts_with(['a', 'e', 'i', 'o', 'u', 'A', 'E', 'I', 'O', 'U']);
        format!("{} {name}", if vowel { "an" } else { "a" })
    }
}

impl Value {
    /// The type of this value (an empty array is an array of `Any`).
    pub fn ty(&self) -> Type {
        match self {
            Value::Bool(_) => Type::Bool,
            Value::Int(_) => Type::Int,
            Value::Float(_) => Type::Float,
            Value::Str(_) => Type::Str,
            Value::Enum(t, _) => Type::Enum(t),
            Value::Vector(_) => Type::Vector,
            Value::Vec3(_) => Type::Vec3,
            Value::Pose(_) => Type::Pose,
            Value::Wrench(_) => Type::Wrench,
            Value::Array(items) => {
                Type::Array(Box::new(items.first().map(Value::ty).unwrap_or(Type::Any)))
            }
            Value::Data(n, _) => Type::Data(n),
        }
    }

    /// Whether the value may be stored where `ty` is expected ([`Type::accepts`] for a
    /// value: ints widen to floats). Allocates nothing, unlike comparing [`Value::ty`].
    pub fn fits(&self, ty: &Type) -> bool {
        match (self, ty) {
            (_, Type::Any) => true,
            (Value::Bool(_), Type::Bool)
            | (Value::Int(_), Type::Int | Type::Float)
            | (Value::Float(_), Type::Float)
            | (Value::Str(_), Type::Str | Type::Path)
            | (Value::Vector(_), Type::Vector)
            | (Value::Vec3(_), Type::Vec3)
            | (Value::Pose(_), Type::Pose)
            | (Value::Wrench(_), Type::Wrench) => true,
            (Value::Enum(e, _), Type::Enum(t)) => e.name == t.name,
            (Value::Array(items), Type::Array(t)) => items.iter().all(|v| v.fits(t)),
            (Value::Data(n, _), Type::Data(m)) => n == m,
            _ => false,
        }
    }

    /// The number, for an int or a float.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(x) => Some(*x),
            _ => None,
        }
    }

    /// Converts the value to `ty` where the conversion is implicit (int to float).
    pub fn coerce(self, ty: &Type) -> Value {
        match (self, ty) {
            (Value::Int(i), Type::Float) => Value::Float(i as f64),
            (Value::Array(items), Type::Array(inner)) if **inner == Type::Float => Value::Array(
                items
                    .iter()
                    .map(|v| v.clone().coerce(inner))
                    .collect::<Vec<_>>()
                    .into(),
            ),
            (v, _) => v,
        }
    }

    /// A JSON rendering for reports and traces.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        match self {
            Value::Bool(b) => json!(b),
            Value::Int(i) => json!(i),
            Value::Float(x) => json!(x),
            Value::Str(s) => json!(&**s),
            Value::Enum(t, i) => json!(t.variants[*i as usize]),
            Value::Vector(v) => json!(&**v),
            Value::Vec3(v) => json!([v.x, v.y, v.z]),
            Value::Pose(p) => {
                let t = p.iso.translation.vector;
                let (r, pi, y) = p.iso.rotation.euler_angles();
                json!({"frame": &*p.frame, "xyz": [t.x, t.y, t.z], "rpy": [r, pi, y]})
            }
            Value::Wrench(w) => json!({
                "force": [w.force.x, w.force.y, w.force.z],
                "torque": [w.torque.x, w.torque.y, w.torque.z]
            }),
            Value::Array(items) => {
                serde_json::Value::Array(items.iter().map(Value::to_json).collect())
            }
            Value::Data(_, d) => json!(d.to_ron()),
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Str(s) => write!(f, "{s:?}"),
            Value::Enum(t, i) => f.write_str(t.variants[*i as usize]),
            Value::Data(_, d) => f.write_str(&d.to_ron()),
            other => write!(f, "{}", other.to_json()),
        }
    }
}

/// A Rust type that can be read from and written to a port.
pub trait PortValue: Sized {
    fn port_type() -> Type;
    fn from_value(v: &Value) -> Option<Self>;
    fn into_value(self) -> Value;
}

macro_rules! port_value {
    ($t:ty, $variant:ident, $ty:expr) => {
        impl PortValue for $t {
            fn port_type() -> Type {
                $ty
            }
            fn from_value(v: &Value) -> Option<Self> {
                match v {
                    Value::$variant(x) => Some(x.clone()),
                    _ => None,
                }
            }
            fn into_value(self) -> Value {
                Value::$variant(self)
            }
        }
    };
}

port_value!(bool, Bool, Type::Bool);
port_value!(i64, Int, Type::Int);
port_value!(Arc<str>, Str, Type::Str);
port_value!(Arc<[f64]>, Vector, Type::Vector);
port_value!(Vector3<f64>, Vec3, Type::Vec3);
port_value!(Pose, Pose, Type::Pose);
port_value!(Wrench, Wrench, Type::Wrench);

impl PortValue for f64 {
    fn port_type() -> Type {
        Type::Float
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Float(x) => Some(*x),
            Value::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
    fn into_value(self) -> Value {
        Value::Float(self)
    }
}

impl PortValue for Value {
    fn port_type() -> Type {
        Type::Any
    }
    fn from_value(v: &Value) -> Option<Self> {
        Some(v.clone())
    }
    fn into_value(self) -> Value {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_widen_to_floats_and_nothing_else_converts() {
        assert!(Type::Float.accepts(&Type::Int));
        assert!(!Type::Int.accepts(&Type::Float));
        assert!(!Type::Str.accepts(&Type::Bool));
        assert_eq!(Value::Int(3).coerce(&Type::Float), Value::Float(3.0));
    }

    #[test]
    fn a_value_fits_the_types_that_accept_its_own() {
        let values = [
            Value::Bool(true),
            Value::Int(1),
            Value::Float(1.5),
            Value::Str("a".into()),
            Value::Array(vec![Value::Int(1), Value::Int(2)].into()),
            Value::Array(Vec::new().into()),
            Value::Enum(&STATUS_ENUM, 1),
        ];
        let types = [
            Type::Bool,
            Type::Int,
            Type::Float,
            Type::Str,
            Type::Array(Box::new(Type::Float)),
            Type::Array(Box::new(Type::Int)),
            Type::Enum(&STATUS_ENUM),
            Type::Any,
        ];
        for v in &values {
            for t in &types {
                assert_eq!(v.fits(t), t.accepts(&v.ty()), "{v:?} in {t}");
            }
        }
    }

    #[test]
    fn pose_json_has_frame_and_position() {
        let p = Value::Pose(Pose::new("world", [0.5, 0.0, 0.1], [0.0, 0.0, 0.0]));
        let j = p.to_json();
        assert_eq!(j["frame"], "world");
        assert_eq!(j["xyz"][0], 0.5);
    }
}
