//! The constraint rows (benchmark Section 4), each an affine combination of variables and
//! atoms, built item by item in the order of the [module documentation](super).

use super::atoms::{
    AtomGroups, OUT_ACCEL, OUT_FX, OUT_FZ, OUT_HDOT, OUT_HIP_X, OUT_HIP_Z, OUT_POWER, OUT_SWING_X,
    OUT_SWING_Z,
};
use super::evaluate::Cache;
use super::layout::Layout;
use crate::models::five_link::{ANGLE_NAMES, NL, RATE_NAMES};
use crate::planning::GaitSpec;
use std::f64::consts::PI;

/// An affine row `lo ≤ constant + Σ lin + Σ coef·atom ≤ hi`.
#[derive(Clone, Debug)]
pub(super) struct RowDef {
    pub(super) name: String,
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) constant: f64,
    /// `(variable, coefficient)`.
    pub(super) lin: Vec<(usize, f64)>,
    /// `(group, output, coefficient)`.
    pub(super) atoms: Vec<(usize, usize, f64)>,
}

/// Linear terms `(variable, coefficient)` of a row.
type Lin = Vec<(usize, f64)>;
/// Atom terms `(group, output, coefficient)` of a row.
type Atoms = Vec<(usize, usize, f64)>;

impl RowDef {
    /// `constant + … = 0`.
    fn eq(name: String, constant: f64, lin: Lin, atoms: Atoms) -> Self {
        RowDef {
            name,
            lo: 0.0,
            hi: 0.0,
            constant,
            lin,
            atoms,
        }
    }

    /// `… ≥ lo`.
    fn geq(name: String, lo: f64, lin: Lin, atoms: Atoms) -> Self {
        RowDef {
            name,
            lo,
            hi: f64::INFINITY,
            constant: 0.0,
            lin,
            atoms,
        }
    }

    /// `0 ≤ … ≤ hi`, linear.
    fn range(name: String, hi: f64, lin: Lin) -> Self {
        RowDef {
            name,
            lo: 0.0,
            hi,
            constant: 0.0,
            lin,
            atoms: vec![],
        }
    }

    /// The row's value at `w` with the atom values of `cache`.
    pub(super) fn value(&self, w: &[f64], cache: &Cache) -> f64 {
        let mut v = self.constant;
        for &(col, coef) in &self.lin {
            v += coef * w[col];
        }
        for &(g, o, coef) in &self.atoms {
            v += coef * cache.groups[g].val[o];
        }
        v
    }

    /// How far the value `c` lies outside `[lo, hi]` (infinite for NaN).
    pub(super) fn violation(&self, c: f64) -> f64 {
        if c.is_nan() {
            f64::INFINITY
        } else {
            (self.lo - c).max(c - self.hi).max(0.0)
        }
    }
}

/// All rows of the NLP, in benchmark order.
pub(super) fn build(spec: &GaitSpec, layout: &Layout, atoms: &AtomGroups) -> Vec<RowDef> {
    let mut b = Rows {
        spec,
        lay: layout,
        atoms,
        rows: Vec::new(),
    };
    b.defects();
    b.torso();
    b.boundary_posture();
    b.periodicity();
    b.impact_cone();
    b.path();
    b.clearance();
    b.knee_ranges();
    b.work_slacks();
    b.rows
}

/// The rows built so far, with what they are built from.
struct Rows<'a> {
    spec: &'a GaitSpec,
    lay: &'a Layout,
    atoms: &'a AtomGroups,
    rows: Vec<RowDef>,
}

