//! Report figures: a small SVG plotter for the reports that `pam diagnose` (measured vs
//! predicted angles with the worst windows shaded, their residuals, the ranked missing
//! effects, the error ladder) and `pam pareto` (L_pos vs L_vel scatter coloured by a third
//! value, the front outlined) write, and their rendering to PNG.
//!
//! This module owns the figure model ([`Figure`] of vertically stacked [`Panel`]s holding
//! [`Series`] polylines, shaded [`Band`]s, scatter [`Points`], categorical [`Bar`]s and text
//! [`Panel::notes`]) and its rendering to standalone SVG 1.1 text ([`Figure::to_svg`]). The
//! SVG is written by hand: nice 1-2-5 ticks, log10 axes, min/max decimation of long series
//! per pixel column, a fixed categorical palette with a dash pattern per series, a
//! viridis-like colour map, legends outside the data area. Output is deterministic (same
//! figure, same bytes). Nothing here reads or writes files; callers decide where it goes.
//!
//! [`svg_to_png`] rasterises in-process with the resvg crate stack (usvg parses, tiny-skia
//! draws and encodes), so PNG output needs no program or font on the machine: the text is
//! drawn with DejaVu Sans and DejaVu Sans Bold, embedded in the binary from `assets/fonts/`
//! (Bitstream Vera licence, which allows bundling them in a larger package; the licence text
//! is `assets/fonts/LICENSE` beside them). Every generic family (`sans-serif`, `serif`, ...)
//! and the default family map to it, and no system font is ever loaded, so the same figure
//! gives the same PNG bytes on every machine.

pub mod svg;

use std::sync::{Arc, OnceLock};

use resvg::tiny_skia;
use resvg::usvg;

pub use svg::{Band, Bar, Figure, Marker, Panel, Points, Series};

/// The table of a table-tennis world in grey: its outline in the top view (y, x), and its
/// surface and net in the side view (y, z); the net's line across the top view comes fourth.
pub fn table_lines(world: &crate::world::ball::World) -> (Series, Series, Series, Series) {
    let t = &world.table;
    let grey = |mut s: Series| {
        s.colour = Some("#888888".to_string());
        s
    };
    let top = grey(Series::new(
        "table",
        vec![t.y[0], t.y[1], t.y[1], t.y[0], t.y[0]],
        vec![t.x[0], t.x[0], t.x[1], t.x[1], t.x[0]],
    ));
    let side = grey(Series::new(
        "table",
        vec![t.y[0], t.y[1]],
        vec![t.surface, t.surface],
    ));
    let net = grey(Series::new(
        "",
        vec![t.net_y(), t.net_y()],
        vec![t.surface, t.surface + t.net_height],
    ));
    let net_top = grey(Series::new(
        "",
        vec![t.net_y(), t.net_y()],
        vec![t.x[0] - t.net_overhang, t.x[1] + t.net_overhang],
    ));
    (top, side, net, net_top)
}

/// The family name inside the embedded font files.
const FONT_FAMILY: &str = "DejaVu Sans";
static FONT_REGULAR: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static FONT_BOLD: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");

/// The embedded fonts, with every generic family pointing at them (built once: parsing the
/// font tables is the slow part of a small render).
fn fonts() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_source(usvg::fontdb::Source::Binary(Arc::new(FONT_REGULAR)));
        db.load_font_source(usvg::fontdb::Source::Binary(Arc::new(FONT_BOLD)));
        db.set_sans_serif_family(FONT_FAMILY);
        db.set_serif_family(FONT_FAMILY);
        db.set_monospace_family(FONT_FAMILY);
        db.set_cursive_family(FONT_FAMILY);
        db.set_fantasy_family(FONT_FAMILY);
        Arc::new(db)
    })
    .clone()
}

/// Why a figure cannot be rendered.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot draw the plot: {0}")]
    Parse(String),
    #[error("cannot draw the plot: {w} x {h} px is not a drawable size")]
    Size { w: f32, h: f32 },
    #[error("cannot encode the plot as PNG: {0}")]
    Encode(String),
}

