//! Which `Timeout` nodes failed because their time ran out, to give those failures a reason.
//!
//! Leaves report why they fail through the transport; a `Timeout` is an engine decorator with
//! no transport, so a task that failed on a timeout used to end with no reason at all. This
//! observer tells the two ways a `Timeout` fails apart from the status transitions alone: its
//! child failed on its own (the child's last transition before the `Timeout`'s was to
//! `Failure`, and the child gave its own reason), or the time ran out and the child was halted
//! while running.

use std::time::Duration;

use crate::tree::{NodeId, NodeInfo, Observer, Status};

/// One `Timeout` whose time ran out.
#[derive(Debug, Clone, PartialEq)]
pub struct Expired {
    pub node: NodeId,
    /// On the tree's clock.
    pub at: Duration,
}

/// The observer (see the module docs).
pub struct TimeoutWatch {
    /// Per node: the id of its child when it is a `Timeout`.
    timeout_child: Vec<Option<usize>>,
    /// Per node: its last status other than `Idle`.
    last_active: Vec<Option<Status>>,
    /// Timeouts that ran out, oldest first.
    pub expired: Vec<Expired>,
}

impl TimeoutWatch {
    /// For a tree with these nodes (depth-first pre-order, so a decorator's child is the next
    /// node).
    pub fn new(nodes: &[NodeInfo]) -> Self {
        let timeout_child = nodes
            .iter()
            .enumerate()
            .map(|(i, n)| {
                (n.kind == "Timeout" && nodes.get(i + 1).is_some_and(|c| c.depth == n.depth + 1))
                    .then_some(i + 1)
            })
            .collect();
        TimeoutWatch {
            timeout_child,
            last_active: vec![None; nodes.len()],
            expired: Vec::new(),
        }
    }

    /// The reason of one expired `Timeout`, naming it and the child it halted.
    pub fn reason(nodes: &[NodeInfo], e: &Expired) -> String {
        let i = e.node.0 as usize;
        let child = nodes.get(i + 1).map_or("its child", |c| c.name.as_str());
        let location = nodes.get(i).map_or("", |n| n.location.as_str());
        format!(
            "timed out at {:.3} s on the tree's clock: `{child}` was still running and was \
             halted ({location})",
            e.at.as_secs_f64()
        )
    }
}

impl Observer for TimeoutWatch {
    fn on_status(&mut self, node: NodeId, _from: Status, to: Status, now: Duration) {
        let i = node.0 as usize;
        if to == Status::Failure
            && let Some(Some(child)) = self.timeout_child.get(i)
            && self.last_active.get(*child).copied().flatten() != Some(Status::Failure)
        {
            self.expired.push(Expired { node, at: now });
        }
        if to != Status::Idle
            && let Some(slot) = self.last_active.get_mut(i)
        {
            *slot = Some(to);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::tree::Registry;

    fn expired(text: &str) -> (Vec<Expired>, Vec<NodeInfo>) {
        let mut tree =
            crate::file::load_str(Path::new("t.ron"), text, &Registry::with_builtins(), None)
                .expect("builds")
                .tree;
        let mut watch = TimeoutWatch::new(&tree.nodes);
        let mut now = Duration::ZERO;
        for _ in 0..100 {
            now += Duration::from_millis(10);
            if tree.tick(now, Some(&mut watch)) != Status::Running {
                break;
            }
        }
        (watch.expired, tree.nodes.clone())
    }

    #[test]
    fn a_timeout_that_runs_out_is_told_from_one_whose_child_failed() {
        let (e, nodes) = expired(
            r#"Tendon(trees: {"T": Timeout(seconds: 0.1, Wait(name: "slow", seconds: 5.0))})"#,
        );
        assert_eq!(e.len(), 1, "{e:?}");
        let reason = TimeoutWatch::reason(&nodes, &e[0]);
        assert!(reason.contains("`slow` was still running"), "{reason}");
        assert!(reason.contains("t.ron:1:"), "{reason}");
        assert!((e[0].at.as_secs_f64() - 0.1).abs() < 0.02, "{e:?}");
        let (e, _) = expired(r#"Tendon(trees: {"T": Timeout(seconds: 1.0, AlwaysFailure)})"#);
        assert!(e.is_empty(), "{e:?}");
        // Inside a retry: each attempt that runs out counts once.
        let (e, _) = expired(
            r#"Tendon(trees: {"T": Retry(attempts: 2, Timeout(seconds: 0.1, Wait(seconds: 5.0)))})"#,
        );
        assert_eq!(e.len(), 2, "{e:?}");
    }
}
