//! The problem files shipped in the repository's `problems/` folder, embedded in the extension
//! so that an installed package has them without the repository.

use pyo3::prelude::*;

/// `(name, text)` of every shipped problem file; the name is the file name without `.toml`.
/// `python/tests/test_problems.py` checks that this list is the `problems/` folder.
const SHIPPED: [(&str, &str); 12] = [
    (
        "cot_min_froude",
        include_str!("../../problems/cot_min_froude.toml"),
    ),
    (
        "five_link_ch2",
        include_str!("../../problems/five_link_ch2.toml"),
    ),
    (
        "five_link_fast",
        include_str!("../../problems/five_link_fast.toml"),
    ),
    (
        "heel_off_onset",
        include_str!("../../problems/heel_off_onset.toml"),
    ),
    (
        "kneed_walker",
        include_str!("../../problems/kneed_walker.toml"),
    ),
    ("prototype", include_str!("../../problems/prototype.toml")),
    (
        "prototype_flat_foot",
        include_str!("../../problems/prototype_flat_foot.toml"),
    ),
    (
        "reference_gait",
        include_str!("../../problems/reference_gait.toml"),
    ),
    (
        "round_foot_walker",
        include_str!("../../problems/round_foot_walker.toml"),
    ),
    (
        "simplest_walker",
        include_str!("../../problems/simplest_walker.toml"),
    ),
    (
        "stiffness_plane",
        include_str!("../../problems/stiffness_plane.toml"),
    ),
    (
        "stiffness_ratio",
        include_str!("../../problems/stiffness_ratio.toml"),
    ),
];

/// The text of a shipped problem, if `name` is one.
pub fn text(name: &str) -> Option<&'static str> {
    SHIPPED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The names of the shipped problems, sorted.
pub fn names() -> Vec<&'static str> {
    SHIPPED.iter().map(|(n, _)| *n).collect()
}

/// `[(name, text), …]` of the shipped problem files, sorted by name.
#[pyfunction]
pub fn shipped_problems() -> Vec<(&'static str, &'static str)> {
    SHIPPED.to_vec()
}
