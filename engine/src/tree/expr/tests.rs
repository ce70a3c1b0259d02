use super::*;
use crate::tree::value::Value;

static GRIP: EnumType = EnumType {
    name: "Grip",
    variants: &["Open", "Closed"],
};

fn board() -> (
    Blackboard,
    impl FnMut(&str, bool) -> Result<(SlotId, Type), String>,
) {
    let mut bb = Blackboard::new();
    let f = bb.add_slot("force", Type::Float, Some(Value::Float(3.0)));
    let n = bb.add_slot("attempts", Type::Int, Some(Value::Int(2)));
    let d = bb.add_slot("dropped", Type::Bool, Some(Value::Bool(false)));
    let g = bb.add_slot("grip", Type::Enum(&GRIP), Some(Value::Enum(&GRIP, 1)));
    let p = bb.add_slot("pose", Type::Pose, None);
    let l = bb.add_slot("label", Type::Str, None);
    let resolve = move |k: &str, _root: bool| match k {
        "force" => Ok((f, Type::Float)),
        "attempts" => Ok((n, Type::Int)),
        "dropped" => Ok((d, Type::Bool)),
        "grip" => Ok((g, Type::Enum(&GRIP))),
        "pose" => Ok((p, Type::Pose)),
        "label" => Ok((l, Type::Str)),
        _ => Err(format!("unknown key `{k}`")),
    };
    (bb, resolve)
}

fn check(src: &str) -> Result<bool, ExprError> {
    let (mut bb, mut r) = board();
    Ok(Expr::compile(src, &mut r)?.eval(&mut bb).unwrap())
}

#[test]
fn comparisons_and_logic_evaluate_on_typed_values() {
    assert!(check("{force} > 2.5 && !{dropped}").unwrap());
    assert!(!check("{force} > 2.5 && {dropped}").unwrap());
    assert!(check("{attempts} >= 3 || {grip} == Closed").unwrap());
    assert!(check("{attempts} * 2 == 4").unwrap());
    assert!(
        check("{attempts} < {force}").unwrap(),
        "int widens to float"
    );
    assert!(check("not ({force} - 1 < 0) and true").unwrap());
    assert!(
        check("(1 + 2) * 3 == 9 && 1 + 2 * 3 == 7").unwrap(),
        "precedence"
    );
}

#[test]
fn type_errors_are_located() {
    let e = check("{force} > 2 && {grip} == Ajar").unwrap_err();
    assert_eq!(e.offset, 25);
    assert!(e.message.contains("not a variant of Grip"), "{}", e.message);
    let e = check("{force} + 1").unwrap_err();
    assert!(e.message.contains("must be a bool"));
    let e = check("{force} == \"heavy\"").unwrap_err();
    assert!(e.message.contains("cannot compare float with string"));
    let e = check("{pose} == 1").unwrap_err();
    assert!(e.message.contains("is a pose"));
    let e = check("{forse} > 1").unwrap_err();
    assert_eq!((e.offset, e.len), (0, 7));
    let e = check("force > 1").unwrap_err();
    assert!(e.message.contains("written `{force}`"));
    assert!(
        check("({force} > 1")
            .unwrap_err()
            .message
            .contains("unclosed")
    );
    assert!(
        check("{force} > ")
            .unwrap_err()
            .message
            .contains("ends too early")
    );
}

#[test]
fn unset_keys_fail_at_run_time_with_their_name() {
    let mut bb = Blackboard::new();
    let s = bb.add_slot("x", Type::Int, None);
    let mut r = |_: &str, _: bool| Ok((s, Type::Int));
    let e = Expr::compile("{x} == 1", &mut r).unwrap();
    assert_eq!(e.eval(&mut bb), Err(EvalError::Unset("x".into())));
}

fn eval_with(src: &str, ty: Type, value: Value) -> Result<bool, EvalError> {
    let mut bb = Blackboard::new();
    let s = bb.add_slot("x", ty.clone(), Some(value));
    let mut r = |_: &str, _: bool| Ok((s, ty.clone()));
    Expr::compile(src, &mut r).unwrap().eval(&mut bb)
}

