//! Claims in `results/` against the data files beside them: every census table is regenerated
//! from the committed points and must appear verbatim where a report quotes it, and every
//! benchmark target verdict must follow from the numbers in its own row.

use std::path::{Path, PathBuf};
use stride::problem::{FlatFootProblem, Problem};
use stride::studies::census::{census, failure_table, first_posture_table, FailureKind};
use stride::studies::family::Settlement;
use stride::studies::sweep::PointResult;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The committed points of a results folder, the command that wrote them and its problem.
fn study(dir: &str) -> (Vec<PointResult>, String, FlatFootProblem) {
    let v: serde_json::Value =
        serde_json::from_str(&read(&format!("{dir}/points.json"))).expect("points.json parses");
    let points: Vec<PointResult> =
        serde_json::from_value(v["points"].clone()).expect("points deserialize");
    let command = v["generated_by"]
        .as_str()
        .expect("generated_by")
        .to_string();
    // `stride sweep PROBLEM --out DIR`
    let problem = command.split_whitespace().nth(2).expect("problem path");
    let Problem::FlatFoot(p) = Problem::load(Some(&root().join(problem))).expect("problem loads")
    else {
        panic!("{problem}: not a flat-foot problem")
    };
    (points, command, *p)
}

#[test]
fn committed_census_files_match_their_points() {
    for dir in ["results/stiffness_ratio", "results/heel_off_onset"] {
        let (points, command, p) = study(dir);
        assert_eq!(
            read(&format!("{dir}/census.md")),
            census(&p.spec, &points, &command),
            "{dir}/census.md is stale: rerun `{command}`"
        );
    }
}

/// The 10 grid points of the stiffness-ratio study without a cycle, by the kind of their
/// failure as `FailureKind` classifies the committed statuses: all 10 beyond a fold of their
/// family, settled by arclength continuation (the two former "running" ends, r 7.5 at K_ft 0.30
/// and r 10 at 0.23, were a missed toe touchdown: `tests/second_foot_slap.rs`);
/// `results/bench/sweep.md` must quote the generated table that says so.
#[test]
fn sweep_bench_quotes_the_failure_census() {
    let (points, _, _) = study("results/stiffness_ratio");
    let count = |k: FailureKind| {
        points
            .iter()
            .filter(|p| !p.converged && FailureKind::of(&p.status) == k)
            .count()
    };
    // Every failed point is settled by arclength continuation: all ten lie beyond a fold of
    // their family.
    assert_eq!(count(FailureKind::Fold), 10);
    assert_eq!(count(FailureKind::Running), 0);
    assert_eq!(points.iter().filter(|p| !p.converged).count(), 10);
    for p in points.iter().filter(|p| !p.converged) {
        assert!(!p.settled.is_empty(), "{:?} not settled", p.parameters);
        let k = p.parameters[1].1;
        for s in &p.settled {
            match s {
                // The fold lies between the point and the neighbour traced from.
                Settlement::Fold { from, at } => assert!(
                    (at - k) * (at - from) < 0.0,
                    "fold at {at} not between {k} and {from}"
                ),
                Settlement::Ends { from, at, reason } => {
                    assert!((at - k) * (at - from) < 0.0 && reason.contains("running"))
                }
                other => panic!("{:?}: {other:?}", p.parameters),
            }
        }
    }
    let running: Vec<_> = points
        .iter()
        .filter(|p| !p.converged && FailureKind::of(&p.status) == FailureKind::Running)
        .map(|p| (p.parameters[0].1, p.parameters[1].1))
        .collect();
    assert!(running.is_empty(), "{running:?}");
    let bench = read("results/bench/sweep.md");
    let table = failure_table(&points);
    assert!(
        bench.contains(&table),
        "results/bench/sweep.md must quote the failure census:\n{table}"
    );
}

