//! `EstimatePose`: 000's belief-state filter per finger, as a leaf.

use std::sync::Arc;

use tendon::transport::TreeTransport;
use tendon::tree::leaf::StatefulAction;
use tendon::tree::node::{Ctx, Halt, Status};
use tendon::tree::ports::{Input, Output};
use tendon::tree::registry::BuildArgs;
use tendon::tree::value::Value;

use crate::hands::bh8::FINGERS;
use crate::leaves::device_moves::transport;
use crate::pretouch::{BeliefFilter, BeliefParams};

use super::hand_view::HandView;
use super::model::{ProximityModel, StartGate};
use super::surfaces::{FingerSurface, SURFACE_ESTIMATE, SurfaceEstimate};
use super::{calibration, fail, reflectivity};

/// `EstimatePose`: the belief-state filter of 000 §IV per finger, fed every new reading of
/// the hand with the pad poses of the moment; runs until halted, writing the estimates.
pub struct EstimatePose {
    name: String,
    transport: TreeTransport,
    view: HandView,
    model: Arc<ProximityModel>,
    filters: Vec<BeliefFilter>,
    gates: [StartGate; FINGERS],
    reflectivity: Input<f64>,
    surfaces: Output<Value>,
    last_sequence: Option<u64>,
}

/// Builds an `EstimatePose` leaf.
pub fn estimate_pose(a: BuildArgs) -> Result<EstimatePose, String> {
    let transport = transport(&a)?;
    let model = calibration(&a)?;
    let forgetting: f64 = a.literal("forgetting")?;
    let params = BeliefParams {
        forgetting,
        ..BeliefParams::default()
    };
    let filters = (0..FINGERS)
        .map(|_| BeliefFilter::new(model.grid, params, &model.table))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    Ok(EstimatePose {
        name: a.name.to_string(),
        view: HandView::new(&a, &transport)?,
        transport,
        model,
        filters,
        gates: [StartGate::default(); FINGERS],
        reflectivity: a.input("reflectivity")?,
        surfaces: a.output("surfaces")?,
        last_sequence: None,
    })
}

impl StatefulAction for EstimatePose {
    fn on_start(&mut self, ctx: &mut Ctx) -> Status {
        for f in &mut self.filters {
            f.reset();
        }
        self.gates = [StartGate::default(); FINGERS];
        self.last_sequence = None;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx) -> Status {
        let snap = match self.view.read() {
            Ok(s) => s,
            Err(e) => return fail(&self.transport, &self.name, &e),
        };
        if self.last_sequence == Some(snap.hand_sequence) {
            return Status::Running;
        }
        self.last_sequence = Some(snap.hand_sequence);
        let refl = match reflectivity(&self.model, &self.reflectivity, ctx) {
            Ok(r) => r,
            Err(e) => return fail(&self.transport, &self.name, &e),
        };
        let mut out = SurfaceEstimate {
            fingers: vec![None; FINGERS],
        };
        for f in 0..FINGERS {
            let raw = snap.raw[f];
            if !self.gates[f].admit(&self.model, &refl, &raw) {
                continue;
            }
            let filter = &mut self.filters[f];
            if let Err(e) = filter.update(&self.model.table, &refl.normalise(&raw), &snap.pads[f]) {
                return fail(&self.transport, &self.name, &e.to_string());
            }
            let est = filter.estimate();
            let (Some(now), Some((point, normal))) = (
                filter.seen_now(&est.mean, &snap.pads[f]),
                filter.plane_in_world(&est.mean),
            ) else {
                continue;
            };
            out.fingers[f] = Some(FingerSurface {
                updates: est.updates,
                d: now.d,
                x_rot: now.x_rot,
                z_rot: now.z_rot,
                reference: [est.mean.d, est.mean.x_rot, est.mean.z_rot],
                spread: [est.spread.d, est.spread.x_rot, est.spread.z_rot],
                point: point.coords.into(),
                normal: normal.into(),
            });
        }
        match self
            .surfaces
            .set(ctx.bb, Value::Data(SURFACE_ESTIMATE, Arc::new(out)))
        {
            Ok(()) => Status::Running,
            Err(e) => fail(&self.transport, &self.name, &e.to_string()),
        }
    }

    fn on_halted(&mut self, _ctx: &mut Ctx) -> Halt {
        Halt::Done
    }
}