impl Rows<'_> {
    /// Item 1: collocation defects, ten per interval.
    fn defects(&mut self) {
        let (lay, a) = (self.lay, self.atoms);
        let (h, hs) = (lay.h, lay.hs);
        for k in 0..lay.intervals {
            for i in 0..NL {
                let mut lin = vec![(lay.theta(k + 1, i), 1.0), (lay.theta(k, i), -1.0)];
                lin.push((lay.omega(k, i), -h / 2.0));
                lin.push((lay.omega(k + 1, i), -h / 2.0));
                let atoms = if hs {
                    let c = h * h / 12.0;
                    vec![
                        (a.node(k), OUT_ACCEL + i, -c),
                        (a.node(k + 1), OUT_ACCEL + i, c),
                    ]
                } else {
                    Vec::new()
                };
                self.rows.push(RowDef::eq(
                    format!("defect[k={k},{}]", ANGLE_NAMES[i]),
                    0.0,
                    lin,
                    atoms,
                ));
            }
            for j in 0..NL {
                let lin = vec![(lay.omega(k + 1, j), 1.0), (lay.omega(k, j), -1.0)];
                let atoms = if hs {
                    vec![
                        (a.node(k), OUT_ACCEL + j, -h / 6.0),
                        (a.mid(k), OUT_ACCEL + j, -4.0 * h / 6.0),
                        (a.node(k + 1), OUT_ACCEL + j, -h / 6.0),
                    ]
                } else {
                    vec![
                        (a.node(k), OUT_ACCEL + j, -h / 2.0),
                        (a.node(k + 1), OUT_ACCEL + j, -h / 2.0),
                    ]
                };
                self.rows.push(RowDef::eq(
                    format!("defect[k={k},{}]", RATE_NAMES[j]),
                    0.0,
                    lin,
                    atoms,
                ));
            }
        }
    }

    /// Item 2: torso upright at t = 0, no torso acceleration anywhere.
    fn torso(&mut self) {
        let (lay, a) = (self.lay, self.atoms);
        let rows = &mut self.rows;
        rows.push(RowDef::eq(
            "torso_theta3[k=0]".into(),
            0.0,
            vec![(lay.theta(0, 2), 1.0)],
            vec![],
        ));
        rows.push(RowDef::eq(
            "torso_omega3[k=0]".into(),
            0.0,
            vec![(lay.omega(0, 2), 1.0)],
            vec![],
        ));
        for k in 0..=lay.intervals {
            rows.push(RowDef::eq(
                format!("torso_accel[k={k}]"),
                0.0,
                vec![],
                vec![(a.node(k), OUT_ACCEL + 2, 1.0)],
            ));
        }
        if lay.hs {
            for k in 0..lay.intervals {
                rows.push(RowDef::eq(
                    format!("torso_accel[m={k}]"),
                    0.0,
                    vec![],
                    vec![(a.mid(k), OUT_ACCEL + 2, 1.0)],
                ));
            }
        }
    }

    /// Item 3: swing ankle and hip positions at t = 0.
    fn boundary_posture(&mut self) {
        let spec = self.spec;
        let sl = spec.step_length;
        for (name, out, target) in [
            ("boundary_swing_x", OUT_SWING_X, -sl),
            ("boundary_swing_z", OUT_SWING_Z, 0.0),
            ("boundary_hip_x", OUT_HIP_X, -sl / 2.0),
            ("boundary_hip_z", OUT_HIP_Z, spec.hip_height),
        ] {
            self.rows.push(RowDef::eq(
                name.into(),
                -target,
                vec![],
                vec![(self.atoms.node(0), out, 1.0)],
            ));
        }
    }

    /// Item 4: periodicity through the impact and the relabelling of the legs.
    fn periodicity(&mut self) {
        let (lay, n_int) = (self.lay, self.lay.intervals);
        for (i, src, shift) in [(0, 4, PI), (1, 3, PI), (3, 1, -PI), (4, 0, -PI)] {
            self.rows.push(RowDef::eq(
                format!("periodic[{}]", ANGLE_NAMES[i]),
                -shift,
                vec![(lay.theta(0, i), 1.0), (lay.theta(n_int, src), -1.0)],
                vec![],
            ));
        }
        for i in 0..NL {
            self.rows.push(RowDef::eq(
                format!("periodic[{}]", RATE_NAMES[i]),
                0.0,
                vec![(lay.omega(0, i), 1.0)],
                vec![(self.atoms.impact(), NL - 1 - i, -1.0)],
            ));
        }
    }

    /// Item 5: the impact impulse inside the friction cone.
    fn impact_cone(&mut self) {
        let mu = self.spec.impact_friction;
        let impact = self.atoms.impact();
        self.rows.push(RowDef::geq(
            "impact_cone_back".into(),
            0.0,
            vec![],
            vec![(impact, NL + 1, mu), (impact, NL, -1.0)],
        ));
        self.rows.push(RowDef::geq(
            "impact_cone_front".into(),
            0.0,
            vec![],
            vec![(impact, NL + 1, mu), (impact, NL, 1.0)],
        ));
    }

    /// Item 6: ZMP, CMP and friction rows at every node, then (HS) every midpoint.
    fn path(&mut self) {
        let (lay, a) = (self.lay, self.atoms);
        for k in 0..=lay.intervals {
            let rows = self.path_rows(format!("k={k}"), a.node(k), lay.tau(k, 0));
            self.rows.extend(rows);
        }
        if lay.hs {
            for k in 0..lay.intervals {
                let rows = self.path_rows(format!("m={k}"), a.mid(k), lay.tau_mid(k, 0));
                self.rows.extend(rows);
            }
        }
    }

    /// The six path rows at one point: atom group `g`, stance-ankle torque variable `tau1`.
    fn path_rows(&self, label: String, g: usize, tau1: usize) -> Vec<RowDef> {
        let model = &self.spec.model;
        let c_cmp = self.spec.cmp_ratio * model.foot_length();
        let fr = self.spec.friction;
        vec![
            RowDef::geq(
                format!("zmp_heel[{label}]"),
                0.0,
                vec![(tau1, -1.0)],
                vec![(g, OUT_FZ, model.heel)],
            ),
            RowDef::geq(
                format!("zmp_toe[{label}]"),
                0.0,
                vec![(tau1, 1.0)],
                vec![(g, OUT_FZ, model.toe)],
            ),
            RowDef::geq(
                format!("cmp_ahead[{label}]"),
                0.0,
                vec![],
                vec![(g, OUT_FZ, c_cmp), (g, OUT_HDOT, -1.0)],
            ),
            RowDef::geq(
                format!("cmp_behind[{label}]"),
                0.0,
                vec![],
                vec![(g, OUT_FZ, c_cmp), (g, OUT_HDOT, 1.0)],
            ),
            RowDef::geq(
                format!("friction_fwd[{label}]"),
                0.0,
                vec![],
                vec![(g, OUT_FZ, fr), (g, OUT_FX, -1.0)],
            ),
            RowDef::geq(
                format!("friction_bwd[{label}]"),
                0.0,
                vec![],
                vec![(g, OUT_FZ, fr), (g, OUT_FX, 1.0)],
            ),
        ]
    }

    /// Item 7: swing-ankle clearance, `H_m` at mid-step and the optional profile elsewhere.
    fn clearance(&mut self) {
        let (spec, lay, a) = (self.spec, self.lay, self.atoms);
        let (h, n_int) = (lay.h, lay.intervals);
        let floor = |t: f64| match &spec.clearance_profile {
            Some(p) => p.fraction * spec.clearance * (PI * t / spec.period).sin(),
            None => 0.0,
        };
        for k in 1..n_int {
            let lo = if 2 * k == n_int {
                spec.clearance
            } else {
                floor(k as f64 * h)
            };
            self.rows.push(RowDef::geq(
                format!("clearance[k={k}]"),
                lo,
                vec![],
                vec![(a.node(k), OUT_SWING_Z, 1.0)],
            ));
        }
        if lay.hs {
            for k in 0..n_int {
                self.rows.push(RowDef::geq(
                    format!("clearance[m={k}]"),
                    floor((k as f64 + 0.5) * h),
                    vec![],
                    vec![(a.mid(k), OUT_SWING_Z, 1.0)],
                ));
            }
        }
    }

    /// Item 8: stance and swing knee angles in `[0, knee_max]`.
    fn knee_ranges(&mut self) {
        let (lay, knee_max) = (self.lay, self.spec.knee_max);
        let (h, n_int) = (lay.h, lay.intervals);
        for k in 1..n_int {
            self.rows.push(RowDef::range(
                format!("stance_knee[k={k}]"),
                knee_max,
                vec![(lay.theta(k, 0), 1.0), (lay.theta(k, 1), -1.0)],
            ));
            self.rows.push(RowDef::range(
                format!("swing_knee[k={k}]"),
                knee_max,
                vec![(lay.theta(k, 4), 1.0), (lay.theta(k, 3), -1.0)],
            ));
        }
        if lay.hs {
            // θ_m = (θ_k + θ_{k+1})/2 + (h/8)(ω_k − ω_{k+1}), linear in w.
            let mid_angle = |k: usize, i: usize, s: f64| {
                vec![
                    (lay.theta(k, i), 0.5 * s),
                    (lay.theta(k + 1, i), 0.5 * s),
                    (lay.omega(k, i), h / 8.0 * s),
                    (lay.omega(k + 1, i), -h / 8.0 * s),
                ]
            };
            for k in 0..n_int {
                let mut lin = mid_angle(k, 0, 1.0);
                lin.extend(mid_angle(k, 1, -1.0));
                self.rows
                    .push(RowDef::range(format!("stance_knee[m={k}]"), knee_max, lin));
                let mut lin = mid_angle(k, 4, 1.0);
                lin.extend(mid_angle(k, 3, -1.0));
                self.rows
                    .push(RowDef::range(format!("swing_knee[m={k}]"), knee_max, lin));
            }
        }
    }

    /// Item 9: the work slacks `p − n = τ q̇` per joint at every node, then (HS) midpoint.
    fn work_slacks(&mut self) {
        let (lay, a) = (self.lay, self.atoms);
        for k in 0..=lay.intervals {
            for j in 0..NL {
                self.rows.push(RowDef::eq(
                    format!("work[k={k},τ{}]", j + 1),
                    0.0,
                    vec![(lay.pos_work(k, j), 1.0), (lay.neg_work(k, j), -1.0)],
                    vec![(a.node(k), OUT_POWER + j, -1.0)],
                ));
            }
        }
        if lay.hs {
            for k in 0..lay.intervals {
                for j in 0..NL {
                    self.rows.push(RowDef::eq(
                        format!("work[m={k},τ{}]", j + 1),
                        0.0,
                        vec![
                            (lay.pos_work_mid(k, j), 1.0),
                            (lay.neg_work_mid(k, j), -1.0),
                        ],
                        vec![(a.mid(k), OUT_POWER + j, -1.0)],
                    ));
                }
            }
        }
    }
}