#[test]
fn integer_overflow_and_division_by_zero_are_errors_not_wrapped_numbers() {
    let max = Value::Int(i64::MAX);
    assert_eq!(
        eval_with("{x} + 1 > 0", Type::Int, max.clone()),
        Err(EvalError::Overflow("+"))
    );
    assert_eq!(
        eval_with("{x} * 2 > 0", Type::Int, max),
        Err(EvalError::Overflow("*"))
    );
    let min = Value::Int(i64::MIN);
    assert_eq!(
        eval_with("-{x} > 0", Type::Int, min.clone()),
        Err(EvalError::Overflow("-"))
    );
    assert_eq!(
        eval_with("{x} / -1 > 0", Type::Int, min),
        Err(EvalError::Overflow("/"))
    );
    assert_eq!(
        eval_with("1 / {x} == 0", Type::Int, Value::Int(0)),
        Err(EvalError::DivisionByZero)
    );
    assert_eq!(
        eval_with("7 / {x} == 3", Type::Int, Value::Int(2)),
        Ok(true)
    );
    // Floats follow IEEE 754: 1 / 0 is infinite, not an error.
    assert_eq!(
        eval_with("1.0 / {x} > 1e300", Type::Float, Value::Float(0.0)),
        Ok(true)
    );
}

#[test]
fn a_key_holding_another_type_than_checked_is_an_error_not_a_panic() {
    let mut bb = Blackboard::new();
    // A slot of type `any` lets a float in where the condition was compiled for an int.
    let s = bb.add_slot("n", Type::Any, Some(Value::Float(2.5)));
    let mut r = |_: &str, _: bool| Ok((s, Type::Int));
    let e = Expr::compile("{n} + 1 > 0", &mut r).unwrap().eval(&mut bb);
    assert_eq!(
        e,
        Err(EvalError::WrongType {
            key: "n".into(),
            found: "a float".into(),
            expected: "an int".into()
        })
    );
    assert!(e.unwrap_err().to_string().contains("checked for an int"));
}

/// Runs `src` as a script on a fresh board; the board afterwards.
fn script(src: &str) -> Result<Blackboard, String> {
    let (mut bb, mut r) = board();
    let e = Expr::compile_script(src, &mut r).map_err(|e| e.message)?;
    e.execute(&mut bb).map_err(|e| e.to_string())?;
    Ok(bb)
}

fn value(bb: &Blackboard, key: &str) -> Option<Value> {
    bb.get(bb.find(key).unwrap()).cloned()
}

#[test]
fn scripts_assign_in_order_with_compound_operators() {
    let bb = script("{attempts} += 1; {attempts} *= 10; {force} := {attempts} / 4").unwrap();
    assert_eq!(value(&bb, "attempts"), Some(Value::Int(30)));
    // An int value widens into a float key; int division stays integral.
    assert_eq!(value(&bb, "force"), Some(Value::Float(7.0)));
    let bb = script("{label} := 'n=' .. {attempts} .. ', f=' .. {force}; {label} += '!'").unwrap();
    assert_eq!(value(&bb, "label"), Some(Value::Str("n=2, f=3!".into())));
    let bb = script("{grip} = {dropped} ? Open : Closed; {dropped} = !{dropped};").unwrap();
    assert_eq!(value(&bb, "grip"), Some(Value::Enum(&GRIP, 1)));
    assert_eq!(value(&bb, "dropped"), Some(Value::Bool(true)));
}

#[test]
fn a_condition_is_its_last_statement_and_may_assign() {
    let (mut bb, mut r) = board();
    let e = Expr::compile("{attempts} += 1; {attempts} == 3", &mut r).unwrap();
    assert!(e.assigns());
    assert_eq!(e.eval(&mut bb), Ok(true));
    assert_eq!(e.eval(&mut bb), Ok(false));
    assert!(!Expr::compile("{attempts} == 3", &mut r).unwrap().assigns());
    let e = Expr::compile("{attempts} := 4", &mut r).unwrap_err();
    assert!(
        e.message.contains("must be a bool, this is an int"),
        "{}",
        e.message
    );
}

