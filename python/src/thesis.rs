//! The thesis's published values that the examples overlay on our results.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use stride::studies::thesis_tables::{tables, RATIOS, STIFFNESSES};

/// Tables 3.3 and 3.4 of the thesis (the stiffness-ratio study, Section 3.5.2): for each
/// quantity (`step_length`, `step_period`, `froude`, `w_act`, `cot`, thesis conventions) its
/// symbol and `values[r][k]` at the ratios `ratios` and stiffnesses `stiffnesses` (N·m/rad),
/// the last column being the table's average over them.
#[pyfunction]
pub fn thesis_tables_3_3_3_4(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("ratios", RATIOS.to_vec())?;
    out.set_item("stiffnesses", STIFFNESSES.to_vec())?;
    let quantities = PyDict::new(py);
    for row in tables() {
        let entry = PyDict::new(py);
        entry.set_item("symbol", row.symbol)?;
        entry.set_item(
            "values",
            row.values.iter().map(|r| r.to_vec()).collect::<Vec<_>>(),
        )?;
        quantities.set_item(row.name, entry)?;
    }
    out.set_item("quantities", quantities)?;
    Ok(out)
}
