//! PNG rasters of the SVG figures and checks of their text layout, both with an embedded font.
//!
//! The SVG documents that [`plotters`] writes name only the generic `sans-serif` family, so a
//! viewer picks the actual font. Here the text is laid out and drawn by [`resvg`]/[`usvg`]
//! with DejaVu Sans, compiled into the binary (`assets/fonts/DejaVuSans.ttf`, licence in
//! `assets/fonts/LICENSE-DejaVu.txt`); no system font is ever consulted, so a PNG and the text
//! boxes are the same on every machine. Every family name, generic (`sans-serif`, `serif`,
//! `monospace`, `cursive`, `fantasy`) or not, resolves to DejaVu Sans; a bold or italic request
//! also gets the regular face (only that one is embedded).
//!
//! * [`png_from_svg`], [`write_png`]: rasterise a document.
//! * [`canvas_size`], [`text_boxes`]: the canvas and the laid-out box of every `<text>`.
//! * [`layout_problems`]: texts that leave the canvas or overlap one another.
//!
//! Conventions: coordinates are SVG px of the document's canvas (its `width` × `height`), x to
//! the right and y down, origin at the top left corner. A text box is the text's layout box in
//! the sense of SVG's `getBBox()`: horizontally the glyph advances, vertically the font's
//! ascent to its descent (not the tighter ink outline), mapped through every transform of the
//! text and its ancestors and then made axis-aligned (a text rotated by 90° has a tall box).
//! Malformed input gives an error, never a panic.

use super::{write_file, FigureError};
use resvg::tiny_skia::{Pixmap, Transform};
use resvg::usvg::{self, fontdb};
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// DejaVu Sans 2.37, the only font text is laid out and drawn with.
const DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// Family name of [`DEJAVU_SANS`].
const FONT_FAMILY: &str = "DejaVu Sans";
/// Tolerance \[px\] of [`layout_problems`]: how far a text box may leave the canvas, and how
/// much two boxes may intersect in both directions, before it counts as a problem.
const LAYOUT_TOLERANCE: f64 = 0.5;
/// Largest raster [`png_from_svg`] makes, in pixels (256 MiB of RGBA): larger requests are an
/// error rather than an allocation that could abort the process.
const MAX_PIXELS: u64 = 1 << 26;

/// The laid-out box of one `<text>` element, in SVG px of the canvas (x right, y down).
///
/// `x0 ≤ x1` and `y0 ≤ y1`: `(x0, y0)` is the top left and `(x1, y1)` the bottom right corner
/// of the axis-aligned box around the transformed layout box (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct TextBox {
    /// The element's text after SVG white-space handling (by default leading, trailing and
    /// repeated spaces and line breaks removed; kept under `xml:space="preserve"`), all of its
    /// `<tspan>`s concatenated.
    pub text: String,
    /// Left edge \[px\].
    pub x0: f64,
    /// Top edge \[px\].
    pub y0: f64,
    /// Right edge \[px\].
    pub x1: f64,
    /// Bottom edge \[px\].
    pub y1: f64,
}

/// Rasterises `svg` with the embedded font into an encoded PNG (8-bit RGBA, non-premultiplied).
///
/// `scale` is output pixels per SVG px: 1.0 gives the document's `width` × `height` (each
/// rounded to the nearest pixel, at least 1), 2.0 twice that in each direction. Nothing is
/// painted behind the document: areas it leaves unpainted are transparent (the figures fill
/// their canvas white themselves).
///
/// Errors: [`FigureError::InvalidArgument`] for a non-finite or non-positive `scale` or a
/// raster of more than 2²⁶ pixels; [`FigureError::Drawing`] if the document cannot be parsed
/// or the raster not be encoded.
pub fn png_from_svg(svg: &str, scale: f32) -> Result<Vec<u8>, FigureError> {
    render_pixmap(svg, scale)?
        .encode_png()
        .map_err(|e| FigureError::Drawing(format!("cannot encode PNG: {e}")))
}

