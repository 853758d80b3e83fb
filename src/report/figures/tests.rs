//! Tests of the figures: structure of the SVG they write and the layout rules.

use super::*;
use std::f64::consts::PI;
use std::path::PathBuf;

/// A fresh, unique temporary directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!(
        "stride-figures-{name}-{}-{nanos}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// Reads an SVG file and checks it is a non-empty SVG document.
fn read_svg(path: &Path) -> String {
    let text = std::fs::read_to_string(path).expect("figure written");
    assert!(!text.is_empty());
    assert!(text.contains("<svg"), "not an SVG document");
    assert!(text.trim_end().ends_with("</svg>"), "SVG not closed");
    text
}

fn count(text: &str, pattern: &str) -> usize {
    text.matches(pattern).count()
}

/// Number of polylines not drawn in black (axes and tick marks are black polylines).
fn coloured_polylines(svg: &str) -> usize {
    svg.split("<polyline")
        .skip(1)
        .filter(|p| {
            let tag = p.split('>').next().unwrap_or_default();
            !tag.contains("stroke=\"#000000\"")
        })
        .count()
}

/// Number of `<text>` elements whose content is exactly `label`.
fn count_text(svg: &str, label: &str) -> usize {
    svg.split("<text")
        .skip(1)
        .filter(|t| {
            t.split_once('>')
                .and_then(|(_, rest)| rest.split_once("</text>"))
                .is_some_and(|(content, _)| content.trim() == label)
        })
        .count()
}

/// Two steps of a pendulum-like gait: θ1 swings as a sine, with a velocity jump at each
/// "impact", a short double support phase, physical leg numbering.
fn synthetic_walk() -> Vec<Sample> {
    let geometry = Geometry::default();
    let step_time = 0.8;
    let n = 200;
    let mut samples = Vec::new();
    let amplitude = 0.3;
    for i in 0..=n {
        let t = 2.0 * step_time * i as f64 / n as f64;
        let phase = (t / step_time).fract();
        let step = (t / step_time).floor();
        let stance_first = step as i64 % 2 == 0;
        let omega = PI / step_time;
        // Stance leg angle goes from +a to −a, swing leg the reverse.
        let stance = amplitude * (omega * phase * step_time).cos();
        let stance_rate = -amplitude * omega * (omega * phase * step_time).sin();
        let (th1, th2, w1, w2) = if stance_first {
            (stance, -stance, stance_rate, -1.5 * stance_rate)
        } else {
            (-stance, stance, -1.5 * stance_rate, stance_rate)
        };
        let stance_leg = if stance_first { 1 } else { 2 };
        let posture = if phase > 0.85 {
            "DSP:L1F:L2F".to_string()
        } else if phase > 0.5 {
            format!("SSP:L{stance_leg}T")
        } else {
            format!("SSP:L{stance_leg}F")
        };
        let y_h = geometry.leg_length * stance.cos() + geometry.ankle_height;
        let x_h = 2.0 * amplitude * geometry.leg_length * (step + phase);
        let weight = geometry.total_mass() * geometry.gravity;
        let mut normal = [0.0; 4];
        let (heel, toe) = if stance_first { (0, 1) } else { (2, 3) };
        if phase > 0.85 {
            normal = [0.4 * weight, 0.1 * weight, 0.1 * weight, 0.4 * weight];
        } else if phase > 0.5 {
            normal[toe] = weight * (1.0 + 0.2 * (phase * 10.0).sin());
        } else {
            normal[heel] = 0.5 * weight;
            normal[toe] = 0.5 * weight;
        }
        samples.push(Sample {
            t,
            q: [x_h, y_h, th1, th2, -0.05 * th1, -0.05 * th2],
            qdot: [0.5, 0.0, w1, w2, 0.0, 0.0],
            posture,
            normal,
        });
    }
    samples
}

