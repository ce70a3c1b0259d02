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

use super::expr::Expr;
use super::node::{Behavior, Halt, Node, Status};
use super::ports::{Binding, Input, Output, PortSpec};

use super::value::{PortValue, Type, Value};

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
pub(crate) fn seconds_port(doc: &'static str) -> PortSpec {
    PortSpec::input("seconds", Type::Float, doc).with_range(0.0, f64::INFINITY)
}

pub(crate) fn one(mut children: Vec<Node>) -> Node {
    children.pop().expect("validated: exactly one child")
}

pub(crate) fn boxed<B: Behavior + 'static>(b: B) -> Result<Box<dyn Behavior>, String> {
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

/// Every built-in kind, each registered beside its node.
fn builtins(r: &mut Registry) {
    super::control::register(r);
    super::decorator::register(r);
    super::leaf::register(r);
}
