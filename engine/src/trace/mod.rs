//! Execution traces: every status transition of a run, as JSON lines.
//!
//! Each line is a status transition `{"t": seconds, "node": "path", "from": "Idle", "to":
//! "Running"}` or, after a tick, a blackboard write `{"t": seconds, "key": "name", "value":
//! ...}` (initial values are written after the first tick);
//! the first line describes the tree (`{"tree": ..., "nodes": [...]}`) so a trace can be
//! read without the tree file. Writing goes through a buffer: the observer does not block a
//! tick on I/O.

mod timeouts;

pub use timeouts::{Expired, TimeoutWatch};

use std::io::{self, Write};
use std::time::Duration;

use crate::tree::blackboard::ChangeTracker;
use crate::tree::{Blackboard, NodeId, NodeInfo, Observer, Status};

pub struct TraceWriter<W: Write> {
    out: io::BufWriter<W>,
    paths: Vec<String>,
    changes: ChangeTracker,
    error: Option<io::Error>,
}

impl<W: Write> TraceWriter<W> {
    pub fn new(out: W, tree_name: &str, nodes: &[NodeInfo]) -> io::Result<Self> {
        let mut out = io::BufWriter::new(out);
        let header = serde_json::json!({ "tree": tree_name, "nodes": nodes });
        writeln!(out, "{header}")?;
        Ok(TraceWriter {
            out,
            paths: nodes.iter().map(|n| n.path.clone()).collect(),
            changes: ChangeTracker::default(),
            error: None,
        })
    }

    /// Flushes the trace; reports the first write error of the run, if any.
    pub fn finish(mut self) -> io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()
    }
}

impl<W: Write> Observer for TraceWriter<W> {
    fn on_status(&mut self, node: NodeId, from: Status, to: Status, now: Duration) {
        if self.error.is_some() {
            return;
        }
        let path = self
            .paths
            .get(node.0 as usize)
            .map(String::as_str)
            .unwrap_or("?");
        if let Err(e) = writeln!(
            self.out,
            "{{\"t\":{:.6},\"node\":{},\"from\":\"{}\",\"to\":\"{}\"}}",
            now.as_secs_f64(),
            serde_json::Value::from(path),
            from.as_str(),
            to.as_str()
        ) {
            self.error = Some(e);
        }
    }

    fn after_tick(&mut self, bb: &Blackboard, now: Duration) {
        if self.error.is_none()
            && let Err(e) = self.write_changes(bb, now)
        {
            self.error = Some(e);
        }
    }
}

impl<W: Write> TraceWriter<W> {
    fn write_changes(&mut self, bb: &Blackboard, now: Duration) -> io::Result<()> {
        for (_, key, value) in self.changes.changed(bb) {
            let line =
                serde_json::json!({ "t": now.as_secs_f64(), "key": key, "value": value.to_json() });
            writeln!(self.out, "{line}")?;
        }
        Ok(())
    }
}

/// Fans one status stream out to several observers.
pub struct Tee<'a>(pub Vec<&'a mut dyn Observer>);

impl Observer for Tee<'_> {
    fn on_status(&mut self, node: NodeId, from: Status, to: Status, now: Duration) {
        for o in self.0.iter_mut() {
            o.on_status(node, from, to, now);
        }
    }

    fn after_tick(&mut self, bb: &Blackboard, now: Duration) {
        for o in self.0.iter_mut() {
            o.after_tick(bb, now);
        }
    }
}