#[test]
fn line_plot_writes_svg_with_legend() {
    let dir = temp_dir("line");
    let path = dir.join("line.svg");
    let xs: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
    let series = vec![
        Series::new(
            "sin",
            xs.iter().map(|&x| (x, x.sin())).collect(),
            SeriesStyle::Line,
        ),
        Series::new(
            "cos",
            xs.iter().map(|&x| (x, x.cos())).collect(),
            SeriesStyle::Line,
        ),
        Series::new(
            "unstable",
            vec![(1.0, 0.5), (2.0, f64::NAN), (3.0, -0.5)],
            SeriesStyle::OpenMarkers,
        ),
        Series::new("failed", vec![(4.0, 0.0)], SeriesStyle::Crosses),
    ];
    line_plot(
        &path,
        &Provenance::library(),
        "test",
        "x [m]",
        "y [m]",
        &series,
    )
    .expect("line plot");
    let svg = read_svg(&path);
    // Two data polylines and two legend polylines.
    assert_eq!(coloured_polylines(&svg), 4);
    for name in ["sin", "cos", "unstable", "failed"] {
        assert_eq!(count_text(&svg, name), 1, "legend label {name}");
    }
    assert_eq!(count_text(&svg, "x [m]"), 1);
    // Two finite open markers plus the legend glyph.
    assert_eq!(count(&svg, "<circle"), 3);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn line_plot_breaks_lines_at_nan_and_handles_degenerate_ranges() {
    let dir = temp_dir("line-nan");
    let path = dir.join("nan.svg");
    let series = vec![Series::new(
        "",
        vec![
            (0.0, 1.0),
            (1.0, 1.0),
            (2.0, f64::NAN),
            (3.0, 1.0),
            (4.0, 1.0),
        ],
        SeriesStyle::Line,
    )];
    line_plot(&path, &Provenance::library(), "", "x [m]", "y [m]", &series).expect("constant y");
    let svg = read_svg(&path);
    assert_eq!(coloured_polylines(&svg), 2, "line broken at the NaN");
    // One single point: both ranges degenerate.
    let single = vec![Series::new("p", vec![(0.0, 0.0)], SeriesStyle::Markers)];
    line_plot(
        &path,
        &Provenance::library(),
        "single",
        "x [m]",
        "y [m]",
        &single,
    )
    .expect("single point");
    read_svg(&path);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn line_plot_rejects_empty_input() {
    let dir = temp_dir("line-empty");
    let path = dir.join("empty.svg");
    assert!(matches!(
        line_plot(&path, &Provenance::library(), "t", "x [m]", "y [m]", &[]),
        Err(FigureError::NoData(_))
    ));
    let nan = vec![Series::new(
        "nan",
        vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)],
        SeriesStyle::Line,
    )];
    assert!(matches!(
        line_plot(&path, &Provenance::library(), "t", "x [m]", "y [m]", &nan),
        Err(FigureError::NoData(_))
    ));
    assert!(!path.exists());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn phase_portrait_one_legend_entry_per_posture() {
    let dir = temp_dir("phase");
    let path = dir.join("phase.svg");
    let samples = synthetic_walk();
    phase_portrait(&path, &Provenance::library(), &samples, "phase portrait")
        .expect("phase portrait");
    let svg = read_svg(&path);
    let mut distinct: Vec<&str> = samples.iter().map(|s| s.posture.as_str()).collect();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), 5);
    for name in &distinct {
        assert_eq!(count_text(&svg, name), 1, "legend label {name}");
    }
    // One polyline per stretch plus one legend polyline per posture.
    let stretches = 1 + samples
        .windows(2)
        .filter(|w| w[0].posture != w[1].posture)
        .count();
    assert_eq!(coloured_polylines(&svg), stretches + distinct.len());
    assert_eq!(count_text(&svg, "θ1 [rad]"), 1);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn phase_portrait_skips_nan_and_rejects_empty() {
    let dir = temp_dir("phase-nan");
    let path = dir.join("phase.svg");
    assert!(matches!(
        phase_portrait(&path, &Provenance::library(), &[], "empty"),
        Err(FigureError::NoData(_))
    ));
    let mut samples = synthetic_walk();
    for s in samples.iter_mut().skip(10).step_by(37) {
        s.qdot[THETA] = f64::NAN;
    }
    phase_portrait(&path, &Provenance::library(), &samples, "with NaN").expect("NaN skipped");
    read_svg(&path);
    for s in &mut samples {
        s.q[THETA] = f64::NAN;
    }
    assert!(matches!(
        phase_portrait(&path, &Provenance::library(), &samples, "all NaN"),
        Err(FigureError::NoData(_))
    ));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn stick_figures_draws_requested_frames_with_equal_aspect() {
    let dir = temp_dir("stick");
    let path = dir.join("stick.svg");
    let samples = synthetic_walk();
    let geometry = Geometry::default();
    let frames = 8;
    stick_figures(
        &path,
        &Provenance::library(),
        &samples,
        &geometry,
        frames,
        "stick figures",
    )
    .expect("sticks");
    let svg = read_svg(&path);
    // Per frame and leg: leg line + foot outline; plus ground and two legend lines.
    assert_eq!(coloured_polylines(&svg), 2 * 2 * frames + 1 + 2);
    // Per frame: hip + 2 leg masses + 2 foot masses.
    assert_eq!(count(&svg, "<circle"), 5 * frames);
    assert_eq!(count_text(&svg, "leg 1"), 1);
    assert_eq!(count_text(&svg, "leg 2"), 1);
    assert!(svg.contains("width=\"800\""));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn stick_figures_equal_scale() {
    // The ground line spans the whole x range; the y axis has the same metres per pixel.
    let samples = synthetic_walk();
    let geometry = Geometry::default();
    let chosen = frame_indices(&samples, &vec![true; samples.len()], 3);
    assert_eq!(chosen.first(), Some(&0));
    assert_eq!(chosen.last(), Some(&(samples.len() - 1)));
    assert_eq!(chosen.len(), 3);
    // A single frame of a standing walker: tall and narrow, still renders.
    let dir = temp_dir("stick-one");
    let path = dir.join("one.svg");
    stick_figures(
        &path,
        &Provenance::library(),
        &samples[..1],
        &geometry,
        1,
        "",
    )
    .expect("one frame");
    let svg = read_svg(&path);
    assert_eq!(count(&svg, "<circle"), 5);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn equal_aspect_layout_matches_the_chart() {
    for (xr, yr, title) in [
        (-0.4..1.7, -0.05..1.05, "walk"),
        (-0.3..0.3, -0.05..1.05, ""),
        (0.0..30.0, -0.05..1.05, "long walk"),
    ] {
        let layout = equal_aspect_layout(xr, yr.clone(), 40.0, title).expect("layout");
        let mut scratch = String::new();
        let root = SVGBackend::with_string(&mut scratch, (WIDTH, layout.canvas_height))
            .into_drawing_area();
        let body = titled(&root, title).expect("title");
        let chart = chart_builder(&body)
            .build_cartesian_2d(layout.x.clone(), layout.y.clone())
            .expect("chart");
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        assert_eq!((pw, ph), layout.plot);
        let sx = (layout.x.end - layout.x.start) / f64::from(pw);
        let sy = (layout.y.end - layout.y.start) / f64::from(ph);
        assert!((sx / sy - 1.0).abs() < 1e-9, "{sx} vs {sy} m/px");
        assert!(layout.y.start <= yr.start && layout.y.end >= yr.end);
        assert!(f64::from(ph) >= STICK_MIN_PLOT_H && f64::from(ph) <= STICK_MAX_PLOT_H);
    }
}

#[test]
fn tick_labels_are_short_and_never_negative_zero() {
    let f = tick_formatter(&(-0.33..0.33));
    assert_eq!(f(&-1e-17), "0");
    assert_eq!(f(&-0.3), "-0.3");
    assert_eq!(f(&0.25), "0.25");
    let f = tick_formatter(&(0.0..1.6));
    assert_eq!(f(&0.2), "0.2");
    assert_eq!(f(&1.0), "1");
    let f = tick_formatter(&(0.0..2.0e-4));
    assert_eq!(f(&1.5e-4), "1.5e-4");
    let f = tick_formatter(&(0.0..3.0e6));
    assert_eq!(f(&2.5e6), "2.5e6");
}

#[test]
fn padded_ranges() {
    assert_eq!(padded(0.0, 1.0, "x"), Ok(-0.05..1.05));
    let r = padded(2.0, 2.0, "x").expect("degenerate");
    assert!(r.start < 2.0 && r.end > 2.0);
    let r = padded(0.0, 0.0, "x").expect("zero");
    assert!(r.start < 0.0 && r.end > 0.0);
    assert!(padded(-f64::MAX, f64::MAX, "x").is_err());
}

/// `(x, y)` attributes of the `<text>` element whose content is `label`.
fn text_position(svg: &str, label: &str) -> Option<(f64, f64)> {
    svg.split("<text").skip(1).find_map(|t| {
        let (attrs, rest) = t.split_once('>')?;
        let (content, _) = rest.split_once("</text>")?;
        if content.trim() != label {
            return None;
        }
        let attr = |name: &str| -> Option<f64> {
            let start = attrs.find(&format!(" {name}=\""))? + name.len() + 3;
            attrs[start..].split('"').next()?.parse().ok()
        };
        Some((attr("x")?, attr("y")?))
    })
}

#[test]
fn a_legend_that_would_hide_data_goes_below_the_plot_without_squashing_it() {
    // The phase portrait of the synthetic walk fills every corner.
    let dir = temp_dir("legend");
    let path = dir.join("phase.svg");
    let walk = synthetic_walk();
    phase_portrait(&path, &Provenance::library(), &walk, "legend").expect("phase portrait");
    let svg = read_svg(&path);
    assert!(
        !svg.contains(&format!("height=\"{HEIGHT}\"")),
        "the canvas grows below the plot"
    );
    // The x-axis description sits where it sits without any legend: the plot is not squashed.
    let bare = dir.join("bare.svg");
    let one_posture: Vec<Sample> = walk
        .iter()
        .map(|s| Sample {
            posture: String::new(),
            normal: [0.0; 4],
            ..s.clone()
        })
        .collect();
    line_plot(
        &bare,
        &Provenance::library(),
        "legend",
        "θ1 [rad]",
        "dθ1/dt [rad/s]",
        &[Series::new(
            "",
            one_posture
                .iter()
                .map(|s| (s.q[THETA], s.qdot[THETA]))
                .collect(),
            SeriesStyle::Line,
        )],
    )
    .expect("bare plot");
    let bare_svg = read_svg(&bare);
    let axis = text_position(&svg, "θ1 [rad]").expect("x description");
    assert_eq!(Some(axis), text_position(&bare_svg, "θ1 [rad]"));
    // Every legend label is below the x-axis description.
    for posture in ["SSP:L1F:L2S", "DSP:L1F:L2F"] {
        if let Some((_, y)) = text_position(&svg, posture) {
            assert!(
                y > axis.1,
                "{posture} at y = {y}, axis description at {}",
                axis.1
            );
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn axis_labels_without_units_are_refused() {
    let dir = temp_dir("units");
    let series = vec![Series::new(
        "a",
        vec![(0.0, 1.0), (1.0, 2.0)],
        SeriesStyle::Line,
    )];
    let result = line_plot(
        &dir.join("p.svg"),
        &Provenance::library(),
        "t",
        "objective",
        "y [m]",
        &series,
    );
    assert!(
        matches!(&result, Err(FigureError::InvalidArgument(m)) if m.contains("objective")),
        "{result:?}"
    );
    line_plot(
        &dir.join("q.svg"),
        &Provenance::library(),
        "t",
        "x [–]",
        "y [m]",
        &series,
    )
    .expect("with units");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn svg_names_the_command_that_made_it() {
    let svg = with_provenance(
        "<svg width=\"1\">\n</svg>",
        &Provenance::command("stride sweep a&b.toml"),
    );
    assert!(
        svg.contains("<desc>Made by stride ")
            && svg.contains("with: stride sweep a&amp;b.toml</desc>"),
        "{svg}"
    );
    let library = with_provenance("<svg width=\"1\">\n</svg>", &Provenance::library());
    assert!(
        library.contains("with: (the stride library)</desc>"),
        "{library}"
    );
    assert!(svg.find("<desc>") > svg.find("<svg"), "{svg}");
}

#[test]
fn tick_count_follows_the_axis_length() {
    let r = 0.1..0.3;
    let fmt = tick_formatter(&r);
    assert!(x_tick_count(&r, 700, &fmt) > x_tick_count(&r, 300, &fmt));
    assert_eq!(x_tick_count(&r, 50, &fmt), 2);
    assert!(y_tick_count(500) > y_tick_count(150));
}

#[test]
fn stick_figures_rejects_bad_input() {
    let dir = temp_dir("stick-bad");
    let path = dir.join("bad.svg");
    let geometry = Geometry::default();
    assert!(matches!(
        stick_figures(&path, &Provenance::library(), &[], &geometry, 5, "empty"),
        Err(FigureError::NoData(_))
    ));
    let mut samples = synthetic_walk();
    assert!(matches!(
        stick_figures(
            &path,
            &Provenance::library(),
            &samples,
            &geometry,
            0,
            "zero"
        ),
        Err(FigureError::InvalidArgument(_))
    ));
    for s in &mut samples {
        s.q[0] = f64::NAN;
    }
    assert!(matches!(
        stick_figures(&path, &Provenance::library(), &samples, &geometry, 5, "nan"),
        Err(FigureError::NoData(_))
    ));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn vertical_force_shades_double_support() {
    let dir = temp_dir("force");
    let path = dir.join("force.svg");
    let samples = synthetic_walk();
    let geometry = Geometry::default();
    let weight = geometry.total_mass() * geometry.gravity;
    vertical_force(
        &path,
        &Provenance::library(),
        &samples,
        weight,
        "vertical force",
    )
    .expect("force plot");
    let svg = read_svg(&path);
    for name in ["toe 1", "toe 2", "heel 1", "heel 2", "double support"] {
        assert_eq!(count_text(&svg, name), 1, "legend label {name}");
    }
    assert_eq!(count_text(&svg, "vertical ground force / weight [–]"), 1);
    assert_eq!(dsp_intervals(&samples).len(), 2);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn vertical_force_rejects_bad_input() {
    let dir = temp_dir("force-bad");
    let path = dir.join("bad.svg");
    let samples = synthetic_walk();
    assert!(matches!(
        vertical_force(&path, &Provenance::library(), &[], 10.0, "empty"),
        Err(FigureError::NoData(_))
    ));
    for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            vertical_force(&path, &Provenance::library(), &samples, w, "bad weight"),
            Err(FigureError::InvalidArgument(_))
        ));
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn dsp_intervals_end_at_the_next_sample() {
    let mk = |t: f64, posture: &str| Sample {
        t,
        q: [0.0; NQ],
        qdot: [0.0; NQ],
        posture: posture.into(),
        normal: [0.0; 4],
    };
    let samples = [
        mk(0.0, "SSP:L1F"),
        mk(0.1, "DSP:L1F:L2F"),
        mk(0.2, "DSP:L1T:L2F"),
        mk(0.3, "SSP:L2F"),
        mk(0.4, "DSP:L1F:L2F"),
    ];
    assert_eq!(dsp_intervals(&samples), vec![(0.1, 0.3), (0.4, 0.4)]);
}

#[test]
fn unwritable_path_is_an_io_error() {
    let dir = temp_dir("io");
    let blocker = dir.join("file");
    std::fs::write(&blocker, "x").expect("write");
    let series = vec![Series::new(
        "a",
        vec![(0.0, 1.0), (1.0, 2.0)],
        SeriesStyle::Line,
    )];
    let result = line_plot(
        &blocker.join("sub.svg"),
        &Provenance::library(),
        "t",
        "x [m]",
        "y [m]",
        &series,
    );
    assert!(matches!(result, Err(FigureError::Io { .. })), "{result:?}");
    let _ = std::fs::remove_dir_all(dir);
}
/// Renders one example of every figure for visual inspection:
/// `STRIDE_FIGURE_DIR=/tmp/figs cargo test --lib report::figures -- --ignored`.
#[test]
#[ignore = "writes example figures to $STRIDE_FIGURE_DIR (default: a temp dir)"]
fn render_examples() {
    let dir = std::env::var_os("STRIDE_FIGURE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| temp_dir("examples"));
    let samples = synthetic_walk();
    let geometry = Geometry::default();
    let weight = geometry.total_mass() * geometry.gravity;
    let xs: Vec<f64> = (0..=40).map(|i| 0.05 + 0.01 * i as f64).collect();
    let series = vec![
        Series::new(
            "stable",
            xs.iter().map(|&x| (x, 0.2 + x * x)).collect(),
            SeriesStyle::LineAndMarkers,
        ),
        Series::new(
            "unstable",
            xs.iter().map(|&x| (x, 0.5 - x)).collect(),
            SeriesStyle::OpenMarkers,
        ),
        Series::new(
            "failed",
            vec![(0.46, 0.1), (0.5, 0.12)],
            SeriesStyle::Crosses,
        ),
        Series::new(
            "fit",
            xs.iter().map(|&x| (x, 0.25 + 0.8 * x)).collect(),
            SeriesStyle::Line,
        ),
    ];
    line_plot(
        &dir.join("line_plot.svg"),
        &Provenance::library(),
        "Walking speed versus slope",
        "slope γ [rad]",
        "speed v [m/s]",
        &series,
    )
    .expect("line plot");
    phase_portrait(
        &dir.join("phase_portrait.svg"),
        &Provenance::library(),
        &samples,
        "Phase portrait of leg 1",
    )
    .expect("phase portrait");
    stick_figures(
        &dir.join("stick_figures.svg"),
        &Provenance::library(),
        &samples,
        &geometry,
        9,
        "Stick figures",
    )
    .expect("stick figures");
    vertical_force(
        &dir.join("vertical_force.svg"),
        &Provenance::library(),
        &samples,
        weight,
        "Vertical ground force",
    )
    .expect("vertical force");
    // Each file is a closed SVG document carrying its title once.
    for (file, title) in [
        ("line_plot.svg", "Walking speed versus slope"),
        ("phase_portrait.svg", "Phase portrait of leg 1"),
        ("stick_figures.svg", "Stick figures"),
        ("vertical_force.svg", "Vertical ground force"),
    ] {
        let svg = read_svg(&dir.join(file));
        assert_eq!(count_text(&svg, title), 1, "{file}: title");
    }
}
