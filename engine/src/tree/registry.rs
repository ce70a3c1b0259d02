//! The registry of node kinds: what the tree-file loader can build, with declared ports.
//!
//! Each [`NodeKind`] has a name, a category, how many children it takes, its ports and a
//! doc line, and a factory that builds the node from its bound ports. The file loader
//! validates a tree against these declarations before building anything, and `tendon
//! nodes` prints them. Behaviour crates add their leaves with [`Registry::register`].

use std::any::{Any, TypeId};
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::time::Duration;

use super::control::{
    conditional, parallel::Parallel, reactive::Reactive, sequence::Ordered, switch::Switch,
    try_catch::TryCatch,
};
use super::decorator::{self, Decorator, Param, Precondition};
use super::expr::Expr;
use super::leaf::scripted::{CallLog, Scripted};
use super::leaf::{self, Action, Condition};
use super::node::{Behavior, Halt, Node, Status};
use super::ports::{Binding, Input, Output, PortSpec};

use super::value::{PortValue, STATUS_ENUM, Type, Value};

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
pub enum Category {
    Control,
    Decorator,
    Action,
    Condition,
    SubTree,
}

/// How many children a kind takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Children {
    None,
    One,
    AtLeast(usize),
    Between(usize, usize),
    /// One per entry of the `cases` port, plus a default (Switch).
    CasesPlusDefault,
}

impl Children {
    pub fn describe(&self) -> String {
        match self {
            Children::None => "no children".into(),
            Children::One => "exactly one child".into(),
            Children::AtLeast(1) => "at least one child".into(),
            Children::AtLeast(n) => format!("at least {n} children"),
            Children::Between(a, b) => format!("{a} or {b} children"),
            Children::CasesPlusDefault => "one child per case plus a default".into(),
        }
    }
}

/// Shared objects a factory may need (device clients, the transport, call logs).
#[derive(Default, Clone)]
pub struct Resources(HashMap<TypeId, Arc<dyn Any + Send + Sync>>);

impl Resources {
    pub fn insert<T: Any + Send + Sync>(&mut self, v: T) {
        self.0.insert(TypeId::of::<T>(), Arc::new(v));
    }
    pub fn get<T: Any + Send + Sync>(&self) -> Option<&T> {
        self.0
            .get(&TypeId::of::<T>())
            .and_then(|a| a.downcast_ref())
    }
}

/// What a factory receives: the node's bound ports, its children and the resources.
pub struct BuildArgs<'a> {
    /// The instance name (the kind's name unless the tree gives `name:`).
    pub name: &'a str,
    pub ports: &'a [(&'static str, Binding)],
    pub exprs: &'a [(&'static str, Expr)],
    pub children: Vec<Node>,
    pub resources: &'a Resources,
}

impl BuildArgs<'_> {
    fn binding(&self, port: &str) -> Result<&Binding, String> {
        self.ports
            .iter()
            .find(|(n, _)| *n == port)
            .map(|(_, b)| b)
            .ok_or_else(|| format!("port `{port}` is not bound"))
    }

    pub fn input<T: PortValue>(&self, port: &str) -> Result<Input<T>, String> {
        Ok(Input::new(self.binding(port)?.clone()))
    }

    pub fn output<T: PortValue>(&self, port: &str) -> Result<Output<T>, String> {
        Ok(Output::new(match self.binding(port) {
            Ok(Binding::Slot(s)) => Some(*s),
            _ => None,
        }))
    }

    /// A port that must hold a literal (counts, durations, options).
    pub fn literal<T: PortValue>(&self, port: &str) -> Result<T, String> {
        match self.binding(port)? {
            Binding::Literal(v) => {
                T::from_value(v).ok_or_else(|| format!("port `{port}` has the wrong type"))
            }
            Binding::Slot(_) => Err(format!(
                "port `{port}` takes a literal, not a blackboard key"
            )),
        }
    }

    pub fn seconds(&self, port: &str) -> Result<Duration, String> {
        let s: f64 = self.literal(port)?;
        Duration::try_from_secs_f64(s)
            .map_err(|_| format!("port `{port}`: {s} is not a valid duration in seconds"))
    }

    pub fn expr(&self, port: &str) -> Result<Expr, String> {
        self.exprs
            .iter()
            .find(|(n, _)| *n == port)
            .map(|(_, e)| e.clone())
            .ok_or_else(|| format!("port `{port}` has no condition"))
    }
}