/// Rasterises `svg` like [`png_from_svg`] and writes the PNG to `path`, creating missing parent
/// directories.
///
/// Errors: those of [`png_from_svg`], and [`FigureError::Io`] naming `path` if the file or a
/// directory cannot be written.
pub fn write_png(svg: &str, path: &Path, scale: f32) -> Result<(), FigureError> {
    let png = png_from_svg(svg, scale)?;
    write_file(path, png)
}

/// The canvas size `(width, height)` \[SVG px\] of `svg`: its `width` and `height` (where those
/// are missing, the `viewBox` size, or usvg's default of 100 × 100 px without a `viewBox`).
///
/// Errors: [`FigureError::Drawing`] if the document cannot be parsed or has no valid size.
pub fn canvas_size(svg: &str) -> Result<(f64, f64), FigureError> {
    Ok(canvas(&parse(svg)?))
}

/// The laid-out box of every `<text>` element of `svg` that has something to lay out, in
/// document order (see [`TextBox`] for the conventions).
///
/// Texts that usvg does not draw have no box and are left out: inside `<defs>`, with
/// `display="none"`, or without any glyph outline (e.g. only spaces).
///
/// Errors: [`FigureError::Drawing`] if the document cannot be parsed.
pub fn text_boxes(svg: &str) -> Result<Vec<TextBox>, FigureError> {
    let tree = parse(svg)?;
    let mut boxes = Vec::new();
    collect_text_boxes(tree.root(), &mut boxes);
    Ok(boxes)
}

/// Human-readable text-layout problems of `svg`, one line each; empty when the layout is clean.
///
/// Reported, in this order, for the [`text_boxes`] whose text is not blank (white space only,
/// e.g. a preserved U+1680 Ogham space mark, which has a box):
/// * a box reaching more than 0.5 px beyond any edge of the canvas;
/// * each pair of boxes whose intersection is more than 0.5 px both wide and high (e.g. tick
///   labels run together, "0.10.120.14"), once per pair.
///
/// Errors: [`FigureError::Drawing`] if the document cannot be parsed.
pub fn layout_problems(svg: &str) -> Result<Vec<String>, FigureError> {
    let tree = parse(svg)?;
    let (width, height) = canvas(&tree);
    let mut boxes = Vec::new();
    collect_text_boxes(tree.root(), &mut boxes);
    boxes.retain(|b| !b.text.trim().is_empty());

    let tol = LAYOUT_TOLERANCE;
    let mut problems = Vec::new();
    for b in &boxes {
        let beyond = [
            ("left", -b.x0),
            ("top", -b.y0),
            ("right", b.x1 - width),
            ("bottom", b.y1 - height),
        ];
        let sides: Vec<String> = beyond
            .iter()
            .filter(|(_, d)| *d > tol)
            .map(|(side, d)| format!("{d:.1} px beyond the {side} edge"))
            .collect();
        if !sides.is_empty() {
            problems.push(format!(
                "text {:?} at {} is outside the {width} × {height} px canvas: {}",
                b.text,
                corners(b),
                sides.join(", ")
            ));
        }
    }
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            let w = a.x1.min(b.x1) - a.x0.max(b.x0);
            let h = a.y1.min(b.y1) - a.y0.max(b.y0);
            if w > tol && h > tol {
                problems.push(format!(
                    "texts {:?} at {} and {:?} at {} overlap by {w:.1} × {h:.1} px",
                    a.text,
                    corners(a),
                    b.text,
                    corners(b)
                ));
            }
        }
    }
    Ok(problems)
}

/// `(x0, y0)–(x1, y1)` of a box, to 0.1 px.
fn corners(b: &TextBox) -> String {
    format!("({:.1}, {:.1})–({:.1}, {:.1})", b.x0, b.y0, b.x1, b.y1)
}

