//! Devices: joint targets checked against the rig, and no two concurrent branches
//! commanding one device.

use super::*;

impl Compiler<'_> {
    /// Joint vectors (`positions` of MoveHand) against the rig: one entry per joint of the
    /// device, each within its limits, so a wrong command is refused before anything moves.
    pub(super) fn check_joint_vectors(
        &mut self,
        kind: &NodeKind,
        literals: &[(&'static str, Value)],
        ports: &[(&str, Span, &Ast)],
    ) {
        let Some(rig) = self.rig else { return };
        let literal = |name: &str| literals.iter().find(|(n, _)| *n == name).map(|(_, v)| v);
        for spec in &kind.ports {
            let Some(device_port) = spec.joints_of else {
                continue;
            };
            let (Some(Value::Vector(values)), Some(Value::Str(device))) =
                (literal(spec.name), literal(device_port))
            else {
                continue;
            };
            let Some(joints) = rig.joints(device) else {
                continue;
            };
            let span = ports
                .iter()
                .find(|(n, ..)| {
                    kind.resolve_port(n)
                        .is_some_and(|(p, _)| p.name == spec.name)
                })
                .map(|(_, _, v)| v.span);
            let Some(span) = span else { continue };
            let names: Vec<&str> = joints.iter().map(|(n, ..)| n.as_str()).collect();
            if values.len() != joints.len() {
                self.error(Diagnostic::new(
                    span,
                    format!(
                        "`{}` has {} entries, but device `{device}` of {} has {} joints ({})",
                        spec.name,
                        values.len(),
                        rig.describe(),
                        joints.len(),
                        names.join(", ")
                    ),
                ));
                continue;
            }
            for (x, (joint, lo, hi)) in values.iter().zip(&joints) {
                if !(lo..=hi).contains(&x) {
                    self.error(Diagnostic::new(
                        span,
                        format!(
                            "`{}`: {x} for joint `{joint}` of device `{device}` is outside its limits {lo} … {hi}",
                            spec.name
                        ),
                    ));
                }
            }
        }
    }

    pub(super) fn check_parallel_devices(&mut self, kind: &str, span: Span, children: &[Plan]) {
        for i in 0..children.len() {
            for j in i + 1..children.len() {
                if let Some(dev) = children[i]
                    .devices
                    .intersection(&children[j].devices)
                    .next()
                {
                    let (li, lj) = (
                        self.line_of(children[i].span),
                        self.line_of(children[j].span),
                    );
                    self.error(
                        Diagnostic::new(span, format!("two branches of this {kind} command device `{dev}`"))
                            .with_help(format!("the branches on lines {li} and {lj} would send it conflicting commands; run them in sequence")),
                    );
                }
            }
        }
    }
}