/// PNG bytes of an SVG document at twice its size (rounded up to whole pixels) on a white
/// background. Errors say why the document cannot be drawn.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, PlotError> {
    let opt = usvg::Options {
        font_family: FONT_FAMILY.to_string(),
        fontdb: fonts(),
        // Our figures embed no images; never let a document reach for files or data URLs.
        image_href_resolver: usvg::ImageHrefResolver {
            resolve_data: Box::new(|_, _, _| None),
            resolve_string: Box::new(|_, _| None),
        },
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| PlotError::Parse(e.to_string()))?;
    let size = tree.size();
    let (w, h) = ((size.width() * 2.0).ceil(), (size.height() * 2.0).ceil());
    let mut pixmap = tiny_skia::Pixmap::new(w as u32, h as u32).ok_or(PlotError::Size { w, h })?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let zoom = tiny_skia::Transform::from_scale(2.0, 2.0);
    resvg::render(&tree, zoom, &mut pixmap.as_mut());
    pixmap
        .encode_png()
        .map_err(|e| PlotError::Encode(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Width, height and the RGBA pixels of a PNG (decoded with the png crate tiny-skia uses).
    fn decode(png: &[u8]) -> (u32, u32, Vec<u8>) {
        let p = tiny_skia::Pixmap::decode_png(png).expect("a PNG tiny-skia reads back");
        (p.width(), p.height(), p.data().to_vec())
    }

    /// The IHDR chunk's width and height: the first chunk after the 8-byte signature.
    fn ihdr(png: &[u8]) -> (u32, u32) {
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&png[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&png[16..20]), be(&png[20..24]))
    }

    /// Dark pixels (all channels below 128) inside the box `[x0, x1) x [y0, y1)`.
    fn dark(rgba: &[u8], width: u32, (x0, y0, x1, y1): (u32, u32, u32, u32)) -> usize {
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = 4 * (y * width + x) as usize;
                n += usize::from(rgba[i..i + 3].iter().all(|&c| c < 128));
            }
        }
        n
    }

    fn doc(body: &str) -> String {
        format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="50.3" viewBox="0 0 200 50.3">{body}</svg>"#
        )
    }

    #[test]
    fn png_is_twice_the_svg_size_on_white() {
        let png = svg_to_png(&doc("")).unwrap();
        assert_eq!(ihdr(&png), (400, 101));
        let (w, h, px) = decode(&png);
        assert_eq!((w, h), (400, 101));
        assert!(
            px.iter().all(|&c| c == 255),
            "an empty document is all white"
        );
    }

    /// Text in any generic family (and in a named family we do not have, and with no family
    /// at all) is drawn with the embedded font: without it there would be no glyphs at all,
    /// since no system font is loaded.
    #[test]
    fn text_renders_with_the_embedded_font_in_every_family() {
        for family in [
            r#"font-family="sans-serif""#,
            r#"font-family="serif""#,
            r#"font-family="monospace""#,
            r#"font-family="Helvetica, Arial""#,
            "",
        ] {
            let svg = doc(&format!(
                r#"<text x="10" y="30" font-size="16" {family}>Measured 25-step</text>"#
            ));
            let (w, _, px) = decode(&svg_to_png(&svg).unwrap());
            // Glyphs lie right of x = 10 px and around the baseline at 30 px (doubled).
            let ink = dark(&px, w, (20, 20, 400, 70));
            assert!(ink > 300, "{family}: {ink} dark pixels");
            assert_eq!(dark(&px, w, (0, 0, 18, 101)), 0, "{family}: ink left of x");
        }
        // Bold text has more ink than regular: the bold face is there, not a fallback.
        let ink = |weight: &str| {
            let svg = doc(&format!(
                r#"<text x="10" y="30" font-size="16" font-weight="{weight}">Measured</text>"#
            ));
            let (w, _, px) = decode(&svg_to_png(&svg).unwrap());
            dark(&px, w, (0, 0, 400, 101))
        };
        assert!(ink("bold") as f64 > 1.2 * ink("normal") as f64);
    }

    #[test]
    fn same_figure_same_png_bytes() {
        let mut fig = Figure::new("determinism");
        let mut p = Panel::new("a panel", "t (s)", "q (rad)");
        let t: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
        let y = t.iter().map(|x| x.sin()).collect();
        p.series.push(Series::new("measured", t, y));
        fig.panels.push(p);
        let svg = fig.to_svg();
        let a = svg_to_png(&svg).unwrap();
        let b = svg_to_png(&svg).unwrap();
        assert_eq!(a, b);
        let (w, h) = ihdr(&a);
        assert_eq!(w, 2 * fig.width as u32);
        assert!(h > 2 * 200, "{h}");
        // And it is a picture of something: the line and text darken some pixels.
        let (w, h, px) = decode(&a);
        assert!(dark(&px, w, (0, 0, w, h)) > 1000);
    }

    #[test]
    fn a_broken_document_is_an_error_not_a_panic() {
        let e = svg_to_png("<svg").unwrap_err();
        assert!(matches!(e, PlotError::Parse(_)), "{e}");
        let e = svg_to_png(r#"<svg xmlns="http://www.w3.org/2000/svg" width="0" height="0"/>"#);
        assert!(matches!(e, Err(PlotError::Parse(_))), "{e:?}");
    }
}