/// The font resolver over the embedded font, built on first use.
fn fonts() -> &'static usvg::FontdbResolver {
    static FONTS: OnceLock<usvg::FontdbResolver> = OnceLock::new();
    FONTS.get_or_init(|| {
        usvg::FontdbResolver::new(|| {
            let mut db = fontdb::Database::new();
            db.load_font_source(fontdb::Source::Binary(Arc::new(DEJAVU_SANS)));
            db.set_sans_serif_family(FONT_FAMILY);
            db.set_serif_family(FONT_FAMILY);
            db.set_monospace_family(FONT_FAMILY);
            db.set_cursive_family(FONT_FAMILY);
            db.set_fantasy_family(FONT_FAMILY);
            db
        })
    })
}

/// Parses `svg` and lays out its text with the embedded font.
fn parse(svg: &str) -> Result<usvg::Tree, FigureError> {
    let options = usvg::Options {
        // For text without a font-family.
        font_family: FONT_FAMILY.to_string(),
        ..usvg::Options::default()
    };
    let resolvers = usvg::Resolvers {
        font: fonts(),
        ..usvg::Resolvers::default()
    };
    usvg::Tree::from_str(svg, &options, &resolvers)
        .map_err(|e| FigureError::Drawing(format!("cannot parse SVG: {e}")))
}

/// Canvas size \[px\] of a parsed document.
fn canvas(tree: &usvg::Tree) -> (f64, f64) {
    let size = tree.size();
    (f64::from(size.width()), f64::from(size.height()))
}

/// Appends the boxes of the text nodes in `group` and its descendants, in document order.
fn collect_text_boxes(group: &usvg::Group, out: &mut Vec<TextBox>) {
    for node in group.children() {
        match node {
            usvg::Node::Group(g) => collect_text_boxes(g, out),
            usvg::Node::Text(t) => {
                let r = t.abs_bounding_box();
                out.push(TextBox {
                    text: t.chunks().iter().map(|c| c.text()).collect(),
                    x0: f64::from(r.left()),
                    y0: f64::from(r.top()),
                    x1: f64::from(r.right()),
                    y1: f64::from(r.bottom()),
                });
            }
            usvg::Node::Path(_) | usvg::Node::Image(_) => {}
        }
    }
}