/// `results/stiffness_ratio/heel_off.md` states where each first posture occurs; it must quote
/// the table generated from both studies' points (issue 10: its old text put every point above
/// r·K_ft ≈ 2.3 in `DSP:L1TD:L2HO`, while 21 points between 5.6 and 10.4 start `DSP:L1F:L2HO`).
#[test]
fn heel_off_report_quotes_the_first_posture_census() {
    let (mut points, _, p) = study("results/stiffness_ratio");
    let (extended, _, _) = study("results/heel_off_onset");
    points.extend(extended);
    let table = first_posture_table(&p.spec, &points);
    let text = read("results/stiffness_ratio/heel_off.md");
    assert!(
        text.contains(&table),
        "heel_off.md must quote the first-posture census of both studies:\n{table}"
    );
}

/// Every `≤ target: verdict` cell of a benchmark table says `met` exactly when the row's
/// median (the number with the target's unit in the median cell) is within the target, and
/// `missed` otherwise; no other verdict words ("at the limit", "not met").
#[test]
fn bench_target_verdicts_follow_from_their_numbers() {
    let dir = root().join("results/bench");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("results/bench") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "md") {
            checked += check_targets(&path);
        }
    }
    assert!(checked >= 4, "only {checked} target cells found");
}

/// Checks the target cells of one file; returns how many.
fn check_targets(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).expect("readable");
    let mut n = 0;
    for line in text.lines().filter(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let Some(target) = cells.last().and_then(|c| c.strip_prefix('≤')) else {
            continue;
        };
        let (bound, verdict) = target.split_once(':').expect("`≤ X unit: verdict`");
        let verdict = verdict.trim().trim_matches('*');
        let (value, unit) = number_and_unit(bound).expect("target number");
        let median = cells[cells.len() - 2];
        let measured = measured_in(median, unit)
            .unwrap_or_else(|| panic!("{}: no `{unit}` number in `{median}`", path.display()));
        let expected = if measured <= value { "met" } else { "missed" };
        assert_eq!(
            verdict,
            expected,
            "{}: {median} against ≤ {value} {unit}",
            path.display()
        );
        n += 1;
    }
    n
}

/// `" 2 s"` → (2, "s"); `" 3 × f64"` → (3, "× f64").
fn number_and_unit(s: &str) -> Option<(f64, &str)> {
    let s = s.trim();
    let end = s
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(s.len());
    Some((s[..end].parse().ok()?, s[end..].trim()))
}

/// The first number in `cell` followed by `unit` (`"4.41 ms (5.7 × f64)"`, "× f64" → 5.7).
fn measured_in(cell: &str, unit: &str) -> Option<f64> {
    let mut rest = cell;
    while let Some(i) = rest.find(|c: char| c.is_ascii_digit()) {
        rest = &rest[i..];
        let (v, after) = number_and_unit(rest)?;
        if after.starts_with(unit) {
            return Some(v);
        }
        let skip = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        rest = &rest[skip..];
    }
    None
}

/// The prototype's optimisation reports and the README quote the numbers of the `optimum.json`
/// beside them, and the committed `optimum.toml` holds the optimum's design.
#[test]
fn prototype_optimisation_claims_follow_from_their_json() {
    let readme = read("README.md");
    for dir in [
        "results/prototype/optimise",
        "results/prototype/optimise_spring",
    ] {
        let v: serde_json::Value = serde_json::from_str(&read(&format!("{dir}/optimum.json")))
            .expect("optimum.json parses");
        let r = &v["result"];
        let num = |x: &serde_json::Value| x.as_f64().expect("a number");
        let (a, b) = (num(&r["base"]["objective"]), num(&r["best"]["objective"]));
        let report = read(&format!("{dir}/report.md"));
        let answer = format!("the objective goes from {a:.5} to {b:.5}");
        assert!(report.contains(&answer), "{dir}/report.md lacks `{answer}`");
        let quoted = format!("{a:.3} → {b:.3} ({:+.0} %)", 100.0 * (b - a) / a)
            .replace('-', "−")
            .replace("(+", "(");
        assert!(
            readme.contains(&quoted),
            "README lacks `{quoted}` for {dir}"
        );
        let Problem::Kneed(p) = Problem::load(Some(&root().join(format!("{dir}/optimum.toml"))))
            .expect("optimum.toml loads")
        else {
            panic!("{dir}/optimum.toml is not a kneed problem")
        };
        for (name, x) in r["names"]
            .as_array()
            .unwrap()
            .iter()
            .zip(r["best"]["values"].as_array().unwrap())
        {
            let name = name.as_str().unwrap();
            let got = stride::studies::kneed_optimise::file_value(&p.spec, name);
            assert_eq!(got, num(x), "{dir}/optimum.toml: {name}");
        }
    }
}

