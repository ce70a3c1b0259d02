//! Converting literals written in a tree file to typed values.

use std::sync::Arc;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::source::{Diagnostic, Sources};
use super::syntax::{Ast, AstKind, Field};
use crate::tree::registry::Registry;
use crate::tree::value::{Pose, Type, Value, Wrench};

/// Converts `ast` to a value of type `ty`. `Type::Any` infers the type from the literal.
pub fn to_value(
    ast: &Ast,
    ty: &Type,
    registry: &Registry,
    sources: &Sources,
) -> Result<Value, Diagnostic> {
    let wrong = |expected: &dyn std::fmt::Display| {
        Diagnostic::new(
            ast.span,
            format!("expected {expected}, found {}", ast.describe()),
        )
    };
    Ok(match (ty, &ast.kind) {
        (Type::Bool, AstKind::Bool(b)) => Value::Bool(*b),
        (Type::Int, AstKind::Int(i)) => Value::Int(*i),
        (Type::Float, AstKind::Int(i)) => Value::Float(*i as f64),
        (Type::Float, AstKind::Float(x)) => Value::Float(*x),
        (Type::Str | Type::Device(_) | Type::Expr | Type::Script | Type::Path, AstKind::Str(s)) => {
            Value::Str(s.as_str().into())
        }
        (Type::Enum(e), AstKind::Ident(v) | AstKind::Str(v)) => match e.index_of(v) {
            Some(i) => Value::Enum(e, i),
            None => {
                return Err(
                    Diagnostic::new(ast.span, format!("`{v}` is not a {}", e.name))
                        .with_help(format!("expected one of: {}", e.variants.join(", "))),
                );
            }
        },
        (Type::Vector, AstKind::List(items)) => {
            let xs = items.iter().map(number).collect::<Result<Vec<_>, _>>()?;
            Value::Vector(xs.into())
        }
        (Type::Vec3, _) => Value::Vec3(vec3(ast)?),
        (
            Type::Pose,
            AstKind::Struct {
                name: Some((n, _)),
                fields,
            },
        ) if n == "Pose" => Value::Pose(pose(fields)?),
        (
            Type::Wrench,
            AstKind::Struct {
                name: Some((n, _)),
                fields,
            },
        ) if n == "Wrench" => {
            let mut w = Wrench::default();
            for (name, value) in named(fields, &["force", "torque"])? {
                let v = vec3(value)?;
                if name == "force" {
                    w.force = v
                } else {
                    w.torque = v
                }
            }
            Value::Wrench(w)
        }
        (Type::Array(inner), AstKind::List(items)) => {
            let vs = items
                .iter()
                .map(|i| to_value(i, inner, registry, sources))
                .collect::<Result<Vec<_>, _>>()?;
            Value::Array(vs.into())
        }
        (Type::Data(name), _) => {
            let parse = registry.data_parser(name).ok_or_else(|| {
                Diagnostic::new(ast.span, format!("type `{name}` is not registered"))
            })?;
            parse(sources.text(ast.span))
                .map_err(|e| Diagnostic::new(ast.span, format!("not a valid {name}: {e}")))?
        }
        (Type::Any, _) => infer(ast, registry, sources)?,
        (Type::Pose, _) => {
            return Err(wrong(
                &"a pose, e.g. Pose(frame: \"world\", xyz: (0.5, 0.0, 0.1), rpy: (0.0, 0.0, 0.0))",
            ));
        }
        (Type::Wrench, _) => {
            return Err(wrong(
                &"a wrench, e.g. Wrench(force: (0, 0, -9.8), torque: (0, 0, 0))",
            ));
        }
        (Type::Vector, _) => return Err(wrong(&"a vector of numbers, e.g. [0.1, 0.2]")),
        (Type::Device(kind), _) => {
            return Err(wrong(&format!("the name of a {kind} device, as a string")));
        }
        (Type::Expr, _) => return Err(wrong(&"a condition, as a string")),
        (Type::Script, _) => return Err(wrong(&"a script, as a string")),
        (t, _) => return Err(wrong(t)),
    })
}

/// Infers the type of a literal that has no declared type (initial blackboard values,
/// `SetBlackboard.value`, Switch cases).
fn infer(ast: &Ast, registry: &Registry, sources: &Sources) -> Result<Value, Diagnostic> {
    let ty = match &ast.kind {
        AstKind::Bool(_) => Type::Bool,
        AstKind::Int(_) => Type::Int,
        AstKind::Float(_) => Type::Float,
        AstKind::Str(_) => Type::Str,
        AstKind::Struct {
            name: Some((n, _)), ..
        } if n == "Pose" => Type::Pose,
        AstKind::Struct {
            name: Some((n, _)), ..
        } if n == "Wrench" => Type::Wrench,
        AstKind::Struct {
            name: Some((n, _)), ..
        } if n == "Vec3" => Type::Vec3,
        AstKind::Struct { name: None, fields } if fields.len() == 3 => Type::Vec3,
        AstKind::List(items) if !items.is_empty() && items.iter().all(|i| number(i).is_ok()) => {
            Type::Vector
        }
        AstKind::List(items) => match items.first() {
            Some(first) => {
                let t = infer(first, registry, sources)?.ty();
                return to_value(ast, &Type::Array(Box::new(t)), registry, sources);
            }
            None => return Ok(Value::Array(Arc::from(Vec::new()))),
        },
        _ => {
            return Err(Diagnostic::new(ast.span, format!("cannot tell the type of {}", ast.describe())).with_help(
                "write a bool, number, string, Vec3(x, y, z), Pose(...), Wrench(...) or a list of these",
            ));
        }
    };
    to_value(ast, &ty, registry, sources)
}

