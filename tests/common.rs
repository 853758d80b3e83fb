//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh, empty temporary folder `stride-{suite}-{pid}-{name}`.
pub fn temp_dir(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stride-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `problems/stiffness_ratio.toml` cut to K_ft from `from` to `to` (step 0.01) and the stiffness
/// ratios `ratios` (a TOML list), written to `d/small.toml`.
pub fn small_stiffness_ratio(d: &Path, from: &str, to: &str, ratios: &str) -> PathBuf {
    let text = std::fs::read_to_string("problems/stiffness_ratio.toml")
        .unwrap()
        .replace(
            "from = 0.10\nto = 0.30\nstep = 0.01",
            &format!("from = {from}\nto = {to}\nstep = 0.01"),
        )
        .replace(
            "values = [1.0, 2.5, 5.0, 7.5, 10.0]",
            &format!("values = {ratios}"),
        );
    let path = d.join("small.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs the `stride` binary; returns (exit status, stdout, stderr).
pub fn stride(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_stride"))
        .args(args)
        .output()
        .expect("run stride");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts that the dual-number Jacobian of `map` at `u0` equals central differences with step
/// `h`, entry by entry to `tol · (1 + |cd|)`.
pub fn assert_jacobian_matches_central_differences<M, const D: usize>(
    map: &M,
    u0: [f64; D],
    h: f64,
    tol: f64,
) where
    M: stride::hybrid::ReturnMap<D>,
    M::Failure: std::fmt::Debug,
{
    let u = nalgebra::DVector::from_column_slice(&u0);
    let (_, jac) = stride::hybrid::value_and_jacobian::<_, D>(map, &u).expect("map");
    for c in 0..D {
        let (mut a, mut b) = (u0, u0);
        a[c] += h;
        b[c] -= h;
        let fa = map.apply(a).expect("map");
        let fb = map.apply(b).expect("map");
        for r in 0..D {
            let cd = (fa[r] - fb[r]) / (2.0 * h);
            assert!(
                (jac[(r, c)] - cd).abs() < tol * (1.0 + cd.abs()),
                "∂f{r}/∂u{c}: dual {} vs central difference {cd}",
                jac[(r, c)]
            );
        }
    }
}

/// A shipped kneed-walker problem, `problems/{name}.toml`.
pub fn kneed_problem(name: &str) -> stride::problem::KneedProblem {
    let path = format!("{}/problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    match stride::problem::Problem::load(Some(std::path::Path::new(&path)))
        .expect("shipped problem loads")
    {
        stride::problem::Problem::Kneed(p) => *p,
        _ => panic!("{name} is not a kneed-walker problem"),
    }
}

/// Integrator settings tight enough for derivative and energy checks.
pub fn tight() -> stride_solvers::ode::Settings {
    stride_solvers::ode::Settings {
        rtol: 1e-12,
        atol: 1e-13,
        ..stride_solvers::ode::Settings::default()
    }
}
