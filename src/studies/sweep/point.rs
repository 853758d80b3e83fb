//! The record of one grid point: a converged cycle with its metrics, or a failure.

use super::continuation::{Anchor, Solved};
use crate::gait::GaitMetrics;
use crate::hybrid::step_map::{self, has_heel_off};
use crate::studies::family::Settlement;
use crate::studies::limit_cycle::{sim_settings, step_metrics, walker};
use crate::studies::spec::FlatFootSpec;
use serde::{Deserialize, Serialize};

/// Result at one grid point.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PointResult {
    /// Branch number (order of [`Grid::branches`](super::Grid::branches)).
    pub branch: usize,
    /// Index along the continuation axis.
    pub index: usize,
    /// Parameter values (grid axes, in grid order).
    pub parameters: Vec<(String, f64)>,
    /// A limit cycle was found (of period `period`).
    pub converged: bool,
    /// `converged`, or why not (fold, posture-sequence change, fall, …).
    pub status: String,
    /// 1 for a period-one gait, 2 for a period-two (asymmetric) gait.
    pub period: usize,
    /// Section states `(θ1, θ2, θ̇1)` (of the first step for period two).
    pub fixed_point: [f64; 3],
    /// Floquet multipliers `[re, im]` (of the `period`-step map).
    pub floquet_multipliers: Vec<[f64; 2]>,
    /// Largest Floquet modulus (NaN, written as `null`, when there is no cycle).
    #[serde(deserialize_with = "null_as_nan")]
    pub spectral_radius: f64,
    /// Spectral radius below 1.
    pub stable: bool,
    /// Posture sequence of one step.
    pub postures: Vec<String>,
    /// Single-support heel-off occurs.
    pub heel_off: bool,
    /// Metrics (thesis and plain conventions; averaged over the steps of a period-two gait).
    pub metrics: Option<GaitMetrics>,
    /// Newton iterations at this point (summed over continuation sub-steps).
    pub newton_iterations: usize,
    /// Smallest stance-heel force in flat-foot single support (period-one gaits).
    pub heel_margin: Option<step_map::HeelMargin>,
    /// Where natural-parameter continuation failed: what arclength continuation from the
    /// converged neighbours along the continuation axis found (one entry per neighbour traced).
    #[serde(default)]
    pub settled: Vec<Settlement>,
}

/// JSON writes NaN as `null`; read it back as NaN.
fn null_as_nan<'de, De: serde::Deserializer<'de>>(d: De) -> Result<f64, De::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Full record of a converged point (metrics, postures, heel-off) of period `period`.
pub(super) fn record(
    p: &FlatFootSpec,
    branch: usize,
    index: usize,
    params: Vec<(String, f64)>,
    sol: &Solved,
    period: usize,
    iterations: usize,
) -> PointResult {
    let w = walker(p);
    let s = sim_settings(&p.solver);
    let mut u = sol.u;
    let mut postures = Vec::new();
    let mut sum: Option<GaitMetrics> = None;
    let mut status = "converged".to_string();
    for _ in 0..period {
        match step_map::step(&w, &u, &s, None) {
            Ok(st) => {
                if postures.is_empty() {
                    postures = st.postures.iter().map(|n| n.0.clone()).collect();
                }
                let m = step_metrics(&p.geometry, &st);
                sum = Some(match sum {
                    None => m,
                    Some(a) => average(&a, &m),
                });
                u = st.u_next;
            }
            Err(e) => {
                status = format!("model_failure: {e}");
                sum = None;
                break;
            }
        }
    }
    let names: Vec<crate::hybrid::contact::PostureName> = postures
        .iter()
        .map(|n| crate::hybrid::contact::PostureName(n.clone()))
        .collect();
    PointResult {
        branch,
        index,
        parameters: params,
        converged: sum.is_some(),
        status,
        period,
        fixed_point: sol.u,
        floquet_multipliers: sol.multipliers.clone(),
        spectral_radius: sol.rho,
        stable: sol.rho < 1.0,
        heel_off: has_heel_off(&names),
        postures,
        metrics: sum,
        newton_iterations: iterations,
        heel_margin: if period == 1 {
            step_map::heel_margin(&w, &sol.u, &s)
        } else {
            None
        },
        settled: Vec::new(),
    }
}

fn average(a: &GaitMetrics, b: &GaitMetrics) -> GaitMetrics {
    let m = |x: f64, y: f64| 0.5 * (x + y);
    GaitMetrics {
        step_length: m(a.step_length, b.step_length),
        step_period: m(a.step_period, b.step_period),
        froude: m(a.froude, b.froude),
        w_act: m(a.w_act, b.w_act),
        cot: m(a.cot, b.cot),
        plain: crate::gait::PlainMetrics {
            step_length_m: m(a.plain.step_length_m, b.plain.step_length_m),
            step_length: m(a.plain.step_length, b.plain.step_length),
            step_period_s: m(a.plain.step_period_s, b.plain.step_period_s),
            step_period: m(a.plain.step_period, b.plain.step_period),
            speed: m(a.plain.speed, b.plain.speed),
            froude: m(a.plain.froude, b.plain.froude),
            cot: m(a.plain.cot, b.plain.cot),
        },
    }
}

pub(super) fn failed_point(
    branch: usize,
    index: usize,
    params: Vec<(String, f64)>,
    status: String,
    last: &Anchor,
) -> PointResult {
    PointResult {
        branch,
        index,
        parameters: params,
        converged: false,
        status,
        period: 0,
        fixed_point: last.u,
        floquet_multipliers: Vec::new(),
        spectral_radius: f64::NAN,
        stable: false,
        postures: Vec::new(),
        heel_off: false,
        metrics: None,
        newton_iterations: 0,
        heel_margin: None,
        settled: Vec::new(),
    }
}
