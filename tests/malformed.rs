//! A malformed-input corpus: every shipped problem file in `problems/`, mutated one line at a
//! time into a file that is invalid by construction, must be rejected with a message naming
//! the field; a sample of the corpus and bad arguments of every command, run through the
//! binary, must exit with status 2 naming the field or argument, without a panic, within a
//! time limit, and without writing into the output folder.
//!
//! The mutations (deterministic, so a failure names a reproducible case):
//! * wrong type (a string for a number, array or boolean; a number for a string);
//! * the file truncated right after `key =`;
//! * a byte that is not UTF-8 in place of a value (the message must give the line);
//! * `nan`, `inf`, `-inf` for every number (no field of either schema may be non-finite);
//! * zero and negative values for quantities that physics requires positive (masses,
//!   lengths, stiffnesses, periods, tolerances, counts; the lists below are written from the
//!   meaning of the fields, not from the validator), negative values for those that must be
//!   non-negative;
//! * an unknown key in every table;
//! * huge grids (a sweep step of 1e-12, 100 001 listed values, 10⁶ optimiser grid points).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use stride::problem::{model_name, PlanProblem, Problem, PLAN_MODEL};

/// Fields that must be > 0: masses, lengths, inertias, gravity, the ankle spring and the
/// stiffness ratio, the gait's step length, hip height and period, node and iteration counts,
/// tolerances, friction coefficients and bounds, grid spacing and sizes.
const POSITIVE: &[&str] = &[
    "hip_mass",
    "leg_mass",
    "foot_mass",
    "leg_length",
    "ankle_to_toe",
    "ankle_to_heel",
    "ankle_height",
    "gravity",
    "k_ft",
    "ratio",
    "fall_angle_deg",
    "rtol",
    "atol",
    "newton_tol",
    "max_iterations",
    "max_step_time",
    "length",
    "mass",
    "inertia",
    "step_length",
    "hip_height",
    "period",
    "nodes",
    "friction",
    "impact_friction",
    "cmp_ratio",
    "knee_max",
    "tol_constraint",
    "tol_stationarity",
    "step",
    "min_step_fraction",
    "max_spectral_radius",
    "grid_points",
    "starts",
    "lower",
];

/// Fields that must be ≥ 0: dampers, the hip spring, mass-centre distances, foot extents,
/// regularisation weights, the slope (a passive walker walks downhill), a speed bound and
/// swept values of these (all of them physical magnitudes).
/// Kneed walkers (`model = "kneed"`): masses and inertias may be zero (point masses, a
/// massless shank), the slope may be negative (uphill); a flat foot needs a height and a
/// toe, its heel may sit at the ankle.
const KNEED_POSITIVE: &[&str] = &[
    "gravity",
    "length",
    "ankle_height",
    "ankle_to_toe",
    "time_constant",
    "rtol",
    "atol",
    "newton_tol",
    "max_step_time",
    "max_spectral_radius",
    "grid_points",
];
const KNEED_NON_NEGATIVE: &[&str] = &[
    "hip_mass",
    "ankle_to_heel",
    "ratio",
    "foot_radius",
    "mass",
    "inertia",
    "horizontal",
    "vertical",
    "release_delay",
    "solenoid_time",
    "stiffness",
    "damping",
    "motor_power",
    "motor_delay",
    "min_speed",
    "solenoid_voltage",
    "solenoid_current",
];

const NON_NEGATIVE: &[&str] = &[
    "k_h",
    "b_a",
    "leg_com",
    "foot_com",
    "com",
    "heel",
    "toe",
    "eps_tau",
    "eps_rate",
    "slope",
    "min_froude",
    "from",
    "values",
];

/// One invalid file and the text its rejection must contain.
struct Case {
    /// `file: what was done`, for messages.
    name: String,
    /// The shipped file it came from.
    source: PathBuf,
    /// File contents (not always UTF-8).
    bytes: Vec<u8>,
    /// What the error message must contain (the field, or the line of a bad byte).
    needle: String,
}

/// An assignment `key = value` on a line of a TOML file.
struct Assignment {
    line: usize,
    /// The table it is in (`""` at the top).
    table: String,
    key: String,
    value: String,
}