/// The README's numbers for the prototype on flat feet follow from
/// `results/prototype/flat_foot/limit_cycle.json` (spectral radius, mean step length, period,
/// speed and total CoT at the README's precision), and the committed JSON records a converged
/// cycle. (This reads the committed file and does not solve; that the JSON is what the shipped
/// problem file gives today is checked by `tests/prototype_report.rs`, which regenerates it.)
#[test]
fn flat_foot_prototype_claims_follow_from_their_json() {
    let readme = read("README.md");
    let v: serde_json::Value =
        serde_json::from_str(&read("results/prototype/flat_foot/limit_cycle.json"))
            .expect("limit_cycle.json parses");
    assert_eq!(v["converged"], true);
    let num = |x: &serde_json::Value| x.as_f64().expect("a number");
    let steps = v["metrics"]["steps"].as_array().expect("steps");
    let mean = |key: &str| steps.iter().map(|s| num(&s[key])).sum::<f64>() / steps.len() as f64;
    let claims = [
        format!("stable stride cycle (ρ {:.2})", num(&v["spectral_radius"])),
        format!("{:.3} m steps in", mean("length_m")),
        format!("{:.2} s, {:.2} m/s", mean("period_s"), mean("speed_m_s")),
        format!("total CoT {:.3}", mean("cot_total")),
        format!("dampers take {:.2} J per step", mean("damping_loss_j")),
    ];
    for c in claims {
        assert!(readme.contains(&c), "README lacks `{c}`");
    }
    let comparison = read("results/prototype/flat_foot/comparison.md");
    let radius = format!("spectral radius {:.4}, stable", num(&v["spectral_radius"]));
    assert!(
        comparison.contains(&radius),
        "comparison.md lacks `{radius}`"
    );
}

#[test]
fn framework_planner_claims_follow_from_their_json() {
    let readme = read("README.md");
    let report = read("results/five_link/gcipm.md");
    let c: serde_json::Value =
        serde_json::from_str(&read("results/five_link/gcipm/comparison.json"))
            .expect("comparison.json parses");
    let num = |x: &serde_json::Value| x.as_f64().expect("a number");
    let rm = &c["reference_metrics"];
    let nm = &c["nlp"][0]["metrics"];
    let p = &c["reference_profiles"];
    let foot = num(&c["foot"]["biped_cover_length"]);
    let readme_claims = [
        format!("Eq. 2.26's ZMP slope {:.3} (0.14)", num(&p["zmp"][0])),
        format!("offset {:.3} (−0.09)", num(&p["zmp"][1])),
        format!("Froude {:.3} (0.08)", num(&rm["froude"])),
        format!(
            "{:.3} per 2 S_L, {:.3} per S_L",
            num(&rm["cot_mech"]),
            num(&rm["cot_mech_hipdist"])
        ),
        format!("needs a {foot:.3} m foot"),
        format!(
            "swing-ankle path to\n{:.2} m below the ground",
            -num(&c["impact_map"]["ankle_path_lowest"][1])
        ),
        format!("{:.0} % more", 100.0 * (foot / 0.25 - 1.0)),
        format!(
            "costs {:.0}× its CoT",
            num(&rm["cot_mech"]) / num(&nm["cot_mech"])
        ),
        format!(
            "needs {} SQP iterations against\n{} from the Sec. 7 guess",
            c["nlp"][1]["iterations"], c["nlp"][0]["iterations"]
        ),
    ];
    for claim in readme_claims {
        assert!(readme.contains(&claim), "README lacks `{claim}`");
    }
    let report_claims = [
        format!(
            "| the Sec. 7 guess | {} | {} |",
            c["nlp"][0]["status"].as_str().unwrap(),
            c["nlp"][0]["iterations"]
        ),
        format!("| foot covering the ZMP with the ankle in place [m] | {foot:.3}"),
        format!(
            "torso rate θ̇₃ = {:.3} rad/s",
            num(&c["impact_map"]["pre_impact_velocity"][4])
        ),
    ];
    for claim in report_claims {
        assert!(report.contains(&claim), "gcipm.md lacks `{claim}`");
    }
    // The case folder's summary is the same gait.
    let s: serde_json::Value =
        serde_json::from_str(&read("results/five_link/gcipm/ref_T1.5/summary.json")).unwrap();
    assert_eq!(s["profiles"], c["reference_profiles"]);
}