fn number(ast: &Ast) -> Result<f64, Diagnostic> {
    match ast.kind {
        AstKind::Int(i) => Ok(i as f64),
        AstKind::Float(x) => Ok(x),
        _ => Err(Diagnostic::new(
            ast.span,
            format!("expected a number, found {}", ast.describe()),
        )),
    }
}

fn numbers<const N: usize>(ast: &Ast) -> Result<[f64; N], Diagnostic> {
    let items: Vec<&Ast> = match &ast.kind {
        AstKind::Struct { name: None, fields } | AstKind::Struct { fields, .. }
            if fields.iter().all(|f| matches!(f, Field::Positional(_))) =>
        {
            super::syntax::positional(fields)
        }
        AstKind::List(items) => items.iter().collect(),
        _ => {
            return Err(Diagnostic::new(
                ast.span,
                format!("expected {N} numbers, found {}", ast.describe()),
            ));
        }
    };
    if items.len() != N {
        return Err(Diagnostic::new(
            ast.span,
            format!("expected {N} numbers, found {}", items.len()),
        ));
    }
    let mut out = [0.0; N];
    for (o, a) in out.iter_mut().zip(items) {
        *o = number(a)?;
    }
    Ok(out)
}

fn vec3(ast: &Ast) -> Result<Vector3<f64>, Diagnostic> {
    numbers::<3>(ast).map(Vector3::from)
}

/// The named fields of a struct literal, refusing unknown and positional ones.
fn named<'a>(fields: &'a [Field], allowed: &[&str]) -> Result<Vec<(&'a str, &'a Ast)>, Diagnostic> {
    let mut out = Vec::new();
    for f in fields {
        match f {
            Field::Named {
                name,
                name_span,
                value,
            } => {
                if !allowed.contains(&name.as_str()) {
                    return Err(
                        Diagnostic::new(*name_span, format!("unknown field `{name}`"))
                            .with_help(format!("expected one of: {}", allowed.join(", "))),
                    );
                }
                out.push((name.as_str(), value));
            }
            Field::Positional(v) => {
                return Err(
                    Diagnostic::new(v.span, "expected a named field (`name: value`)")
                        .with_help(format!("fields: {}", allowed.join(", "))),
                );
            }
        }
    }
    Ok(out)
}

/// `Pose(frame: "world", xyz: (x, y, z), rpy: (r, p, y))` or with `quat: (w, x, y, z)`.
fn pose(fields: &[Field]) -> Result<Pose, Diagnostic> {
    let mut frame: Arc<str> = "world".into();
    let mut xyz = Vector3::zeros();
    let mut rot = UnitQuaternion::identity();
    let mut seen_rot = false;
    for (name, value) in named(fields, &["frame", "xyz", "rpy", "quat"])? {
        match name {
            "frame" => match &value.kind {
                AstKind::Str(s) => frame = s.as_str().into(),
                _ => {
                    return Err(Diagnostic::new(
                        value.span,
                        "expected the frame's name as a string",
                    ));
                }
            },
            "xyz" => xyz = vec3(value)?,
            "rpy" | "quat" => {
                if seen_rot {
                    return Err(Diagnostic::new(
                        value.span,
                        "give the rotation once, as `rpy` or `quat`",
                    ));
                }
                seen_rot = true;
                rot = if name == "rpy" {
                    let [r, p, y] = numbers::<3>(value)?;
                    UnitQuaternion::from_euler_angles(r, p, y)
                } else {
                    let [w, x, y, z] = numbers::<4>(value)?;
                    let q = Quaternion::new(w, x, y, z);
                    if q.norm() < 1e-9 {
                        return Err(Diagnostic::new(
                            value.span,
                            "a zero quaternion is not a rotation",
                        ));
                    }
                    UnitQuaternion::from_quaternion(q)
                };
            }
            _ => unreachable!(),
        }
    }
    Ok(Pose {
        frame,
        iso: Isometry3::from_parts(Translation3::from(xyz), rot),
    })
}

#[cfg(test)]
mod tests {
    use super::super::source::FileId;
    use super::super::syntax::parse;
    use super::*;

    fn lit(src: &str, ty: Type) -> Result<Value, Diagnostic> {
        let mut s = Sources::default();
        s.add("t.ron", src.to_string());
        let ast = parse(FileId(0), src).unwrap();
        to_value(&ast, &ty, &Registry::empty(), &s)
    }

    #[test]
    fn typed_literals_convert() {
        assert_eq!(lit("3", Type::Float).unwrap(), Value::Float(3.0));
        assert!(
            lit("3.5", Type::Int)
                .unwrap_err()
                .message
                .contains("expected int, found a float")
        );
        let Value::Pose(p) = lit(
            "Pose(frame: \"table\", xyz: (1, 2, 3), rpy: (0, 0, 1.5707963267948966))",
            Type::Pose,
        )
        .unwrap() else {
            panic!()
        };
        assert_eq!(&*p.frame, "table");
        assert!((p.iso.translation.vector - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        assert!((p.iso.rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(
            lit("[1, 2.5]", Type::Any).unwrap(),
            Value::Vector(vec![1.0, 2.5].into())
        );
        assert_eq!(
            lit("(1, 2, 3)", Type::Any).unwrap(),
            Value::Vec3(Vector3::new(1.0, 2.0, 3.0))
        );
        assert!(
            lit("Pose(xyz: (1, 2))", Type::Pose)
                .unwrap_err()
                .message
                .contains("expected 3 numbers")
        );
        assert!(
            lit("Pose(pos: (1, 2, 3))", Type::Pose)
                .unwrap_err()
                .message
                .contains("unknown field `pos`")
        );
    }
}