/// The assignments of a file (comments dropped; every shipped value fits on its line).
fn assignments(text: &str) -> Vec<Assignment> {
    let mut table = String::new();
    text.lines()
        .enumerate()
        .filter_map(|(line, l)| {
            if let Some(header) = l.trim_start().strip_prefix('[') {
                table = header.split(']').next()?.trim_matches('[').to_string();
                return None;
            }
            let (key, rest) = l.split_once('=')?;
            let key = key.trim();
            if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return None;
            }
            let rest = rest.trim();
            let value = if let Some(s) = rest.strip_prefix('"') {
                format!("\"{}\"", &s[..s.find('"')?])
            } else {
                rest.split('#').next()?.trim().to_string()
            };
            Some(Assignment {
                line,
                table: table.clone(),
                key: key.to_string(),
                value,
            })
        })
        .collect()
}

/// `text` with line `line` replaced by `new`.
fn with_line(text: &str, line: usize, new: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[line] = new;
    lines.join("\n") + "\n"
}

/// The value's negation and zero in the same form (the first element of an array).
fn zero_and_negative(value: &str) -> Option<(String, String)> {
    if let Some(inner) = value.strip_prefix('[') {
        let first = inner.split([',', ']']).next()?.trim();
        first.parse::<f64>().ok()?;
        let rest = &inner[inner.find(first)? + first.len()..];
        return Some((format!("[0{rest}"), format!("[-{first}{rest}")));
    }
    let v: f64 = value.parse().ok()?;
    let negative = if v == 0.0 {
        "-1".to_string()
    } else {
        format!("-{value}")
    };
    Some(("0".into(), negative))
}

/// Every mutation of one shipped file.
fn mutations(source: &Path) -> Vec<Case> {
    let text = std::fs::read_to_string(source).unwrap();
    let file = source.file_name().unwrap().to_string_lossy().into_owned();
    let mut out = Vec::new();
    let mut push = |what: String, bytes: Vec<u8>, needle: &str| {
        out.push(Case {
            name: format!("{file}: {what}"),
            source: source.to_path_buf(),
            bytes,
            needle: needle.to_string(),
        })
    };
    for a in assignments(&text) {
        let key = &a.key;
        let set = |v: &str| with_line(&text, a.line, &format!("{key} = {v}")).into_bytes();
        let wrong = if a.value.starts_with('"') {
            "1"
        } else {
            "\"wrong\""
        };
        push(format!("{key} = {wrong}"), set(wrong), key);
        let cut: String = text
            .lines()
            .take(a.line)
            .map(|l| format!("{l}\n"))
            .collect();
        push(
            format!("cut after `{key} =`"),
            format!("{cut}{key} =").into_bytes(),
            key,
        );
        let mut bytes = Vec::new();
        for (i, l) in text.lines().enumerate() {
            if i == a.line {
                bytes.extend_from_slice(format!("{key} = ").as_bytes());
                bytes.push(0xFF);
            } else {
                bytes.extend_from_slice(l.as_bytes());
            }
            bytes.push(b'\n');
        }
        push(
            format!("byte 0xFF for {key}"),
            bytes,
            &format!("line {}", a.line + 1),
        );
        let numeric = a.value.parse::<f64>().is_ok() || a.value.starts_with('[');
        if numeric && !a.value.starts_with("[\"") {
            for v in ["nan", "inf", "-inf"] {
                let value = match a.value.strip_prefix('[') {
                    Some(inner) => format!("[{v}, {inner}"),
                    None => v.to_string(),
                };
                push(format!("{key} = {value}"), set(&value), key);
            }
        }
        // Residuals of a calibration record are signed numbers whatever their names.
        let physical = a.table != "calibration.residuals";
        let kneed = text.contains("model = \"kneed\"");
        let (positive, non_negative) = if kneed {
            (KNEED_POSITIVE, KNEED_NON_NEGATIVE)
        } else {
            (POSITIVE, NON_NEGATIVE)
        };
        if let Some((zero, negative)) = zero_and_negative(&a.value).filter(|_| physical) {
            if positive.contains(&key.as_str()) {
                push(format!("{key} = {zero}"), set(&zero), key);
            }
            if positive.contains(&key.as_str()) || non_negative.contains(&key.as_str()) {
                push(format!("{key} = {negative}"), set(&negative), key);
            }
        }
        let huge = match key.as_str() {
            "step" => Some("1e-12".to_string()),
            "grid_points" => Some("1000000".to_string()),
            "values" => Some(format!("[{}]", vec!["1.0"; 100_001].join(", "))),
            _ => None,
        };
        if let Some(v) = huge {
            push(format!("huge grid: {key}"), set(&v), key);
        }
    }
    // An unknown key at the top and in every table.
    let mut tables = vec![0];
    tables.extend(
        text.lines()
            .enumerate()
            .filter(|(_, l)| l.trim_start().starts_with('['))
            .map(|(i, _)| i + 1),
    );
    for at in tables {
        let mut lines: Vec<&str> = text.lines().collect();
        lines.insert(at, "bogus_key = 1");
        push(
            format!("unknown key at line {}", at + 1),
            (lines.join("\n") + "\n").into_bytes(),
            "bogus_key",
        );
    }
    out
}

