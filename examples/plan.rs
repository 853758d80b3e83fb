//! A five-link gait plan (Chapter 2): the benchmark case `ref_T1.5` with N = 20 trapezoidal
//! intervals, solved by SQP, and its Section 6 metrics.
//!
//! `cargo run --release --example plan`

use stride::planning::{self, metrics, GaitSpec, Scheme};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let spec = GaitSpec::reference(20, Scheme::Trap);
    let prepared = planning::prepare(&spec)?;
    let out = prepared.solve(&planning::default_settings());
    let sol = out.solution.summary();
    println!(
        "{} after {} SQP iterations: objective {:.6}, constraint violation {:.1e} ({} variables, {} rows)",
        out.solution.status(),
        sol.iterations,
        sol.objective,
        sol.constraint_violation,
        out.size.0,
        out.size.1
    );
    if !out.converged() {
        return Err(format!("SQP did not converge: {}", out.solution.status()).into());
    }
    let points = metrics::points(&prepared.nlp, sol.x)?;
    let m = metrics::metrics(&spec, &points)?;
    println!(
        "cost of transport {:.5}, Froude {:.4}, ZMP in [{:.4}, {:.4}] m, peak friction ratio {:.3}",
        m.cot_mech, m.froude, m.zmp_min, m.zmp_max, m.friction_ratio_max
    );
    Ok(())
}
