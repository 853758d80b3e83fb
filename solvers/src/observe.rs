//! Iteration observers (after argmin's `Observe`): the SQP, the interior-point method, Newton's
//! fixed-point iteration and continuation report each new iterate to an [`Observer`], e.g. to
//! drive a progress bar. Observing never changes a solve: the solvers hand out what they have
//! computed anyway.

/// One iterate, as an observer sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration<'a> {
    /// Iteration index: 0 is the start point (SQP, IPM) or the first applied update (Newton)
    /// or the first point of the branch (continuation); see each solver's `*_observed`.
    pub iteration: usize,
    /// The iterate: the NLP variables (SQP, IPM), `u` (Newton), `(u, λ)` (continuation).
    pub x: &'a [f64],
    /// The objective at `x` (NaN where there is none: Newton, continuation).
    pub objective: f64,
    /// The solver's residual at `x`: the max-norm constraint violation (SQP, IPM),
    /// `‖f(u) − u‖∞` (Newton, continuation).
    pub residual: f64,
}

/// Receives every iterate of a solve, in order.
pub trait Observer {
    /// Called once per iterate.
    fn observe(&mut self, iteration: &Iteration<'_>);
}

/// Any `FnMut(&Iteration)` observes.
impl<F: FnMut(&Iteration<'_>)> Observer for F {
    fn observe(&mut self, iteration: &Iteration<'_>) {
        self(iteration)
    }
}

/// The observer of the plain `solve` functions: ignores everything.
pub struct Quiet;

impl Observer for Quiet {
    fn observe(&mut self, _: &Iteration<'_>) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closures_observe_and_quiet_ignores() {
        let mut seen = Vec::new();
        let mut record = |it: &Iteration<'_>| seen.push((it.iteration, it.x.to_vec()));
        let x = [1.0, 2.0];
        let it = Iteration {
            iteration: 3,
            x: &x,
            objective: 0.5,
            residual: 1e-9,
        };
        record.observe(&it);
        Quiet.observe(&it);
        assert_eq!(seen, vec![(3, vec![1.0, 2.0])]);
    }
}
