//! Problem files of kneed walkers (`model = "kneed"`): the Ch. 4 prototype and the validation
//! walkers (McGeer's round-foot compass gait, Chen's kneed walker).
//!
//! The walker itself is a [`KneedSpec`] (its fields are the file's top-level keys and tables,
//! documented there); the file adds its `model` tag, a title and the `[optimise]` table.

use crate::check::FieldError;
use crate::models::kneed::{Boom, LegBody, Segment};
use crate::models::kneed_flat_foot::FlatFoot;
use crate::studies::kneed_optimise::{
    set_parameter, DesignVariableError, KneedOptimiseSpec, KneedOptimum,
};
use crate::studies::limit_cycle::LimitCycleReport;
use crate::studies::spec::kneed::{
    AnkleSpec, ElectricalSpec, GroundSpec, HipSpec, KneedGuess, KneesSpec,
};
use crate::studies::spec::{KneedSpec, SolverSpec};
use serde::{Deserialize, Serialize};

/// A kneed-walker problem file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "KneedFile", into = "KneedFile")]
pub struct KneedProblem {
    /// Must be `"kneed"`.
    pub model: String,
    /// Free text.
    pub title: String,
    /// The walker.
    pub spec: KneedSpec,
    /// A design optimisation (`stride optimise`); defaults apply without it.
    pub optimise: Option<KneedOptimiseSpec>,
}

/// The file's layout: the walker's fields at the top level beside `model`, `title` and
/// `[optimise]` (each documented on [`KneedSpec`]).
#[derive(Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct KneedFile {
    model: String,
    #[serde(default)]
    title: String,
    ground: GroundSpec,
    hip_mass: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    foot_radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    flat_foot: Option<FlatFoot>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ankle: Option<AnkleSpec>,
    leg: LegBody,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    motor_housing: Option<Segment>,
    #[serde(default)]
    boom: Boom,
    knees: KneesSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    hip: Option<HipSpec>,
    #[serde(default)]
    electrical: ElectricalSpec,
    #[serde(default)]
    allow_scuffing: bool,
    guess: KneedGuess,
    #[serde(default)]
    solver: SolverSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    optimise: Option<KneedOptimiseSpec>,
}

impl From<KneedFile> for KneedProblem {
    fn from(f: KneedFile) -> Self {
        KneedProblem {
            model: f.model,
            title: f.title,
            spec: KneedSpec {
                ground: f.ground,
                hip_mass: f.hip_mass,
                foot_radius: f.foot_radius,
                flat_foot: f.flat_foot,
                ankle: f.ankle,
                leg: f.leg,
                motor_housing: f.motor_housing,
                boom: f.boom,
                knees: f.knees,
                hip: f.hip,
                electrical: f.electrical,
                allow_scuffing: f.allow_scuffing,
                guess: f.guess,
                solver: f.solver,
            },
            optimise: f.optimise,
        }
    }
}

impl From<KneedProblem> for KneedFile {
    fn from(p: KneedProblem) -> Self {
        let w = p.spec;
        KneedFile {
            model: p.model,
            title: p.title,
            ground: w.ground,
            hip_mass: w.hip_mass,
            foot_radius: w.foot_radius,
            flat_foot: w.flat_foot,
            ankle: w.ankle,
            leg: w.leg,
            motor_housing: w.motor_housing,
            boom: w.boom,
            knees: w.knees,
            hip: w.hip,
            electrical: w.electrical,
            allow_scuffing: w.allow_scuffing,
            guess: w.guess,
            solver: w.solver,
            optimise: p.optimise,
        }
    }
}

impl KneedProblem {
    /// The walker's limit cycle ([`crate::studies::kneed::limit_cycle`]), its `parameters`
    /// the whole file (model, title, walker), as every result names the file it came from.
    pub fn limit_cycle(&self) -> LimitCycleReport {
        LimitCycleReport {
            parameters: serde_json::to_value(self).expect("a problem serializes"),
            ..crate::studies::kneed::limit_cycle(&self.spec)
        }
    }

    /// The problem at the optimum of `opt` (found on this problem): the design variables set to
    /// the optimum's, the guess its cycle's section state, the title naming the `command` that
    /// found it. An error names a design variable the walker does not have.
    pub fn at_optimum(
        &self,
        opt: &KneedOptimum,
        command: &str,
    ) -> Result<KneedProblem, DesignVariableError> {
        let mut best = self.clone();
        for (n, v) in opt.names.iter().zip(&opt.best.values) {
            set_parameter(&mut best.spec, n, *v)?;
        }
        let u = opt.best.fixed_point;
        best.spec.guess.theta1 = u[0];
        best.spec.guess.dtheta1 = u[1];
        best.spec.guess.dtheta2 = u[2];
        if best.spec.hip.is_some() {
            best.spec.guess.psi = Some(u[3]);
        }
        best.title = format!("{} — optimum of `{command}`", self.title);
        Ok(best)
    }

    /// Physical checks of the walker, then of the `[optimise]` table against it;
    /// `Err(FieldError)` names the first offending field.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.spec.validate()?;
        if let Some(spec) = &self.optimise {
            if self.spec.flat_foot.is_some() {
                return Err(FieldError::new(
                    "optimise".into(),
                    "optimising a kneed walker on flat feet is not available yet".into(),
                ));
            }
            spec.validate(&self.spec)?;
        }
        Ok(())
    }
}
