//! Vertical ground forces over the body weight (Fig. 3.7).

use super::*;

// ---------------------------------------------------------------------------------------------
// Vertical ground force (Fig. 3.7).

/// Time intervals \[s\] of consecutive samples whose posture starts with `"DSP"`; each interval
/// runs from the first such sample to the sample after the last one (the switching event).
pub(super) fn dsp_intervals(samples: &[Sample]) -> Vec<(f64, f64)> {
    let mut intervals = Vec::new();
    let mut open: Option<(f64, f64)> = None;
    for s in samples {
        let is_dsp = s.posture.starts_with("DSP");
        let t = s.t;
        if let Some((a, b)) = open.as_mut() {
            if t.is_finite() {
                *a = a.min(t);
                *b = b.max(t);
            }
            if !is_dsp {
                intervals.extend(open.take());
            }
        } else if is_dsp && t.is_finite() {
            open = Some((t, t));
        }
    }
    intervals.extend(open);
    intervals
}

/// Writes an 800 × 600 px SVG plot of the normal ground forces divided by `weight` versus
/// time \[s\] to `path` (Fig. 3.7 of the thesis).
///
/// Toe 1 and toe 2 are thick solid lines, heel 1 and heel 2 thin dashed lines in the lighter
/// colour of the same leg (leg 1 blue / sky blue, leg 2 vermillion / orange). Time intervals
/// whose posture starts with `"DSP"` are shaded light grey (legend entry "double support").
/// The y axis is "vertical ground force / weight" (dimensionless) and always includes 0.
///
/// `weight` \[N\] is normally the total weight `m g` of the walker.
///
/// # Errors
/// [`FigureError::InvalidArgument`] if `weight` is not finite and positive;
/// [`FigureError::NoData`] if there is no finite (t, force) point;
/// [`FigureError::Drawing`] / [`FigureError::Io`] if rendering or writing fails.
pub fn vertical_force(
    path: &Path,
    made: &Provenance,
    samples: &[Sample],
    weight: f64,
    title: &str,
) -> Result<(), FigureError> {
    if !(weight.is_finite() && weight > 0.0) {
        return Err(FigureError::InvalidArgument(format!(
            "weight must be finite and positive, got {weight} N"
        )));
    }
    // (index into `normal`, label, colour, thick?) in drawing order: the thin dashed heel
    // lines over the thick toe lines, so both stay visible where they coincide.
    let lines = [
        (1usize, "toe 1", LEG1, true),
        (3, "toe 2", LEG2, true),
        (0, "heel 1", LEG1_LIGHT, false),
        (2, "heel 2", LEG2_LIGHT, false),
    ];
    let curve = |k: usize| samples.iter().map(move |s| (s.t, s.normal[k] / weight));
    let finite = || {
        lines
            .iter()
            .flat_map(move |&(k, ..)| curve(k))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let (Some((x0, x1)), Some((y0, y1))) = (
        finite_extent(finite().map(|p| p.0)),
        finite_extent(finite().map(|p| p.1).chain([0.0])),
    ) else {
        return Err(FigureError::NoData(format!(
            "vertical force {title:?}: no finite force sample among {}",
            samples.len()
        )));
    };
    let (xr, yr) = (padded(x0, x1, "time")?, padded(y0, y1, "force")?);
    let (ylo, yhi) = (yr.start, yr.end);
    let (xlo, xhi) = (xr.start, xr.end);
    let shaded: Vec<(f64, f64)> = dsp_intervals(samples)
        .into_iter()
        .map(|(a, b)| (a.max(xlo), b.min(xhi)))
        .collect();

    let mut entries: Vec<LegendEntry<'_>> = lines
        .iter()
        .map(|&(_, label, colour, thick)| LegendEntry {
            label,
            glyph: if thick {
                Glyph::Line(colour.stroke_width(3))
            } else {
                Glyph::Dashed(colour.stroke_width(2))
            },
        })
        .collect();
    if !shaded.is_empty() {
        entries.push(LegendEntry {
            label: "double support",
            glyph: Glyph::Patch(DSP_SHADE),
        });
    }
    let obstacles: Vec<Vec<(f64, f64)>> = lines.iter().map(|l| curve(l.0).collect()).collect();

    render_with_legend(path, made, (WIDTH, HEIGHT), &entries, |root, placement| {
        let body = titled(root, title)?;
        let (main, side) = split_for_legend(&body, placement, &entries);
        let mut chart = chart_builder(&main).build_cartesian_2d(xr.clone(), yr.clone())?;
        // Shading first, so the grid and curves are drawn over it.
        let fill = DSP_SHADE.filled();
        chart.draw_series(
            shaded
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, yhi), (b, ylo)], fill)),
        )?;
        draw_mesh(
            &mut chart,
            "time t [s]",
            "vertical ground force / weight [–]",
        )?;
        for (k, _, colour, thick) in lines {
            let runs = finite_runs(curve(k));
            if thick {
                let style = colour.stroke_width(3);
                chart.draw_series(runs.into_iter().map(|r| PathElement::new(r, style)))?;
            } else {
                let style = colour.stroke_width(2);
                chart.draw_series(
                    runs.into_iter()
                        .map(|r| DashedPathElement::new(r, 6, 4, style)),
                )?;
            }
        }
        finish_legend(&mut chart, side.as_ref(), &entries, &obstacles)
    })
}