pub type Factory = Arc<dyn Fn(BuildArgs) -> Result<Box<dyn Behavior>, String> + Send + Sync>;

/// A check of a node's literal ports against its child count, run at validation: the
/// port to point at and the message when they do not fit.
pub type Check = Arc<
    dyn Fn(&[(&'static str, Value)], usize) -> Result<(), (&'static str, String)> + Send + Sync,
>;

/// Another name a port may be given by (BehaviorTree.CPP's names): a literal given as
/// `alias` sets `port`, multiplied by `scale` (`msec` → `seconds`: 0.001).
#[derive(Clone, Debug)]
pub struct PortAlias {
    pub alias: &'static str,
    pub port: &'static str,
    pub scale: f64,
}

/// A buildable node kind with its declared interface.
#[derive(Clone)]
pub struct NodeKind {
    pub name: &'static str,
    pub category: Category,
    pub children: Children,
    pub ports: Vec<PortSpec>,
    pub port_aliases: Vec<PortAlias>,
    pub doc: &'static str,
    pub factory: Factory,
    /// Its children can be active at the same time (Parallel): no two of them may command
    /// one device.
    pub concurrent_children: bool,
    /// It copies the value of one port into the key of another (SetBlackboard): `(key,
    /// value)`. The key's type is inferred from every copy (see `file::compile`).
    pub copies: Option<(&'static str, &'static str)>,
    /// Checks of its literal ports against its child count.
    pub checks: Vec<Check>,
}

impl NodeKind {
    pub fn new(
        name: &'static str,
        category: Category,
        children: Children,
        doc: &'static str,
        factory: impl Fn(BuildArgs) -> Result<Box<dyn Behavior>, String> + Send + Sync + 'static,
    ) -> Self {
        NodeKind {
            name,
            category,
            children,
            ports: Vec::new(),
            port_aliases: Vec::new(),
            doc,
            factory: Arc::new(factory),
            concurrent_children: false,
            copies: None,
            checks: Vec::new(),
        }
    }

    pub fn port(mut self, p: PortSpec) -> Self {
        self.ports.push(p);
        self
    }

    /// Lets `port` also be given as `alias`, its literal multiplied by `scale`.
    pub fn port_alias(mut self, alias: &'static str, port: &'static str, scale: f64) -> Self {
        self.port_aliases.push(PortAlias { alias, port, scale });
        self
    }

    pub fn port_spec(&self, name: &str) -> Option<&PortSpec> {
        self.ports.iter().find(|p| p.name == name)
    }

    /// The port `name` stands for, and the scale of its literal: the port itself (scale
    /// 1), or the port an alias names.
    pub fn resolve_port(&self, name: &str) -> Option<(&PortSpec, f64)> {
        if let Some(p) = self.port_spec(name) {
            return Some((p, 1.0));
        }
        let a = self.port_aliases.iter().find(|a| a.alias == name)?;
        Some((self.port_spec(a.port)?, a.scale))
    }

    /// SetBlackboard-like kinds: the value of port `value` is copied into the key of port
    /// `key`.
    pub fn copying(mut self, key: &'static str, value: &'static str) -> Self {
        self.copies = Some((key, value));
        self
    }

    pub fn with_concurrent_children(mut self) -> Self {
        self.concurrent_children = true;
        self
    }

    pub fn with_check(
        mut self,
        check: impl Fn(&[(&'static str, Value)], usize) -> Result<(), (&'static str, String)>
        + Send
        + Sync
        + 'static,
    ) -> Self {
        self.checks.push(Arc::new(check));
        self
    }
}

/// Parses a literal of a registered serde type from its RON text.
pub type DataParser = Arc<dyn Fn(&str) -> Result<Value, String> + Send + Sync>;

/// Node kinds, user data types and the resources factories need.
#[derive(Clone)]
pub struct Registry {
    kinds: BTreeMap<&'static str, NodeKind>,
    /// Other names of kinds (BehaviorTree.CPP's): alias → kind.
    aliases: BTreeMap<&'static str, &'static str>,
    data_types: BTreeMap<&'static str, DataParser>,
    pub resources: Resources,
}

impl Default for Registry {
    fn default() -> Self {
        Self::with_builtins()
    }
}

impl Registry {
    /// An empty registry (no built-ins).
    pub fn empty() -> Self {
        Registry {
            kinds: BTreeMap::new(),
            aliases: BTreeMap::new(),
            data_types: BTreeMap::new(),
            resources: Resources::default(),
        }
    }

    pub fn register(&mut self, kind: NodeKind) {
        self.kinds.insert(kind.name, kind);
    }

    /// The kind called `name`, or the kind `name` is an alias of.
    pub fn get(&self, name: &str) -> Option<&NodeKind> {
        self.kinds
            .get(name)
            .or_else(|| self.kinds.get(self.aliases.get(name)?))
    }

    /// Lets `kind` also be written as `alias` in tree files.
    pub fn alias(&mut self, alias: &'static str, kind: &'static str) {
        self.aliases.insert(alias, kind);
    }

    /// The other names of `kind`.
    pub fn aliases_of<'a>(&'a self, kind: &'a str) -> impl Iterator<Item = &'static str> + 'a {
        self.aliases
            .iter()
            .filter(move |(_, k)| **k == kind)
            .map(|(a, _)| *a)
    }

    pub fn kinds(&self) -> impl Iterator<Item = &NodeKind> {
        self.kinds.values()
    }

    /// Registers a serde type so it can be a port or blackboard type (`Type::Data(name)`)
    /// and be written as a literal in tree files.
    pub fn register_data<T>(&mut self, name: &'static str)
    where
        T: serde::de::DeserializeOwned + serde::Serialize + Send + Sync + std::fmt::Debug + 'static,
    {
        self.data_types.insert(
            name,
            Arc::new(move |text: &str| {
                ron::from_str::<T>(text)
                    .map(|v| Value::Data(name, Arc::new(v)))
                    .map_err(|e| e.code.to_string())
            }),
        );
    }

    pub fn data_parser(&self, name: &str) -> Option<&DataParser> {
        self.data_types.get(name)
    }

    /// All built-in control nodes, decorators and leaves.
    pub fn with_builtins() -> Self {
        let mut r = Self::empty();
        builtins(&mut r);
        r
    }
}

/// A pass-through node marking where a subtree instance starts (for traces and monitors).
pub struct SubTreeNode {
    child: [Node; 1],
}

impl SubTreeNode {
    pub fn new(child: Node) -> Self {
        SubTreeNode { child: [child] }
    }
}

impl Behavior for SubTreeNode {
    #[inline]
    fn tick(&mut self, ctx: &mut super::node::Ctx) -> Status {
        self.child[0].tick(ctx)
    }
    fn halt(&mut self, ctx: &mut super::node::Ctx) -> Halt {
        self.child[0].halt(ctx)
    }
    fn children(&self) -> &[Node] {
        &self.child
    }
    fn marks_running(&self) -> bool {
        true
    }
}

/// A duration port: seconds of the tree's clock, a literal or a key.
fn seconds_port(doc: &'static str) -> PortSpec {
    PortSpec::input("seconds", Type::Float, doc).with_range(0.0, f64::INFINITY)
}

const CASE_PORTS: [&str; 6] = ["case_1", "case_2", "case_3", "case_4", "case_5", "case_6"];

/// Parallel's thresholds must be reachable: between 1 and the number of children, counted
/// from the end when negative (-1 = all).
fn parallel_thresholds(
    ports: &[(&'static str, Value)],
    children: usize,
) -> Result<(), (&'static str, String)> {
    for (port, v) in ports {
        if let Value::Int(k) = v
            && (*k == 0 || k.unsigned_abs() > children as u64)
        {
            let reach = match children {
                1 => "1 or -1".to_string(),
                n => format!("1 to {n}, or -1 to -{n} counted from the end"),
            };
            return Err((
                port,
                format!("`{port}` is {k}, but there are {children} children: use {reach}"),
            ));
        }
    }
    Ok(())
}

fn one(mut children: Vec<Node>) -> Node {
    children.pop().expect("validated: exactly one child")
}

fn boxed<B: Behavior + 'static>(b: B) -> Result<Box<dyn Behavior>, String> {
    Ok(Box::new(b))
}

pub(crate) fn status_of(v: &Value) -> Status {
    match v {
        Value::Enum(_, 0) => Status::Success,
        Value::Enum(_, 2) => Status::Running,
        Value::Enum(_, 3) => Status::Skipped,
        _ => Status::Failure,
    }
}

fn builtins(r: &mut Registry) {
    use Category::{Action as Act, Control, Decorator as Deco};
    use Children as C;
    let children_list = |name, doc, f: fn(Vec<Node>) -> Ordered| {
        NodeKind::new(name, Control, C::AtLeast(1), doc, move |a| {
            boxed(f(a.children))
        })
    };
    r.register(children_list(
        "Sequence",
        "Ticks children in order while they succeed; fails on the first failure and restarts from the first child next run; resumes the running child on the next tick.",
        Ordered::sequence,
    ));
    r.register(children_list(
        "SequenceWithMemory",
        "Like Sequence, but after a failure (or a halt) resumes at the failed child instead of restarting: children that succeeded are not run again until the whole sequence succeeds.",
        Ordered::sequence_with_memory,
    ));
    r.register(children_list(
        "AsyncSequence",
        "BehaviorTree.CPP's AsyncSequence: a Sequence that gives the tick back (Running) after each child that started and succeeded in it.",
        Ordered::async_sequence,
    ));
    r.register(children_list(
        "AsyncFallback",
        "BehaviorTree.CPP's AsyncFallback: a Fallback that gives the tick back (Running) after each child that started and failed in it.",
        Ordered::async_fallback,
    ));
    r.register(children_list(
        "Fallback",
        "Ticks children in order until one succeeds; fails if all fail; resumes the running child on the next tick.",
        Ordered::fallback,
    ));
    r.register(NodeKind::new(
        "ReactiveSequence",
        Control,
        C::AtLeast(1),
        "Ticks every child from the first, each tick, while they succeed; a running child halts all others; a failure halts everything and fails.",
        |a| boxed(Reactive::sequence(a.children)),
    ));
    r.register(NodeKind::new(
        "ReactiveFallback",
        Control,
        C::AtLeast(1),
        "Ticks every child from the first, each tick, until one succeeds; a running child halts all others.",
        |a| boxed(Reactive::fallback(a.children)),
    ));
    r.register(
        NodeKind::new(
            "Parallel",
            Control,
            C::AtLeast(1),
            "Ticks all unfinished children each tick; succeeds when `success_count` succeeded, fails when `failure_count` failed or success is impossible; then halts the rest.",
            |a| {
                let (s, f) = (a.literal("success_count")?, a.literal("failure_count")?);
                boxed(Parallel::new(a.children, s, f))
            },
        )
        .port(PortSpec::literal("success_count", Type::Int, "successes needed; negative counts from the number of children (-1 = all)").with_default(-1i64))
        .port(PortSpec::literal("failure_count", Type::Int, "failures that end it; negative counts from the number of children").with_default(1i64))
        .with_concurrent_children()
        .with_check(parallel_thresholds),
    );
    r.register(
        NodeKind::new(
            "ParallelAll",
            Control,
            C::AtLeast(1),
            "BehaviorTree.CPP's ParallelAll: ticks every unfinished child each tick until all have finished; then fails if `max_failures` of them failed, else succeeds.",
            |a| {
                let max_failures = a.literal("max_failures")?;
                boxed(Parallel::all(a.children, max_failures))
            },
        )
        .port(PortSpec::literal("max_failures", Type::Int, "failures that make it fail; negative counts from the number of children").with_default(1i64))
        .with_concurrent_children()
        .with_check(parallel_thresholds),
    );
    r.register(NodeKind::new(
        "IfThenElse",
        Control,
        C::Between(2, 3),
        "Runs the first child (the condition) once; on success runs the second child, on failure the third (or fails). Returns that branch's result.",
        |a| boxed(conditional::IfThenElse::new(a.children)),
    ));
    r.register(NodeKind::new(
        "WhileDoElse",
        Control,
        C::Between(2, 3),
        "Re-runs the first child (the condition) every tick; while it succeeds runs the second child, else the third (or fails); switching halts the other branch first.",
        |a| boxed(conditional::WhileDoElse::new(a.children)),
    ));
    r.register(
        NodeKind::new(
            "Switch",
            Control,
            C::CasesPlusDefault,
            "Runs the child whose case equals `variable` (read every tick), or the last child when none matches; switching halts the running child first.",
            |a| {
                let cases = match a.literal::<Value>("cases")? {
                    Value::Array(items) => items.to_vec(),
                    _ => return Err("`cases` must be a list".into()),
                };
                boxed(Switch::new(a.input("variable")?, cases, a.children))
            },
        )
        .port(PortSpec::input("variable", Type::Any, "the value to match"))
        .port(PortSpec::literal("cases", Type::Array(Box::new(Type::Any)), "the values matched by the children, in order")),
    );
    // BehaviorTree.CPP's SwitchN: cases as ports `case_1` … `case_N`.
    for (n, name) in ["Switch2", "Switch3", "Switch4", "Switch5", "Switch6"]
        .into_iter()
        .enumerate()
    {
        let n = n + 2;
        let mut kind = NodeKind::new(
            name,
            Control,
            C::Between(n + 1, n + 1),
            "BehaviorTree.CPP's SwitchN: `Switch` with the cases as ports `case_1` … `case_N`, then the default child.",
            move |a| {
                let cases = CASE_PORTS[..n]
                    .iter()
                    .map(|p| a.literal::<Value>(p))
                    .collect::<Result<Vec<_>, _>>()?;
                boxed(Switch::new(a.input("variable")?, cases, a.children))
            },
        )
        .port(PortSpec::input("variable", Type::Any, "the value to match"));
        for p in &CASE_PORTS[..n] {
            kind = kind.port(PortSpec::literal(
                p,
                Type::Any,
                "a value matched by the child of the same number",
            ));
        }
        r.register(kind);
    }
    r.register(
        NodeKind::new(
            "TryCatch",
            Control,
            C::AtLeast(2),
            "Runs all but the last child as a sequence; if one fails, runs the last (cleanup) child to its end and fails. With `catch_on_halt`, a halt during the try block also runs the cleanup before the halt completes, for at most `cleanup_s` of the tree's clock.",
            |a| {
                let catch_on_halt = a.literal("catch_on_halt")?;
                let limit = a.seconds("cleanup_s")?;
                boxed(TryCatch::new(a.children, catch_on_halt, limit))
            },
        )
        .port(PortSpec::literal("catch_on_halt", Type::Bool, "also run the cleanup branch when halted (BT.CPP's default: false)").with_default(false))
        .port(PortSpec::literal("cleanup_s", Type::Float, "how long a halt lets the cleanup run before halting it, so a halt always ends").with_default(10.0).with_range(0.0, 1e6)),
    );

    let deco = |name, doc, kind: fn(&BuildArgs) -> Result<decorator::Kind, String>| {
        NodeKind::new(name, Deco, C::One, doc, move |a| {
            let k = kind(&a)?;
            boxed(Decorator::new(k, one(a.children)))
        })
    };
    // Decorators with a count or a duration: a literal or a blackboard key (as in BT.CPP).
    let counted = |name, doc, kind: decorator::Kind, port: &'static str| {
        NodeKind::new(name, Deco, C::One, doc, move |a| {
            let param = match kind {
                decorator::Kind::Retry | decorator::Kind::Repeat => Param::Count(a.input(port)?),
                _ => Param::Seconds(a.input(port)?),
            };
            boxed(Decorator::with_param(kind, param, one(a.children)))
        })
    };
    r.register(deco(
        "Inverter",
        "Swaps its child's Success and Failure.",
        |_| Ok(decorator::Kind::Inverter),
    ));
    r.register(deco(
        "ForceSuccess",
        "Succeeds whenever its child finishes.",
        |_| Ok(decorator::Kind::ForceSuccess),
    ));
    r.register(deco(
        "ForceFailure",
        "Fails whenever its child finishes.",
        |_| Ok(decorator::Kind::ForceFailure),
    ));
    r.register(
        counted(
            "Retry",
            "Re-runs its child after a failure, up to `attempts` runs in all; fails when they are used up. A run that started and failed in one tick is retried on the next tick, one that began earlier at once.",
            decorator::Kind::Retry,
            "attempts",
        )
        .port(PortSpec::input("attempts", Type::Int, "runs in all, -1 for no limit (a literal or a key)").with_range(-1.0, f64::INFINITY))
        .port_alias("num_attempts", "attempts", 1.0),
    );
    r.alias("RetryUntilSuccessful", "Retry");
    r.alias("SequenceStar", "SequenceWithMemory");
    r.register(
        counted(
            "Repeat",
            "Re-runs its child after each success, `cycles` runs in all; fails as soon as the child fails. When the next run starts as for Retry.",
            decorator::Kind::Repeat,
            "cycles",
        )
        .port(PortSpec::input("cycles", Type::Int, "runs in all, -1 for no limit (a literal or a key)").with_range(-1.0, f64::INFINITY))
        .port_alias("num_cycles", "cycles", 1.0),
    );
    r.register(deco(
        "KeepRunningUntilFailure",
        "Re-runs its child after every success and stays Running; fails when the child fails.",
        |_| Ok(decorator::Kind::KeepRunningUntilFailure),
    ));
    r.register(
        counted(
            "Timeout",
            "Fails, halting its child, once the child has run for `seconds` of the tree's clock.",
            decorator::Kind::Timeout,
            "seconds",
        )
        .port(seconds_port(
            "time limit (a literal or a key, read when the timer starts)",
        ))
        .port_alias("msec", "seconds", 1e-3),
    );
    r.register(
        counted(
            "Delay",
            "Waits `seconds` of the tree's clock (Running), then runs its child.",
            decorator::Kind::Delay,
            "seconds",
        )
        .port(seconds_port(
            "time to wait (a literal or a key, read when the wait starts)",
        ))
        .port_alias("delay_msec", "seconds", 1e-3),
    );
    r.register(
        deco(
            "RunOnce",
            "Runs its child to completion once; afterwards returns Skipped (`then_skip`, as BT.CPP) or the remembered result, without ticking it.",
            |a| Ok(decorator::Kind::RunOnce { then_skip: a.literal("then_skip")? }),
        )
        .port(PortSpec::literal("then_skip", Type::Bool, "after the first run return Skipped instead of the remembered result").with_default(true)),
    );
    r.register(
        NodeKind::new(
            "Precondition",
            Deco,
            C::One,
            "Checks the condition `if` before its child starts (as BehaviorTree.CPP): while it holds the child runs to its end; otherwise returns `else`. With `recheck: true` the condition is checked on every tick and a running child is halted when it turns false.",
            |a| {
                let otherwise = status_of(&a.literal::<Value>("else")?);
                let recheck = a.literal::<bool>("recheck")?;
                boxed(Precondition::new(a.expr("if")?, otherwise, recheck, one(a.children)))
            },
        )
        .port(PortSpec::input("if", Type::Expr, "condition over blackboard keys, e.g. \"{force} < 5.0\""))
        .port(PortSpec::literal("else", Type::Enum(&STATUS_ENUM), "result while the condition is false: Failure, Success, Running or Skipped").with_default(Value::Enum(&STATUS_ENUM, 1)))
        .port(PortSpec::literal("recheck", Type::Bool, "check the condition on every tick, halting the running child when it turns false").with_default(false)),
    );

    r.register(NodeKind::new(
        "AlwaysSuccess",
        Act,
        C::None,
        "Succeeds.",
        |_| boxed(leaf::AlwaysSuccess),
    ));
    r.register(NodeKind::new(
        "AlwaysFailure",
        Act,
        C::None,
        "Fails.",
        |_| boxed(leaf::AlwaysFailure),
    ));
    r.register(
        NodeKind::new(
            "Wait",
            Act,
            C::None,
            "Runs for `seconds` of the tree's clock, then succeeds.",
            |a| boxed(Action::new(leaf::Wait::new(a.input("seconds")?))),
        )
        .port(seconds_port(
            "how long (a literal or a key, read when the wait starts)",
        ))
        .port_alias("msec", "seconds", 1e-3),
    );
    r.alias("Sleep", "Wait");
    r.register(
        NodeKind::new(
            "SetBlackboard",
            Act,
            C::None,
            "Writes `value` (a literal or `{another_key}`) to the blackboard key `key`; the key takes the value's type.",
            |a| boxed(leaf::SetBlackboard { value: a.input("value")?, key: a.output("key")? }),
        )
        .port(PortSpec::output("key", Type::Any, "the key to write, as \"{key}\""))
        .port(PortSpec::input("value", Type::Any, "the value to write"))
        .port_alias("output_key", "key", 1.0)
        .copying("key", "value"),
    );
    r.register(
        NodeKind::new(
            "UnsetBlackboard",
            Act,
            C::None,
            "Removes the value of the blackboard key `key` (later reads find it unset); succeeds.",
            |a| {
                let key = a.output("key")?;
                if key.slot().is_none() {
                    return Err("`key` names the key to clear, as \"{key}\"".into());
                }
                boxed(leaf::UnsetBlackboard { key })
            },
        )
        .port(PortSpec::output(
            "key",
            Type::Any,
            "the key to clear, as \"{key}\"",
        )),
    );
    r.register(
        NodeKind::new(
            "Condition",
            Category::Condition,
            C::None,
            "Succeeds when the condition over blackboard values holds, e.g. \"{grip_force} > 2.5 && !{dropped}\"; it may assign first (\"{n} += 1; {n} > 3\"), as BT.CPP's ScriptCondition.",
            |a| boxed(Condition(leaf::CheckExpr(a.expr("if")?))),
        )
        .port(PortSpec::input("if", Type::Expr, "the condition"))
        .port_alias("code", "if", 1.0),
    );
    r.alias("ScriptCondition", "Condition");
    leaf::script::register(r);
    decorator::queue::register(r);
    decorator::updated::register(r);
    r.register(
        NodeKind::new(
            "Scripted",
            Act,
            C::None,
            "Test leaf: plays back `results` one per tick (repeating the last) and takes `halt_ticks` ticks to halt; records its calls when the registry holds a CallLog.",
            |a| {
                let results = match a.literal::<Value>("results")? {
                    Value::Array(items) => items.iter().map(status_of).collect::<Vec<_>>(),
                    _ => return Err("`results` must be a list".into()),
                };
                if results.is_empty() {
                    return Err("`results` must not be empty".into());
                }
                let halt_ticks: i64 = a.literal("halt_ticks")?;
                let log = a.resources.get::<CallLog>().cloned();
                boxed(Scripted::new(a.name, results, halt_ticks.clamp(0, u32::MAX as i64) as u32, log))
            },
        )
        .port(PortSpec::literal("results", Type::Array(Box::new(Type::Enum(&STATUS_ENUM))), "results to return: Running, Success, Failure"))
        .port(PortSpec::literal("halt_ticks", Type::Int, "ticks a halt takes while running").with_default(1i64).with_range(0.0, 1e6)),
    );
}