/// The whole corpus, from every shipped problem file.
fn corpus() -> Vec<Case> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("problems")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 7, "shipped problem files missing");
    files.iter().flat_map(|f| mutations(f)).collect()
}

fn is_plan(source: &Path) -> bool {
    let text = std::fs::read_to_string(source).unwrap();
    model_name(&text, "x").unwrap() == PLAN_MODEL
}

/// A fresh, empty folder for this test process.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stride-malformed-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_mutated_problem_file_is_rejected_naming_the_field() {
    let cases = corpus();
    assert!(cases.len() >= 500, "only {} mutations", cases.len());
    let dir = scratch("lib");
    let mut failures = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let path = dir.join(format!("case{i}.toml"));
        std::fs::write(&path, &c.bytes).unwrap();
        let plan = is_plan(&c.source);
        let result = std::panic::catch_unwind(|| {
            if plan {
                PlanProblem::load(Some(&path)).map(|_| ())
            } else {
                Problem::load(Some(&path)).map(|_| ())
            }
        });
        match result {
            Err(_) => failures.push(format!("{}: panicked", c.name)),
            Ok(Ok(())) => failures.push(format!("{}: accepted", c.name)),
            Ok(Err(e)) if !e.to_string().contains(&c.needle) => failures.push(format!(
                "{}: message does not name `{}`: {e}",
                c.name, c.needle
            )),
            Ok(Err(_)) => {}
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// Runs the binary with a time limit; returns (exit status, stderr).
fn run_with_limit(args: &[String]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_stride"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run stride");
    // Generous: a rejected input answers at once; only a hang comes near this.
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), err);
        }
        if Instant::now() > deadline {
            child.kill().unwrap();
            child.wait().unwrap();
            return (None, "timed out".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Checks one command line: status 2, `needle` in stderr, no panic, nothing in `out`.
fn check_rejected(name: &str, args: &[String], needle: &str, out: &Path) -> Option<String> {
    let (code, err) = run_with_limit(args);
    let wrote = out.exists() && std::fs::read_dir(out).unwrap().next().is_some();
    if code != Some(2) || !err.contains(needle) || err.contains("panicked") || wrote {
        return Some(format!(
            "{name}: `stride {}` exit {code:?}, wrote into --out: {wrote}, needs `{needle}`: {err}",
            args.join(" ")
        ));
    }
    None
}

#[test]
fn the_binary_rejects_a_corpus_sample_and_bad_arguments_with_status_2() {
    let cases = corpus();
    let dir = scratch("cli");
    let mut failures = Vec::new();
    let flat_commands = ["limit-cycle", "simulate", "sweep", "optimise", "calibrate"];
    let stride_by = cases.len() / 40;
    for (k, c) in cases.iter().step_by(stride_by).enumerate() {
        let path = dir.join(format!("sample{k}.toml"));
        std::fs::write(&path, &c.bytes).unwrap();
        let out = dir.join(format!("out{k}"));
        let command = if is_plan(&c.source) {
            "plan"
        } else {
            flat_commands[k % flat_commands.len()]
        };
        let (p, o) = (path.display().to_string(), out.display().to_string());
        let report = out.join("report.md").display().to_string();
        let args: Vec<String> = match command {
            "limit-cycle" => vec![command.into(), p, "--out".into(), report],
            "calibrate" => vec![command.into(), p, "--report".into(), report],
            "optimise" => vec![
                command.into(),
                p,
                "--out".into(),
                o,
                "--report".into(),
                report,
            ],
            _ => vec![command.into(), p, "--out".into(), o],
        };
        failures.extend(check_rejected(&c.name, &args, &c.needle, &out));
    }
    let reference = "problems/reference_gait.toml";
    let sweep = "problems/stiffness_ratio.toml";
    #[rustfmt::skip]
    let arguments: &[(&[&str], &str)] = &[
        (&["limit-cycle", "--format", "xml"], "--format"),
        (&["limit-cycle", "/nonexistent/problem.toml"], "/nonexistent/problem.toml"),
        (&["limit-cycle", reference, "--colour"], "--colour"),
        (&["simulate", reference, "--steps", "0"], "--steps"),
        (&["simulate", reference, "--steps", "-1"], "'-1'"),
        (&["simulate", reference, "--steps", "many"], "--steps"),
        (&["simulate"], "<PROBLEM>"),
        (&["sweep", sweep, "--threads", "two"], "--threads"),
        (&["sweep", sweep, "--threads", "0"], "--threads"),
        (&["sweep", sweep, "--force"], "--resume"),
        (&["sweep", reference], "[sweep]"),
        (&["sweep", "problems/simplest_walker.toml"], "flat_foot"),
        (&["optimise", "--objective", "fastest"], "--objective"),
        (&["optimise", "problems/five_link_ch2.toml"], "stride plan"),
        (&["plan", "--nodes", "21"], "--nodes"),
        (&["plan", "--warm-start", "/nonexistent/summary.json"], "--warm-start"),
        (&["plan", "--nodes", "0"], "--nodes"),
        (&["plan", "--scheme", "rk4"], "--scheme"),
        (&["plan", "--objective", "work"], "--objective"),
        (&["plan", "--clearance-profile", "1.5"], "--clearance-profile"),
        (&["plan", "--clearance-profile", "nan"], "--clearance-profile"),
        (&["plan", "--max-iterations", "0"], "--max-iterations"),
        (&["plan", reference], "five_link"),
        (&["calibrate", "problems/simplest_walker.toml"], "flat_foot"),
        (&["calibrate"], "<PROBLEM>"),
        (&["calibrate", "problems/kneed_walker.toml", "--write"], "--write"),
        (&["simulate", "problems/kneed_walker.toml"], "flat_foot"),
        (&["sweep", "problems/prototype.toml"], "flat_foot"),
        (&["optimise", "problems/simplest_walker.toml"], "flat_foot"),
        (&["optimise", "problems/kneed_walker.toml"], "[hip]"),
        (&["optimise", "problems/prototype.toml", "--variables", "hip.mass"], "--variables"),
        (&["optimise", reference, "--variables", "actuation.k_h,k_ft"], "--variables"),
        (&["prototype-report", "--colour"], "--colour"),
        (&["walk"], "walk"),
    ];
    for (k, (args, needle)) in arguments.iter().enumerate() {
        let out = dir.join(format!("arg{k}"));
        let mut all: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        // Every command that writes takes --out (limit-cycle a file, the others a folder;
        // calibrate writes only its --report).
        match args[0] {
            "limit-cycle" => all.extend(["--out".into(), out.join("r.txt").display().to_string()]),
            "calibrate" => all.extend(["--report".into(), out.join("r.md").display().to_string()]),
            "walk" => {}
            _ => all.extend(["--out".into(), out.display().to_string()]),
        }
        failures.extend(check_rejected(
            &format!("arguments {args:?}"),
            &all,
            needle,
            &out,
        ));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