/// A sweep folder's README names its figures and data files; every file it names that is not
/// committed must be listed in the folder's `.gitignore`, and the README must say which are
/// left out and how to regenerate them (`results/stiffness_plane` keeps its 12 MB
/// `points.json` and per-metric figures out of the repository).
#[test]
fn sweep_readmes_say_which_named_files_are_not_committed() {
    for dir in [
        "results/stiffness_ratio",
        "results/heel_off_onset",
        "results/stiffness_plane",
    ] {
        let readme = read(&format!("{dir}/README.md"));
        let ignored: Vec<String> = std::fs::read_to_string(root().join(dir).join(".gitignore"))
            .unwrap_or_default()
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(String::from)
            .collect();
        let tracked = std::process::Command::new("git")
            .args(["ls-files", dir])
            .current_dir(root())
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
        let named = [
            "step_length.svg",
            "step_period.svg",
            "froude.svg",
            "w_act.svg",
            "cot.svg",
        ]
        .into_iter()
        .chain(["points.csv", "points.json", "census.md"]);
        for name in named {
            let committed = match &tracked {
                Some(list) => list.lines().any(|l| l == format!("{dir}/{name}")),
                None => root().join(dir).join(name).exists(),
            };
            let left_out = ignored.iter().any(|i| i == name);
            assert!(
                committed || left_out,
                "{dir}/README.md names {name}, which is neither committed nor in .gitignore"
            );
            if left_out {
                let note = readme
                    .lines()
                    .find(|l| l.starts_with("Not in the repository"))
                    .unwrap_or_else(|| panic!("{dir}/README.md does not say what is left out"));
                assert!(
                    note.contains(name),
                    "{dir}/README.md does not name {name} as left out"
                );
            }
        }
    }
}

/// `results/bench/prototype.md` gives one verdict per target, on the latest measurement: the
/// headline row of `return_map_f64` (≤ 2 ms per step) must quote the last per-step time the
/// file reports for that bench and the verdict that time gives.
#[test]
fn prototype_bench_headline_is_the_latest_measurement() {
    let text = read("results/bench/prototype.md");
    // The number before the first " ms per step" of `s`.
    let per_step = |s: &str| -> Option<f64> {
        let i = s.find(" ms per step")?;
        let head = &s[..i];
        let start = head
            .rfind(|c: char| !(c.is_ascii_digit() || c == '.'))
            .map_or(0, |k| k + 1);
        head[start..].parse().ok()
    };
    let row = text
        .lines()
        .find(|l| l.starts_with("| `return_map_f64`"))
        .expect("a headline row for return_map_f64");
    let quoted = per_step(row).expect("a per-step time in the headline row");
    // Every later mention of the bench in the prose (line breaks do not matter).
    let prose = text.replace(row, "").replace('\n', " ");
    let latest = prose
        .match_indices("`return_map_f64`")
        .filter_map(|(k, _)| per_step(&prose[k..(k + 120).min(prose.len())]))
        .last()
        .unwrap_or(quoted);
    assert_eq!(
        quoted, latest,
        "the headline quotes {quoted} ms, the latest is {latest} ms"
    );
    let verdict = if latest <= 2.0 {
        "**met**"
    } else {
        "**missed**"
    };
    assert!(
        row.contains(&format!("≤ 2 ms: {verdict}")),
        "stale verdict: {row}"
    );
}