/// Renders `svg` at `scale` output pixels per SVG px into a pixmap (premultiplied RGBA).
fn render_pixmap(svg: &str, scale: f32) -> Result<Pixmap, FigureError> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(FigureError::InvalidArgument(format!(
            "raster scale must be finite and positive, got {scale}"
        )));
    }
    let tree = parse(svg)?;
    let size = tree.size();
    let pixels = |len: f32| f64::from(len) * f64::from(scale);
    let (w, h) = (pixels(size.width()), pixels(size.height()));
    let (w, h) = (w.round().max(1.0), h.round().max(1.0));
    if w * h > MAX_PIXELS as f64 {
        return Err(FigureError::InvalidArgument(format!(
            "raster of {w} × {h} px exceeds the limit of {MAX_PIXELS} pixels"
        )));
    }
    // Both sides are at most 2^26 here, so the conversions are exact.
    let mut pixmap = Pixmap::new(w as u32, h as u32).ok_or_else(|| {
        FigureError::InvalidArgument(format!("cannot allocate a {w} × {h} px raster"))
    })?;
    resvg::render(
        &tree,
        Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `width` × `height` px document with a white background and the given elements.
    fn doc(width: u32, height: u32, body: &str) -> String {
        format!(
            r##"<svg width="{width}" height="{height}" viewBox="0 0 {width} {height}" xmlns="http://www.w3.org/2000/svg">
<rect x="0" y="0" width="{width}" height="{height}" fill="#FFFFFF"/>
{body}
</svg>"##
        )
    }

    /// A `<text>` as plotters' SVG backend writes it (16.13 px = plotters size 20, left
    /// anchored, top aligned), with extra attributes `extra`.
    fn text(x: f64, y: f64, s: &str, extra: &str) -> String {
        format!(
            r##"<text x="{x}" y="{y}" dy="0.76em" text-anchor="start" font-family="sans-serif" font-size="16.129032" opacity="1" fill="#000000" {extra}>
{s}
</text>"##
        )
    }

    /// The single box of `svg`.
    fn only_box(svg: &str) -> TextBox {
        let boxes = text_boxes(svg).unwrap();
        assert_eq!(boxes.len(), 1, "{boxes:?}");
        boxes.into_iter().next().unwrap()
    }

    /// `(width, height)` from the IHDR chunk of PNG bytes.
    fn png_size(png: &[u8]) -> (u32, u32) {
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&png[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&png[16..20]), be(&png[20..24]))
    }

    /// Number of pixels of `pixmap` whose red, green and blue are all below 128.
    fn dark_pixels(pixmap: &Pixmap) -> usize {
        pixmap
            .pixels()
            .iter()
            .filter(|p| p.alpha() > 128 && p.red() < 128 && p.green() < 128 && p.blue() < 128)
            .count()
    }

    #[test]
    fn text_box_comes_from_the_font() {
        let b = only_box(&doc(200, 100, &text(10.0, 20.0, "0.12", "")));
        assert_eq!(b.text, "0.12");
        // Four DejaVu Sans advances (0.636, 0.318, 0.636, 0.636 em) at 16.13 px ≈ 35.9 px.
        let width = b.x1 - b.x0;
        assert!((width - 35.9).abs() < 1.0, "{b:?}");
        assert!((b.x0 - 10.0).abs() < 0.5, "start anchor at x: {b:?}");
        // Ascent + descent ≈ 1.164 em ≈ 18.8 px, the box begins near y (dy = 0.76 em).
        let height = b.y1 - b.y0;
        assert!((height - 18.8).abs() < 1.5, "{b:?}");
        assert!(b.y0 > 16.0 && b.y0 < 24.0, "{b:?}");
    }

    #[test]
    fn overlapping_texts_are_one_problem() {
        let svg = doc(
            300,
            100,
            &(text(10.0, 20.0, "0.10", "") + &text(30.0, 20.0, "0.12", "")),
        );
        let problems = layout_problems(&svg).unwrap();
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(problems[0].contains("overlap"), "{problems:?}");
        assert!(problems[0].contains("0.10") && problems[0].contains("0.12"));
    }

    #[test]
    fn separated_texts_are_no_problem() {
        let svg = doc(
            300,
            100,
            &(text(10.0, 20.0, "0.10", "") + &text(60.0, 20.0, "0.12", "")),
        );
        assert_eq!(layout_problems(&svg).unwrap(), Vec::<String>::new());
    }

    #[test]
    fn blank_texts_are_ignored() {
        // usvg itself drops texts without any glyph outline; U+1680 (Ogham space mark) is
        // white space with a visible glyph, so this blank text keeps a box over "0.10".
        let blank = text(12.0, 20.0, "\u{1680}", r#"xml:space="preserve""#);
        let svg = doc(300, 100, &(text(10.0, 20.0, "0.10", "") + &blank));
        assert_eq!(text_boxes(&svg).unwrap().len(), 2);
        assert_eq!(layout_problems(&svg).unwrap(), Vec::<String>::new());
    }

    #[test]
    fn text_beyond_the_width_is_outside() {
        let svg = doc(300, 100, &text(290.0, 20.0, "0.10", ""));
        let problems = layout_problems(&svg).unwrap();
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(problems[0].contains("right edge"), "{problems:?}");
    }

    #[test]
    fn text_inside_the_canvas_is_not_outside() {
        let svg = doc(300, 100, &text(250.0, 20.0, "0.10", ""));
        assert_eq!(layout_problems(&svg).unwrap(), Vec::<String>::new());
    }

    #[test]
    fn rotated_text_box_is_tall() {
        let label = "angle [rad]";
        let flat = only_box(&doc(300, 300, &text(150.0, 150.0, label, "")));
        let rotated = only_box(&doc(
            300,
            300,
            &text(150.0, 150.0, label, r#"transform="rotate(270, 150, 150)""#),
        ));
        assert_eq!(rotated.text, label);
        let (w, h) = (rotated.x1 - rotated.x0, rotated.y1 - rotated.y0);
        assert!(h > 3.0 * w, "rotated box not tall: {rotated:?}");
        // Rotation swaps the extents of the unrotated box.
        assert!(
            (h - (flat.x1 - flat.x0)).abs() < 0.5,
            "{flat:?} {rotated:?}"
        );
        assert!(
            (w - (flat.y1 - flat.y0)).abs() < 0.5,
            "{flat:?} {rotated:?}"
        );
        // rotate(270) about the anchor turns the text upwards from it.
        assert!((rotated.y1 - 150.0).abs() < 0.5, "{rotated:?}");
    }

    #[test]
    fn canvas_size_is_the_documents() {
        assert_eq!(canvas_size(&doc(640, 480, "")).unwrap(), (640.0, 480.0));
    }

    #[test]
    fn png_has_the_canvas_size_times_the_scale() {
        let svg = doc(120, 80, &text(10.0, 20.0, "0.10", ""));
        assert_eq!(png_size(&png_from_svg(&svg, 1.0).unwrap()), (120, 80));
        assert_eq!(png_size(&png_from_svg(&svg, 2.0).unwrap()), (240, 160));
    }

    #[test]
    fn rendered_text_is_dark() {
        // Black text on white: the pixels come only from the embedded font's glyphs.
        let with_text = render_pixmap(&doc(120, 60, &text(10.0, 10.0, "Hg 0.12", "")), 1.0);
        let blank = render_pixmap(&doc(120, 60, ""), 1.0);
        assert_eq!(dark_pixels(&blank.unwrap()), 0);
        assert!(dark_pixels(&with_text.unwrap()) > 50);
    }

    #[test]
    fn invalid_svg_is_an_error() {
        let zero_width = r#"<svg width="0" height="10" xmlns="http://www.w3.org/2000/svg"></svg>"#;
        for bad in ["", "not svg", "<svg", "<html></html>", zero_width] {
            assert!(
                matches!(png_from_svg(bad, 1.0), Err(FigureError::Drawing(_))),
                "{bad:?}"
            );
            assert!(matches!(text_boxes(bad), Err(FigureError::Drawing(_))));
            assert!(matches!(layout_problems(bad), Err(FigureError::Drawing(_))));
            assert!(matches!(canvas_size(bad), Err(FigureError::Drawing(_))));
        }
    }

    #[test]
    fn bad_scale_or_huge_canvas_is_an_error() {
        let svg = doc(100, 100, "");
        for scale in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(matches!(
                png_from_svg(&svg, scale),
                Err(FigureError::InvalidArgument(_))
            ));
        }
        let huge = doc(100_000, 100_000, "");
        assert!(matches!(
            png_from_svg(&huge, 1.0),
            Err(FigureError::InvalidArgument(_))
        ));
    }

    #[test]
    fn write_png_creates_directories_and_reports_io_errors() {
        let dir = std::env::temp_dir().join(format!("stride-raster-{}", std::process::id()));
        let svg = doc(40, 30, "");
        let path = dir.join("a/b/figure.png");
        write_png(&svg, &path, 1.0).unwrap();
        assert_eq!(png_size(&std::fs::read(&path).unwrap()), (40, 30));

        // A path below a regular file cannot be created.
        let below_file = path.join("x.png");
        match write_png(&svg, &below_file, 1.0) {
            Err(FigureError::Io { path, .. }) => assert_eq!(path, below_file),
            other => panic!("expected an Io error, got {other:?}"),
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
