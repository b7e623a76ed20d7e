//! Nozzle influx (seed flag 12): a patch of a face with a prescribed influx that switches at
//! `switch_time` (the seed injects hot gas for 0.18 s, then background gas).

use super::inflow::Inflow;
use super::{BoundaryKind, FaceRule, Fluid};
use hotbed_model::scene::Nozzle as NozzleSpec;

#[derive(Clone, Debug)]
pub struct Nozzle {
    pub spec: NozzleSpec,
}

impl BoundaryKind for Nozzle {
    fn rule(&self, time: f64, axis: usize, fluid: &Fluid) -> FaceRule {
        let s = &self.spec;
        if time < s.switch_time {
            Inflow::rule_for(s.velocity, s.temperature, axis, fluid)
        } else {
            Inflow::rule_for(s.velocity_after, s.temperature_after, axis, fluid)
        }
    }
}