#[test]
fn ternaries_chained_comparisons_bit_operators_and_hex_follow_btcpp() {
    assert!(check("({force} > 2 ? 1 : 0) == 1").unwrap());
    assert!(check("1 < {attempts} < 3 && !(1 < {attempts} < 2)").unwrap());
    assert!(check("1 == 1 == 1").unwrap(), "chained: 1 == 1 && 1 == 1");
    assert!(check("5 & 3 == 1 && (5 | 2) == 7 && (5 ^ 1) == 4 && ~0 == -1").unwrap());
    assert!(check("0x1F == 31 && 0xff == 255").unwrap());
    assert!(check("'a' .. 'b' == 'ab' && 'ab' + 'c' == 'abc'").unwrap());
    assert!(check("{dropped} ? {force} > 10 : {force} > 1").unwrap());
}

#[test]
fn script_type_errors_are_located_and_name_the_key() {
    let err = |src: &str| script(src).unwrap_err();
    let e = err("{attempts} := 2.5");
    assert!(
        e.contains("cannot assign a float to `{attempts}`, which is an int"),
        "{e}"
    );
    let e = err("{label} := 1");
    assert!(e.contains("cannot assign an int to `{label}`"), "{e}");
    let e = err("{dropped} || {force} > 1 && {attempts} > 1");
    assert!(e.contains("mixed without parentheses"), "{e}");
    assert!(script("({dropped} || {force} > 1) && {attempts} > 1").is_ok());
    let e = err("{grip} := Ajar");
    assert!(e.contains("not a variant of Grip"), "{e}");
    let e = err("1 := 2");
    assert!(e.contains("blackboard key on its left"), "{e}");
    let e = err("{force} & 1");
    assert!(e.contains("needs int operands"), "{e}");
    let e = err("{attempts} := 1 {force} := 2");
    assert!(e.contains("separated by `;`"), "{e}");
    let e = err("{grip} .. 'x'");
    assert!(e.contains("joins a string"), "{e}");
    let (_, mut r) = board();
    let e = Expr::compile_script("{attempts} := 1; {label} := 3", &mut r).unwrap_err();
    assert_eq!(e.offset, 28, "the value assigned, in the second statement");
}

#[test]
fn run_time_errors_in_scripts_leave_the_earlier_statements_done() {
    let (mut bb, mut r) = board();
    let e =
        Expr::compile_script("{force} := 9.0; {attempts} /= 0; {force} := 1.0", &mut r).unwrap();
    assert_eq!(e.execute(&mut bb), Err(EvalError::DivisionByZero));
    assert_eq!(value(&bb, "force"), Some(Value::Float(9.0)));
    assert_eq!(value(&bb, "attempts"), Some(Value::Int(2)));
    let e = Expr::compile_script("{label} += 'x'", &mut r).unwrap();
    assert_eq!(e.execute(&mut bb), Err(EvalError::Unset("label".into())));
}

#[test]
fn the_shape_of_a_script_names_its_reads_and_assignments_before_any_type_is_known() {
    let s = shape("{a} := {b} + 1; {c} += {@d} ; {e} > 'x;{f}'").unwrap();
    assert_eq!(s.reads, ["b", "c", "@d", "e"]);
    let got: Vec<(&str, AssignOp, &str)> = s
        .assignments
        .iter()
        .map(|a| {
            (
                a.key.as_str(),
                a.op,
                &"{a} := {b} + 1; {c} += {@d} ; {e} > 'x;{f}'"[a.value_at.clone()],
            )
        })
        .collect();
    assert_eq!(
        got,
        [
            ("a", AssignOp::Create, "{b} + 1"),
            ("c", AssignOp::Add, "{@d}")
        ]
    );
    let (_, mut r) = board();
    assert_eq!(type_of("{attempts} * 2.0", &mut r), Ok(Type::Float));
    assert_eq!(type_of("'a' .. {attempts}", &mut r), Ok(Type::Str));
    assert!(type_of("{nope} + 1", &mut r).is_err());
}
