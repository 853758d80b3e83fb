//! Census tables of a sweep's points, generated from the points themselves so that the text
//! that summarises a study cannot drift from its data: why the failed points failed, and which
//! posture each converged step starts in against the backside stiffness `r·K_ft`.
//!
//! Conventions: `r·K_ft` is `actuation.ratio × actuation.k_ft` in N·m/rad, each taken from the
//! point's parameters or, when not a grid axis, from the base problem. Failure kinds are
//! classified from the point's status text, the first cause winning (a posture-sequence change
//! that ends in running counts as a posture change).

use super::sweep::{get_parameter, PointResult};
use crate::studies::spec::FlatFootSpec;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Why a sweep point has no limit cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum FailureKind {
    /// The family of cycles turns back at a fold before the point (arclength continuation).
    Fold,
    /// The posture sequence changed along the continuation step.
    PostureChange,
    /// Newton stopped at its iteration limit (no convergence; not a diagnosed fold).
    IterationLimit,
    /// The total vertical ground force reached zero (running).
    Running,
    /// No consistent contact set (a compressive contact solution does not exist).
    ContactFailure,
    /// The walker fell.
    Fall,
    /// Anything else (the status is listed verbatim).
    Other,
}

impl FailureKind {
    /// Classifies a failed point's status text (see the module conventions).
    pub fn of(status: &str) -> FailureKind {
        if status.starts_with("fold") {
            FailureKind::Fold
        } else if status.starts_with("posture sequence changed") {
            FailureKind::PostureChange
        } else if status.contains("MaxIterations") {
            FailureKind::IterationLimit
        } else if status.contains("running") {
            FailureKind::Running
        } else if status.contains("contact failure") {
            FailureKind::ContactFailure
        } else if status.contains("fall at") {
            FailureKind::Fall
        } else {
            FailureKind::Other
        }
    }

    /// One or two words for a table cell without a cycle.
    pub fn short(self) -> &'static str {
        match self {
            FailureKind::Fold => "fold",
            FailureKind::PostureChange => "posture change",
            FailureKind::IterationLimit => "no convergence",
            FailureKind::Running => "running",
            FailureKind::ContactFailure => "contact failure",
            FailureKind::Fall => "fall",
            FailureKind::Other => "failed",
        }
    }

    /// Plain-words label used in the tables.
    pub fn label(self) -> &'static str {
        match self {
            FailureKind::Fold => "fold (the family turns back before the point)",
            FailureKind::PostureChange => "posture-sequence change",
            FailureKind::IterationLimit => "Newton iteration limit",
            FailureKind::Running => "running (vertical ground force zero)",
            FailureKind::ContactFailure => "contact failure (no compressive contact set)",
            FailureKind::Fall => "fall",
            FailureKind::Other => "other",
        }
    }
}

