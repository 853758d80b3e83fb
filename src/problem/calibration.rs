//! Recording a calibration in the flat-foot problem file it was fitted to: the fitted `K_h`
//! and `B_a` in `[actuation]` and the `[calibration]` record, the rest of the file (comments,
//! layout, order) kept as it was.

use crate::studies::calibrate::Calibration;

/// The problem file `text` with the fitted values and the record of `cal` written into it;
/// the values rounded to seven significant digits.
pub fn recorded(text: &str, cal: &Calibration) -> Result<String, toml_edit::TomlError> {
    let mut doc: toml_edit::DocumentMut = text.parse()?;
    doc["actuation"]["k_h"] = toml_edit::value(round(cal.k_h));
    doc["actuation"]["b_a"] = toml_edit::value(round(cal.b_a));
    let r = &cal.record;
    let mut t = toml_edit::Table::new();
    t["method"] = toml_edit::value(r.method.clone());
    t["command"] = toml_edit::value(r.command.clone());
    let mut fitted = toml_edit::Array::new();
    for f in &r.fitted {
        fitted.push(f.as_str());
    }
    t["fitted"] = toml_edit::value(fitted);
    t["cost"] = toml_edit::value(r.cost);
    t["iterations"] = toml_edit::value(r.iterations as i64);
    let mut res = toml_edit::Table::new();
    for (k, v) in &r.residuals {
        res[k.as_str()] = toml_edit::value(*v);
    }
    t["residuals"] = toml_edit::Item::Table(res);
    doc["calibration"] = toml_edit::Item::Table(t);
    Ok(doc.to_string())
}

/// `x` to seven significant digits (as `{:.6e}` prints it).
fn round(x: f64) -> f64 {
    let s = format!("{x:.6e}");
    s.parse().unwrap_or(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::{GaitMetrics, PlainMetrics};
    use crate::studies::calibrate::CalibrationRecord;
    use std::collections::BTreeMap;

    fn calibration() -> Calibration {
        let plain = PlainMetrics {
            step_length_m: 0.41,
            step_length: 0.41,
            step_period_s: 0.62,
            step_period: 1.95,
            speed: 0.66,
            froude: 0.21,
            cot: 0.02,
        };
        Calibration {
            k_h: 15.913_142_7,
            b_a: 0.004_083_589_42,
            fixed_point: [0.2, -0.2, -0.7],
            metrics: GaitMetrics {
                step_length: 0.82,
                step_period: 1.95,
                froude: 0.42,
                w_act: 0.38,
                cot: 0.03,
                plain,
            },
            comparison: Vec::new(),
            record: CalibrationRecord {
                method: "LM".into(),
                command: "stride calibrate p.toml --write".into(),
                fitted: vec!["actuation.k_h".into(), "actuation.b_a".into()],
                cost: 0.25,
                residuals: BTreeMap::from([("theta1".to_string(), -0.5)]),
                iterations: 7,
            },
            start: [16.0, 0.004],
        }
    }

    #[test]
    fn the_record_replaces_the_fitted_values_and_keeps_the_comments() {
        let text = "model = \"flat_foot\"\n\n[actuation]   # springs\nk_ft = 0.2  # K_ft\nk_h = 1.0\nb_a = 1.0\n";
        let out = recorded(text, &calibration()).unwrap();
        assert!(
            out.starts_with(
                "model = \"flat_foot\"\n\n[actuation]   # springs\nk_ft = 0.2  # K_ft\n"
            ),
            "{out}"
        );
        assert!(out.contains("k_h = 15.91314\n"), "{out}");
        assert!(out.contains("b_a = 0.004083589\n"), "{out}");
        assert!(out.contains("[calibration]\nmethod = \"LM\"\ncommand = \"stride calibrate p.toml --write\"\nfitted = [\"actuation.k_h\", \"actuation.b_a\"]\ncost = 0.25\niterations = 7\n"), "{out}");
        assert!(
            out.contains("[calibration.residuals]\ntheta1 = -0.5\n"),
            "{out}"
        );
    }

    #[test]
    fn a_file_that_is_not_toml_is_refused() {
        assert!(recorded("[actuation\n", &calibration()).is_err());
    }
}
