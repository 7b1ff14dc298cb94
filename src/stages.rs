//! Where each stage of a pair ran, for the `stages` attribute of the provenance
//! (e.g. `pre:gpu deform:gpu correlate:gpu validate:cpu`): the engine says where it puts the
//! stages it owns ([`crate::correlate::Engine::placement`]), the settings say which stages ran.

use crate::correlate::multipass::{Deformation, Interpolation};
use crate::pipeline::PairSettings;

/// The processor a stage runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    Cpu,
    Gpu,
}

impl Place {
    pub fn name(self) -> &'static str {
        match self {
            Place::Cpu => "cpu",
            Place::Gpu => "gpu",
        }
    }
}

/// Where an engine runs the stages it owns, for frames of a given size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    pub pre: Place,
    pub prefilter: Place,
    pub deform: Place,
    pub correlate: Place,
}

impl Placement {
    pub const CPU: Placement = Placement {
        pre: Place::Cpu,
        prefilter: Place::Cpu,
        deform: Place::Cpu,
        correlate: Place::Cpu,
    };
}

/// The stages `settings` runs, in order, each with where it ran: rectification and the
/// validation and fill of predictors and fields are CPU code on every engine.
pub fn describe(settings: &PairSettings, placement: Placement, rectified: bool) -> String {
    let mut stages = Vec::new();
    if rectified {
        stages.push(("rectify", Place::Cpu));
    }
    if !settings.enhance.is_identity() {
        stages.push(("pre", placement.pre));
    }
    if let Some(m) = &settings.multipass {
        if m.passes.len() > 1 && m.deformation != Deformation::None {
            if matches!(
                m.interpolation,
                Interpolation::Bspline | Interpolation::Bspline5
            ) {
                stages.push(("prefilter", placement.prefilter));
            }
            stages.push(("deform", placement.deform));
        }
    }
    stages.push(("correlate", placement.correlate));
    let post = &settings.post;
    let multipass = settings
        .multipass
        .as_ref()
        .is_some_and(|m| m.passes.len() > 1);
    if multipass || !post.validation.filters.is_empty() || post.replacement.is_some() {
        stages.push(("validate", Place::Cpu));
    }
    stages
        .iter()
        .map(|(s, p)| format!("{s}:{}", p.name()))
        .collect::<Vec<_>>()
        .join(" ")
}
