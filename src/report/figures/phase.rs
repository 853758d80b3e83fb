//! Phase portraits (Fig. 3.3).

use super::*;

// ---------------------------------------------------------------------------------------------
// Phase portrait (Fig. 3.3).

/// Writes an 800 × 600 px SVG phase portrait of leg 1, θ1 \[rad\] (x axis) versus θ̇1 \[rad/s\]
/// (y axis), to `path` (Fig. 3.3 of the thesis).
///
/// The trajectory is cut into stretches of consecutive samples with the same
/// [`Sample::posture`]; each stretch is drawn in the colour of its posture (Okabe–Ito, in
/// order of first appearance, cycling after 8 distinct postures) and continues to the first
/// sample of the next stretch, so the curve stays connected and a velocity jump at an impact
/// appears as a segment in the colour of the pre-impact posture. The legend has one entry per
/// distinct posture (placed as described in the [module docs](super)); contact events (heel
/// strike, heel-off, toe-off of either foot, [`contact_events`]) are black markers with their own
/// legend entries. Samples with a non-finite
/// θ1 or θ̇1 are skipped (the curve is broken there).
///
/// # Errors
/// [`FigureError::NoData`] if no sample has a finite (θ1, θ̇1);
/// [`FigureError::Drawing`] / [`FigureError::Io`] if rendering or writing fails.
pub fn phase_portrait(
    path: &Path,
    made: &Provenance,
    samples: &[Sample],
    title: &str,
) -> Result<(), FigureError> {
    let point = |s: &Sample| (s.q[THETA], s.qdot[THETA]);
    let finite = || {
        samples
            .iter()
            .map(point)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let (Some((x0, x1)), Some((y0, y1))) = (
        finite_extent(finite().map(|p| p.0)),
        finite_extent(finite().map(|p| p.1)),
    ) else {
        return Err(FigureError::NoData(format!(
            "phase portrait {title:?}: no sample with finite θ1 and θ̇1 among {}",
            samples.len()
        )));
    };
    let (xr, yr) = (padded(x0, x1, "θ1")?, padded(y0, y1, "θ̇1")?);

    // Stretches of equal posture: (posture index, sample range including the joining sample).
    let mut postures: Vec<&str> = Vec::new();
    let mut stretches: Vec<(usize, Range<usize>)> = Vec::new();
    let mut start = 0;
    for i in 1..=samples.len() {
        if i == samples.len() || samples[i].posture != samples[start].posture {
            let name = samples[start].posture.as_str();
            let k = match postures.iter().position(|p| *p == name) {
                Some(k) => k,
                None => {
                    postures.push(name);
                    postures.len() - 1
                }
            };
            stretches.push((k, start..(i + 1).min(samples.len())));
            start = i;
        }
    }

    let trajectory = vec![samples.iter().map(point).collect::<Vec<_>>()];
    // Contact events (either foot) at the state where they happen, black.
    let mut events: BTreeMap<ContactEvent, Vec<(f64, f64)>> = BTreeMap::new();
    for (i, _, e) in contact_events(samples) {
        events.entry(e).or_default().push(point(&samples[i]));
    }
    let marks: Vec<Series> = events
        .into_iter()
        .map(|(e, pts)| Series::new(e.label(), pts, e.style()).coloured(6))
        .collect();
    let mut entries: Vec<LegendEntry<'_>> = postures
        .iter()
        .enumerate()
        .map(|(k, p)| LegendEntry {
            label: if p.is_empty() { "(unnamed posture)" } else { p },
            glyph: Glyph::Line(palette(k).stroke_width(2)),
        })
        .collect();
    entries.extend(marks.iter().map(|m| LegendEntry {
        label: &m.name,
        glyph: Glyph::Series(m.style, palette(6)),
    }));

    render_with_legend(path, made, (WIDTH, HEIGHT), &entries, |root, placement| {
        let body = titled(root, title)?;
        let (main, side) = split_for_legend(&body, placement, &entries);
        let mut chart = chart_builder(&main).build_cartesian_2d(xr.clone(), yr.clone())?;
        draw_mesh(&mut chart, "θ1 [rad]", "dθ1/dt [rad/s]")?;
        for (k, range) in &stretches {
            let style = palette(*k).stroke_width(2);
            let runs = finite_runs(samples[range.clone()].iter().map(point));
            chart.draw_series(runs.into_iter().map(|run| PathElement::new(run, style)))?;
        }
        for m in &marks {
            chart.draw_series(series_elements(&m.points, m.style, palette(6)))?;
        }
        finish_legend(&mut chart, side.as_ref(), &entries, &trajectory)
    })
}