/// `results/five_link/gcipm.md`: the tally in the heading of the Eq. 2.26 table counts the
/// table's own rows (computed rows only: a row whose verdict is `input` is not a result), and
/// the Froude number, fixed by S_L and T, is an input.
#[test]
fn gcipm_tally_counts_computed_rows_only() {
    let text = read("results/five_link/gcipm.md");
    let start = text
        .find("### Eq. 2.26 and the gait's numbers (")
        .expect("the Eq. 2.26 section");
    let section = &text[start..];
    let heading = section.lines().next().expect("heading");
    let verdicts: Vec<&str> = section
        .lines()
        .skip(1)
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| {
            l.trim_end_matches('|')
                .rsplit('|')
                .next()
                .unwrap_or("")
                .trim()
        })
        .collect();
    let computed = verdicts.iter().filter(|v| **v != "input").count();
    let reproduced = verdicts.iter().filter(|v| **v == "reproduced").count();
    let expected = format!("({reproduced} of {computed} computed values reproduced)");
    assert!(
        heading.contains(&expected),
        "{heading} against the table: {expected}"
    );
    let froude = section
        .lines()
        .find(|l| l.starts_with("| Froude number"))
        .expect("a Froude row");
    assert!(froude.trim_end().ends_with("| input |"), "{froude}");
}

/// The README's interior-point claims are recomputed from `results/bench/ipm_vs_ipopt.json`
/// (medians of CPU time; a solve counts when ours converged with violation ≤ 1e-8 and IPOPT
/// succeeded; objectives agree at 1e-6 relative), as the script's report computes them.
#[test]
fn interior_point_claims_follow_from_their_json() {
    // Line breaks do not matter: the README is compared with its whitespace collapsed.
    let readme = read("README.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let raw: serde_json::Value =
        serde_json::from_str(&read("results/bench/ipm_vs_ipopt.json")).expect("json parses");
    let rows = raw["combinations"].as_array().expect("combinations");
    let median = |v: &serde_json::Value| {
        let mut x: Vec<f64> = v
            .as_array()
            .expect("times")
            .iter()
            .map(|t| t.as_f64().expect("time"))
            .collect();
        x.sort_by(f64::total_cmp);
        let k = x.len();
        if k % 2 == 1 {
            x[k / 2]
        } else {
            0.5 * (x[k / 2 - 1] + x[k / 2])
        }
    };
    let num = |v: &serde_json::Value| v.as_f64().expect("a number");
    let converged: Vec<&serde_json::Value> = rows
        .iter()
        .filter(|r| {
            r["ours"]["converged"].as_bool() == Some(true)
                && num(&r["ours"]["max_constraint_violation"]) <= 1e-8
        })
        .collect();
    let agreeing: Vec<(&serde_json::Value, f64)> = converged
        .iter()
        .filter(|r| {
            let (a, b) = (num(&r["ours"]["objective"]), num(&r["ipopt"]["objective"]));
            r["ipopt"]["success"].as_bool() == Some(true) && (a - b).abs() <= 1e-6 * b.abs()
        })
        .map(|r| {
            let speedup =
                median(&r["ipopt"]["solve_cpu_times_s"]) / median(&r["ours"]["solve_cpu_times_s"]);
            (*r, speedup)
        })
        .collect();
    let geomean = (agreeing.iter().map(|(_, s)| s.ln()).sum::<f64>() / agreeing.len() as f64).exp();
    let (reference, ref_speedup) = agreeing
        .iter()
        .find(|(r, _)| r["case"] == "ref_T1.5" && r["scheme"] == "trap" && r["nodes"] == 40)
        .expect("ref trap N = 40 agrees");
    let claims = [
        format!("converges on all {} combinations", rows.len()),
        format!("{} of them at IPOPT's objective", agreeing.len()),
        format!("{ref_speedup:.2}× faster on `ref_T1.5` trap N = 40"),
        format!(
            "({:.2} s against {:.2} s)",
            median(&reference["ours"]["solve_cpu_times_s"]),
            median(&reference["ipopt"]["solve_cpu_times_s"])
        ),
        format!(
            "{geomean:.1}× in geometric mean over the {}",
            agreeing.len()
        ),
    ];
    assert_eq!(converged.len(), rows.len(), "README says all converge");
    for claim in claims {
        assert!(readme.contains(&claim), "README lacks `{claim}`");
    }
}
