//! Dolan–Moré performance profiles for comparing solvers over a set of problems.
//!
//! E. D. Dolan and J. J. Moré, "Benchmarking optimization software with performance
//! profiles", Math. Program. 91 (2002). With `t_{p,s}` the cost (time, iterations) of solver
//! `s` on problem `p`, `∞` where it failed (did not converge, or converged to a wrong answer),
//! the performance ratio is `r_{p,s} = t_{p,s} / min_s t_{p,s}` and the profile of solver `s`
//! is `ρ_s(τ) = |{p : r_{p,s} ≤ τ}| / |P|`: the fraction of problems it solves within a factor
//! `τ` of the best solver. `ρ_s(1)` is the fraction it wins (ties count for every solver
//! tied), `ρ_s(∞)` the fraction it solves at all. Problems no solver solves count in `|P|`
//! and are never solved.

/// The profile of one solver: the step function `ρ(τ)` as its jump points `(τ, ρ)` by
/// increasing `τ` (`ρ` is constant from each `τ` up to the next), starting at `τ = 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Jump points `(τ, ρ(τ))`; the first has `τ = 1`.
    pub steps: Vec<(f64, f64)>,
    /// `ρ(∞)`: the fraction of problems solved at all.
    pub solved: f64,
}

impl Profile {
    /// `ρ(τ)`.
    pub fn at(&self, tau: f64) -> f64 {
        self.steps
            .iter()
            .take_while(|(t, _)| *t <= tau)
            .last()
            .map_or(0.0, |(_, r)| *r)
    }
}

/// Profiles of every solver from `costs[p][s]` (`None`, a non-finite or a non-positive cost:
/// a failure). Every row must have one entry per solver; `None` if the rows disagree or
/// there are no problems.
pub fn profiles(costs: &[Vec<Option<f64>>]) -> Option<Vec<Profile>> {
    let solvers = costs.first()?.len();
    if costs.iter().any(|row| row.len() != solvers) {
        return None;
    }
    let valid = |c: &Option<f64>| c.filter(|v| v.is_finite() && *v > 0.0);
    let problems = costs.len() as f64;
    // Ratios per solver, failures left out.
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); solvers];
    for row in costs {
        let best = row.iter().filter_map(valid).fold(f64::INFINITY, f64::min);
        if !best.is_finite() {
            continue;
        }
        for (s, c) in row.iter().enumerate() {
            if let Some(v) = valid(c) {
                ratios[s].push(v / best);
            }
        }
    }
    Some(
        ratios
            .into_iter()
            .map(|mut r| {
                r.sort_by(f64::total_cmp);
                let mut steps = vec![(1.0, 0.0)];
                for (i, &tau) in r.iter().enumerate() {
                    let rho = (i + 1) as f64 / problems;
                    match steps.last_mut() {
                        Some(last) if last.0 == tau => last.1 = rho,
                        _ => steps.push((tau, rho)),
                    }
                }
                Profile {
                    solved: r.len() as f64 / problems,
                    steps,
                }
            })
            .collect(),
    )
}

/// The geometric mean of `a_p / b_p` over the problems both solved (`None` if there is none):
/// the usual summary of how much faster solver `b` is than `a` (> 1: `b` faster).
pub fn geometric_mean_ratio(a: &[Option<f64>], b: &[Option<f64>]) -> Option<f64> {
    let logs: Vec<f64> = a
        .iter()
        .zip(b)
        .filter_map(|(x, y)| match (x, y) {
            (Some(x), Some(y)) if *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite() => {
                Some((x / y).ln())
            }
            _ => None,
        })
        .collect();
    (!logs.is_empty()).then(|| (logs.iter().sum::<f64>() / logs.len() as f64).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three problems, two solvers: A wins p1 (1 against 2), B wins p2 (3 against 6), A alone
    /// solves p3, nobody solves p4.
    #[test]
    fn profiles_of_a_small_table_by_hand() {
        let costs = vec![
            vec![Some(1.0), Some(2.0)],
            vec![Some(6.0), Some(3.0)],
            vec![Some(5.0), None],
            vec![None, Some(f64::NAN)],
        ];
        let p = profiles(&costs).unwrap();
        // A: ratios 1 (p1), 2 (p2), 1 (p3) of 4 problems.
        assert_eq!(p[0].steps, vec![(1.0, 0.5), (2.0, 0.75)]);
        assert_eq!(p[0].solved, 0.75);
        // B: ratios 2 (p1), 1 (p2).
        assert_eq!(p[1].steps, vec![(1.0, 0.25), (2.0, 0.5)]);
        assert_eq!(p[1].solved, 0.5);
        assert_eq!(p[0].at(1.5), 0.5);
        assert_eq!(p[1].at(0.9), 0.0);
        assert_eq!(p[1].at(100.0), 0.5);
        // Ties count for both.
        let tie = profiles(&[vec![Some(2.0), Some(2.0)]]).unwrap();
        assert_eq!(tie[0].at(1.0), 1.0);
        assert_eq!(tie[1].at(1.0), 1.0);
        assert!(profiles(&[vec![Some(1.0)], vec![Some(1.0), Some(2.0)]]).is_none());
    }

    #[test]
    fn geometric_mean_over_commonly_solved_problems() {
        let a = [Some(4.0), Some(1.0), None];
        let b = [Some(1.0), Some(1.0), Some(3.0)];
        // √(4 · 1) = 2.
        assert!((geometric_mean_ratio(&a, &b).unwrap() - 2.0).abs() < 1e-12);
        assert!(geometric_mean_ratio(&[None], &[Some(1.0)]).is_none());
    }
}