/// `name = value` pairs of a point's parameters.
fn at(p: &PointResult) -> String {
    p.parameters
        .iter()
        .map(|(k, v)| format!("{} {v}", k.rsplit('.').next().unwrap_or(k)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Markdown table of the failed points by kind: count and where.
pub fn failure_table(points: &[PointResult]) -> String {
    let mut kinds: BTreeMap<FailureKind, Vec<&PointResult>> = BTreeMap::new();
    for p in points.iter().filter(|p| !p.converged) {
        kinds.entry(FailureKind::of(&p.status)).or_default().push(p);
    }
    let failed: usize = kinds.values().map(Vec::len).sum();
    let mut s = format!(
        "{failed} of {} points have no limit cycle.\n\n| why | points | where |\n|---|---|---|\n",
        points.len()
    );
    for (kind, pts) in &kinds {
        let wheres: Vec<String> = pts.iter().map(|p| format!("({})", at(p))).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            kind.label(),
            pts.len(),
            wheres.join("; ")
        );
    }
    s
}

/// Markdown table of the points settled by arclength continuation
/// ([`crate::studies::family::settle`]): where, and what each family traced towards the point
/// found there.
pub fn settled_table(points: &[PointResult], continuation: &str) -> String {
    let settled: Vec<&PointResult> = points.iter().filter(|p| !p.settled.is_empty()).collect();
    if settled.is_empty() {
        return "No point needed settling.\n".into();
    }
    let mut s =
        String::from("| point | cycle | what arclength continuation found |\n|---|---|---|\n");
    for p in settled {
        let found: Vec<String> = p.settled.iter().map(|x| x.describe(continuation)).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            at(p),
            if p.converged { "found" } else { "none" },
            found.join("; ")
        );
    }
    s
}

/// Backside stiffness `r·K_ft` [N·m/rad] of a point (parameters first, then `base`).
pub fn backside_stiffness(base: &FlatFootSpec, p: &PointResult) -> Option<f64> {
    let get = |n: &str| {
        p.parameters
            .iter()
            .find(|(k, _)| k == n)
            .map(|(_, v)| *v)
            .or_else(|| get_parameter(base, n))
    };
    Some(get("actuation.ratio")? * get("actuation.k_ft")?)
}

/// Markdown table of the converged period-one points by the first posture of their step,
/// in bands of the backside stiffness `r·K_ft`: points sorted by `r·K_ft` (rounded to 1e-9
/// against representation noise of the products), consecutive values with the same set of
/// first postures merged into one band; per band the postures, how many points, and how many
/// of them have single-support heel-off. A band with two postures means points at the same
/// `r·K_ft` start differently.
pub fn first_posture_table(base: &FlatFootSpec, points: &[PointResult]) -> String {
    // r·K_ft in units of 1e-9 → (posture → (points, with heel-off)).
    type Postures<'a> = BTreeMap<&'a str, (usize, usize)>;
    let mut by: BTreeMap<i64, Postures<'_>> = BTreeMap::new();
    for p in points.iter().filter(|p| p.converged && p.period == 1) {
        let (Some(first), Some(rk)) = (p.postures.first(), backside_stiffness(base, p)) else {
            continue;
        };
        let e = by
            .entry((rk * 1e9).round() as i64)
            .or_default()
            .entry(first.as_str())
            .or_default();
        e.0 += 1;
        e.1 += usize::from(p.heel_off);
    }
    // Bands: (from, to, postures, points, with heel-off).
    let mut bands: Vec<(i64, i64, Vec<&str>, usize, usize)> = Vec::new();
    for (rk, postures) in &by {
        let names: Vec<&str> = postures.keys().copied().collect();
        let (n, heel) = postures
            .values()
            .fold((0, 0), |(a, b), (n, h)| (a + n, b + h));
        match bands.last_mut() {
            Some(band) if band.2 == names => {
                band.1 = *rk;
                band.3 += n;
                band.4 += heel;
            }
            _ => bands.push((*rk, *rk, names, n, heel)),
        }
    }
    let mut s = String::from(
        "| r·K_ft from [N·m/rad] | to | first posture | converged points | with heel-off |\n|---|---|---|---|---|\n",
    );
    for (lo, hi, names, n, heel) in bands {
        let names: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {n} | {heel} |",
            lo as f64 / 1e9,
            hi as f64 / 1e9,
            names.join(" and ")
        );
    }
    s
}

/// The census file a sweep writes beside its points (`census.md`).
pub fn census(base: &FlatFootSpec, points: &[PointResult], command: &str) -> String {
    // The continuation axis is the last of a point's parameters (grid order).
    let continuation = points
        .first()
        .and_then(|p| p.parameters.last())
        .map_or("", |(k, _)| k.as_str());
    format!(
        "# Census of the sweep's points\n\nGenerated by `{command}` from its own points (`points.json`).\n\n## Failures\n\n{}\n## Points settled by arclength continuation\n\nWhere natural-parameter continuation failed, the families through the converged neighbours along `{continuation}` were traced towards the point.\n\n{}\n## First posture of the step against the backside stiffness r·K_ft\n\n{}",
        failure_table(points),
        settled_table(points, continuation),
        first_posture_table(base, points)
    )
}
