//! The SVG writer behind [`crate::report`]: figure model, axes and ticks, decimation, colours.
//!
//! Layout: the figure title on top, then one slot per panel of `panel_height` pixels (bar
//! panels with rotated labels get extra room below). Each panel has a plot area with a frame,
//! grid lines at "nice" ticks, tick labels, axis labels, its title above and a legend in the
//! top right. Axis ranges come from finite data only (bands widen x) and are rounded out to
//! whole ticks; a `log_y` panel drops non-positive values. A panel with [`Bar`]s is a bar
//! panel: its series, bands and points are not drawn. Polylines break at non-finite values and
//! are decimated to the min and max of each pixel column ([`decimate`]); coordinates carry at
//! most 2 decimals, so the same figure always gives the same bytes.

use std::fmt::Write;
use std::ops::Range;

/// Categorical palette: series `i` takes colour `i % 8`, the scatter sets follow the series.
pub const PALETTE: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];
/// Stops of the continuous colour map (viridis at 0, 1/4, 1/2, 3/4, 1), linearly interpolated.
pub const COLORMAP_STOPS: [[u8; 3]; 5] = [
    [0x44, 0x01, 0x54],
    [0x3b, 0x52, 0x8b],
    [0x21, 0x91, 0x8c],
    [0x5e, 0xc9, 0x62],
    [0xfd, 0xe7, 0x25],
];

const MARGIN_LEFT: f64 = 76.0;
const MARGIN_RIGHT: f64 = 20.0;
const MARGIN_TOP: f64 = 28.0;
const MARGIN_BOTTOM: f64 = 46.0;
const CBAR_ROOM: f64 = 90.0;
const CHAR_W: f64 = 6.2;

// Presentation attributes of the drawing elements.
const DASH: &str = r#" stroke-dasharray="6,4""#;
const FRAME: &str = r##"fill="none" stroke="#333""##;
const GRID: &str = r##"stroke="#e5e5e5""##;
const TICK: &str = r##"stroke="#333""##;
const BAND: &str = r##"fill="#f4a261" fill-opacity="0.25""##;
const BAND_TEXT: &str = r##"text-anchor="middle" font-size="10" fill="#8a4b0f""##;
const LEGEND_BOX: &str = r##"fill="white" fill-opacity="0.85" stroke="#ccc""##;
const NOTE: &str = r##"text-anchor="middle" font-size="12" fill="#888" font-style="italic""##;
const TITLE: &str = r#"text-anchor="middle" font-size="16" font-weight="bold""#;
const PANEL_TITLE: &str = r#"font-size="13" font-weight="bold""#;
const MID10: &str = r#"text-anchor="middle" font-size="10""#;
const MID12: &str = r#"text-anchor="middle" font-size="12""#;
const END10: &str = r#"text-anchor="end" font-size="10""#;
const SMALL: &str = r#"font-size="10""#;
/// Fill of a valued marker whose value is missing or not finite.
const MISSING: &str = "#999999";

/// A figure: panels stacked vertically, sharing the width.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub title: String,
    /// Total width in px (default 900).
    pub width: f64,
    /// Height of one panel slot in px, margins included (default 220).
    pub panel_height: f64,
    pub panels: Vec<Panel>,
}

/// One plot: lines, shaded bands and scatter markers, or (when `bars` is not empty) a bar chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    pub points: Vec<Points>,
    pub bars: Vec<Bar>,
    pub log_y: bool,
}

/// A polyline; a non-finite `x` or `y` (or a non-positive `y` on a log axis) leaves a gap.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub dashed: bool,
}

/// A shaded vertical interval `[x0, x1]` with its label at the top; non-finite ends hide it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    pub x0: f64,
    pub x1: f64,
    pub label: String,
}

/// Scatter markers; with `value`, coloured by the colour map and explained by a colour bar
/// (min, max, `value_label` of the first valued set) shared by the panel's valued sets.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Points {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub value: Option<Vec<f64>>,
    pub value_label: String,
}

/// One bar of a categorical bar chart; a non-finite value draws no bar, only its label.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Bar {
    pub label: String,
    pub value: f64,
}

impl Series {
    pub fn new(name: &str, x: Vec<f64>, y: Vec<f64>) -> Series {
        let (name, dashed) = (name.to_string(), false);
        Series { name, x, y, dashed }
    }
}

impl Band {
    pub fn new(x0: f64, x1: f64, label: &str) -> Band {
        let label = label.to_string();
        Band { x0, x1, label }
    }
}

impl Bar {
    pub fn new(label: &str, value: f64) -> Bar {
        let label = label.to_string();
        Bar { label, value }
    }
}

impl Figure {
    pub fn new(title: &str) -> Figure {
        let (title, panels) = (title.to_string(), Vec::new());
        Figure {
            title,
            width: 900.0,
            panel_height: 220.0,
            panels,
        }
    }

    /// The figure as a standalone SVG 1.1 document.
    pub fn to_svg(&self) -> String {
        let width = finite_or(self.width, 900.0).max(240.0);
        let ph = finite_or(self.panel_height, 220.0).max(MARGIN_TOP + MARGIN_BOTTOM + 40.0);
        let title_h = if self.title.is_empty() { 8.0 } else { 36.0 };
        let extras: Vec<f64> = self.panels.iter().map(|p| p.bar_labels(width).1).collect();
        let height = title_h + self.panels.len() as f64 * ph + extras.iter().sum::<f64>() + 8.0;
        let (w, h) = (num(width), num(height));
        let mut o = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let svg = r#"xmlns="http://www.w3.org/2000/svg" version="1.1""#;
        let _ = writeln!(
            o,
            r#"<svg {svg} width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#
        );
        rect(&mut o, 0.0, 0.0, width, height, r#"fill="white""#);
        text(&mut o, width / 2.0, 24.0, TITLE, &self.title);
        let mut top = title_h;
        for (i, (p, extra)) in self.panels.iter().zip(&extras).enumerate() {
            p.render(&mut o, i, top, width, ph, *extra);
            top += ph + extra;
        }
        o.push_str("</svg>\n");
        o
    }
}

/// The plot area of a panel in px.
#[derive(Clone, Copy)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Panel {
        let mut p = Panel::default();
        (p.title, p.x_label, p.y_label) = (title.into(), x_label.into(), y_label.into());
        p
    }

    fn has_cbar(&self) -> bool {
        self.bars.is_empty() && self.points.iter().any(|p| p.value.is_some())
    }

    fn plot_width(&self, width: f64) -> f64 {
        let cbar = if self.has_cbar() { CBAR_ROOM } else { 0.0 };
        (width - MARGIN_LEFT - MARGIN_RIGHT - cbar).max(40.0)
    }

    /// Whether bar labels are rotated, and the extra room below the plot they then need.
    fn bar_labels(&self, width: f64) -> (bool, f64) {
        let longest = self.bars.iter().map(|b| b.label.chars().count()).max();
        let longest = longest.unwrap_or(0) as f64;
        let slot = self.plot_width(width) / self.bars.len().max(1) as f64;
        let rotate = longest * CHAR_W > 0.95 * slot;
        let extra = (longest * 4.0 - 8.0).clamp(0.0, 120.0);
        (rotate, if rotate { extra } else { 0.0 })
    }

    fn y_ok(&self, y: f64) -> bool {
        y.is_finite() && (!self.log_y || y > 0.0)
    }

    fn render(&self, o: &mut String, idx: usize, top: f64, width: f64, ph: f64, extra: f64) {
        let (x, y) = (MARGIN_LEFT, top + MARGIN_TOP);
        let (w, h) = (self.plot_width(width), ph - MARGIN_TOP - MARGIN_BOTTOM);
        let r = Rect { x, y, w, h };
        let (cx, cy) = (r.x + r.w / 2.0, r.y + r.h / 2.0);
        o.push_str("<g class=\"panel\">\n");
        text(o, r.x, top + 18.0, PANEL_TITLE, &self.title);
        text(o, cx, r.y + r.h + 36.0 + extra, MID12, &self.x_label);
        rotated(o, r.x - 62.0, cy, -90, MID12, &self.y_label);
        let drawn = match self.bars.is_empty() {
            true => self.render_xy(o, idx, r),
            false => self.render_bars(o, r, width),
        };
        if drawn.is_none() {
            text(o, cx, cy, NOTE, "no data");
        }
        rect(o, r.x, r.y, r.w, r.h, FRAME);
        o.push_str("</g>\n");
    }

    /// Bands, lines, points, legend and colour bar; None when there is no data to draw.
    fn render_xy(&self, o: &mut String, idx: usize, r: Rect) -> Option<()> {
        let (mut xr, mut yr) = (None, None);
        let sets = self.series.iter().map(|s| (&s.x, &s.y));
        for (xs, ys) in sets.chain(self.points.iter().map(|p| (&p.x, &p.y))) {
            for (&x, &y) in xs.iter().zip(ys) {
                if x.is_finite() && self.y_ok(y) {
                    extend(&mut xr, x);
                    extend(&mut yr, y);
                }
            }
        }
        let ((mut x0, mut x1), (y0, y1)) = (xr?, yr?);
        let mut bands = Vec::new();
        // Bands with both ends finite (the difference is then finite too) widen the x range.
        for b in self.bands.iter().filter(|b| (b.x0 - b.x1).is_finite()) {
            let (a, c) = (b.x0.min(b.x1), b.x0.max(b.x1));
            (x0, x1) = (x0.min(a), x1.max(c));
            bands.push((a, c, &b.label));
        }
        let xa = Axis::linear(x0, x1);
        let ya = if self.log_y {
            Axis::log(y0, y1)
        } else {
            Axis::linear(y0, y1)
        };
        grid(o, r, Some(&xa), &ya);
        let px = |x: f64| r.x + xa.frac(x) * r.w;
        let py = |y: f64| r.y + r.h - ya.frac(y) * r.h;
        for (a, c, label) in bands {
            let (a, c) = (px(a), px(c));
            rect(o, a, r.y, c - a, r.h, BAND);
            text(o, (a + c) / 2.0, r.y + 11.0, BAND_TEXT, label);
        }
        for (i, s) in self.series.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let dash = if s.dashed { DASH } else { "" };
            for piece in pieces(&s.x, &s.y, self.log_y) {
                let (xs, ys) = (&s.x[piece.clone()], &s.y[piece]);
                let kept = decimate(xs, ys, xa.lo, xa.hi, r.w as usize);
                if let [(x, y)] = kept[..] {
                    circle(o, px(x), py(y), 1.5, &format!("fill=\"{colour}\""));
                    continue;
                }
                let coords: Vec<String> = kept.iter().map(|&(x, y)| pair(px(x), py(y))).collect();
                let _ = writeln!(
                    o,
                    r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.5"{dash}/>"#,
                    coords.join(" ")
                );
            }
        }
        let valued = self.points.iter().filter_map(|p| p.value.as_ref());
        let vrange = span(valued.flatten().copied().filter(|v| v.is_finite()));
        for (j, p) in self.points.iter().enumerate() {
            let base = PALETTE[(self.series.len() + j) % PALETTE.len()];
            for (k, (&x, &y)) in p.x.iter().zip(&p.y).enumerate() {
                if !x.is_finite() || !self.y_ok(y) {
                    continue;
                }
                let fill = match (&p.value, vrange) {
                    (None, _) => base.to_string(),
                    (Some(v), Some((lo, hi))) => match v.get(k) {
                        Some(&v) if v.is_finite() => colormap(unit(v, lo, hi)),
                        _ => MISSING.to_string(),
                    },
                    (Some(_), None) => MISSING.to_string(),
                };
                let style = format!(r##"fill="{fill}" stroke="#333" stroke-width="0.4""##);
                circle(o, px(x), py(y), 3.0, &style);
            }
        }
        self.legend(o, r);
        if let (true, Some(range)) = (self.has_cbar(), vrange) {
            let first = self.points.iter().find(|p| p.value.is_some());
            colour_bar(o, idx, r, range, first.map_or("", |p| &p.value_label));
        }
        Some(())
    }

    /// Names and colours of the series (a line sample) and point sets (a marker), top right.
    fn legend(&self, o: &mut String, r: Rect) {
        // (name, colour, Some(dashed) for a line sample or None for a marker)
        let mut entries: Vec<(&str, String, Option<bool>)> = Vec::new();
        for (i, s) in self.series.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()].to_string();
            entries.push((&s.name, colour, Some(s.dashed)));
        }
        for (j, p) in self.points.iter().enumerate() {
            let c = PALETTE[(self.series.len() + j) % PALETTE.len()].to_string();
            let c = if p.value.is_some() { colormap(0.5) } else { c };
            entries.push((&p.name, c, None));
        }
        entries.retain(|e| !e.0.is_empty());
        let longest = entries.iter().map(|e| e.0.chars().count()).max();
        let Some(longest) = longest else { return };
        let bw = longest as f64 * CHAR_W + 36.0;
        let bh = entries.len() as f64 * 14.0 + 6.0;
        let (bx, by) = (r.x + r.w - bw - 6.0, r.y + 6.0);
        rect(o, bx, by, bw, bh, LEGEND_BOX);
        for (k, (name, colour, kind)) in entries.iter().enumerate() {
            let y = by + 14.0 + 14.0 * k as f64;
            if let Some(dashed) = kind {
                let dash = if *dashed { DASH } else { "" };
                let style = format!("stroke=\"{colour}\" stroke-width=\"2\"{dash}");
                line(o, bx + 6.0, y - 4.0, bx + 24.0, y - 4.0, &style);
            } else {
                let style = format!("fill=\"{colour}\"");
                circle(o, bx + 15.0, y - 4.0, 3.0, &style);
            }
            text(o, bx + 30.0, y, r#"font-size="11""#, name);
        }
    }

    /// The bar chart with value labels; None when no bar has a drawable value.
    fn render_bars(&self, o: &mut String, r: Rect, width: f64) -> Option<()> {
        let values = self.bars.iter().map(|b| b.value);
        let (lo, hi) = span(values.filter(|&v| self.y_ok(v)))?;
        // Room for the value labels beyond the longest bars, on the sides that have bars.
        let pad = 0.12 * (hi.max(0.0) - lo.min(0.0));
        let lo_pad = if lo < 0.0 { pad } else { 0.0 };
        let hi_pad = if hi > 0.0 { pad } else { 0.0 };
        let ya = match self.log_y {
            true => Axis::log(lo, hi * 1.5),
            false => Axis::linear(lo.min(0.0) - lo_pad, hi.max(0.0) + hi_pad),
        };
        grid(o, r, None, &ya);
        let py = |y: f64| r.y + r.h - ya.frac(y) * r.h;
        let base = if self.log_y { r.y + r.h } else { py(0.0) };
        let slot = r.w / self.bars.len() as f64;
        let rotate = self.bar_labels(width).0;
        let fill = format!("class=\"bar\" fill=\"{}\"", PALETTE[0]);
        for (i, b) in self.bars.iter().enumerate() {
            let (cx, ly) = (r.x + slot * (i as f64 + 0.5), r.y + r.h + 14.0);
            if self.y_ok(b.value) {
                let y = py(b.value);
                let (x0, y0, h) = (cx - 0.35 * slot, y.min(base), (y - base).abs());
                rect(o, x0, y0, 0.7 * slot, h, &fill);
                let ty = if y <= base { y - 3.0 } else { y + 11.0 };
                text(o, cx, ty, MID10, &fmt_value(b.value));
            }
            if rotate {
                rotated(o, cx, ly, -40, END10, &b.label);
            } else {
                text(o, cx, ly, MID10, &b.label);
            }
        }
        Some(())
    }
}

fn finite_or(v: f64, default: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        default
    }
}

/// `v` scaled to `[0, 1]` over `[lo, hi]` (0.5 for an empty range).
fn unit(v: f64, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        (v - lo) / (hi - lo)
    } else {
        0.5
    }
}

fn pair(x: f64, y: f64) -> String {
    format!("{},{}", num(x), num(y))
}

fn rect(o: &mut String, x: f64, y: f64, w: f64, h: f64, style: &str) {
    let (x, y, w, h) = (num(x), num(y), num(w), num(h));
    let _ = writeln!(
        o,
        r#"<rect x="{x}" y="{y}" width="{w}" height="{h}" {style}/>"#
    );
}

fn line(o: &mut String, x1: f64, y1: f64, x2: f64, y2: f64, style: &str) {
    let (x1, y1, x2, y2) = (num(x1), num(y1), num(x2), num(y2));
    let _ = writeln!(
        o,
        r#"<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" {style}/>"#
    );
}

fn circle(o: &mut String, cx: f64, cy: f64, radius: f64, style: &str) {
    let (cx, cy, radius) = (num(cx), num(cy), num(radius));
    let _ = writeln!(o, r#"<circle cx="{cx}" cy="{cy}" r="{radius}" {style}/>"#);
}

/// Escaped text anchored at `(x, y)`; empty text writes nothing.
fn text(o: &mut String, x: f64, y: f64, style: &str, content: &str) {
    if !content.is_empty() {
        let (x, y, t) = (num(x), num(y), xml_escape(content));
        let _ = writeln!(o, r#"<text x="{x}" y="{y}" {style}>{t}</text>"#);
    }
}

/// Text rotated by `angle` degrees about its anchor `(x, y)`.
fn rotated(o: &mut String, x: f64, y: f64, angle: i32, style: &str, content: &str) {
    let style = format!(
        r#"{style} transform="rotate({angle} {})""#,
        pair(x, y).replace(',', " ")
    );
    text(o, x, y, &style, content);
}

fn extend(r: &mut Option<(f64, f64)>, v: f64) {
    *r = Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))));
}

/// The (min, max) of some values, None when there are none.
fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut r = None;
    values.for_each(|v| extend(&mut r, v));
    r
}

/// A plot axis: the range in axis units (log10 of the data when `log`) and labelled ticks.
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    ticks: Vec<(f64, String)>,
}

impl Axis {
    fn linear(lo: f64, hi: f64) -> Axis {
        let t = nice_ticks(lo, hi);
        let (lo, hi, log) = (t.lo, t.hi, false);
        let ticks = t.values.into_iter().zip(t.labels).collect();
        Axis { lo, hi, log, ticks }
    }

    /// A log10 axis over the positive data range `[lo, hi]`, rounded out to whole decades:
    /// ticks at 1, 2, 5 per decade over at most 2 decades, else at every k-th decade.
    fn log(lo: f64, hi: f64) -> Axis {
        let a = lo.log10().floor() as i32;
        let mut b = (hi.log10().ceil() as i32).max(a + 1);
        let mut ticks = Vec::new();
        if b - a <= 2 {
            ticks.extend((a..b).flat_map(|k| [1, 2, 5].map(|m| pow_tick(m, k))));
            ticks.push(pow_tick(1, b));
        } else {
            let step = (b - a + 6) / 7;
            b = a + (b - a + step - 1) / step * step;
            ticks.extend((a..=b).step_by(step as usize).map(|k| pow_tick(1, k)));
        }
        let (lo, hi, log) = (a as f64, b as f64, true);
        Axis { lo, hi, log, ticks }
    }

    /// Position of data value `v` along the axis, 0 at `lo` and 1 at `hi`.
    fn frac(&self, v: f64) -> f64 {
        let t = if self.log { v.log10() } else { v };
        (t - self.lo) / (self.hi - self.lo)
    }
}

/// The tick `m * 10^k` of a log axis and its label (plain from 0.001 to 100000).
fn pow_tick(m: i64, k: i32) -> (f64, String) {
    let (v, d) = (scaled(m, k), (-k).max(0) as usize);
    match (-3..=5).contains(&k) {
        true => (v, format!("{v:.d$}")),
        false => (v, format!("{m}e{k}")),
    }
}

/// `n * 10^e`, as the closest double to the decimal (division for negative exponents).
fn scaled(n: i64, e: i32) -> f64 {
    if e >= 0 {
        n as f64 * 10f64.powi(e)
    } else {
        n as f64 / 10f64.powi(-e)
    }
}

/// Grid lines, tick marks and tick labels (x only when an x axis is given).
fn grid(o: &mut String, r: Rect, xa: Option<&Axis>, ya: &Axis) {
    let bottom = r.y + r.h;
    for (v, label) in &ya.ticks {
        let y = bottom - ya.frac(*v) * r.h;
        line(o, r.x, y, r.x + r.w, y, GRID);
        line(o, r.x - 4.0, y, r.x, y, TICK);
        text(o, r.x - 6.0, y + 3.5, END10, label);
    }
    for (v, label) in xa.iter().flat_map(|a| &a.ticks) {
        let x = r.x + xa.map_or(0.0, |a| a.frac(*v)) * r.w;
        line(o, x, r.y, x, bottom, GRID);
        line(o, x, bottom, x, bottom + 4.0, TICK);
        text(o, x, bottom + 16.0, MID10, label);
    }
}

/// A vertical colour bar right of the plot, min at the bottom and max at the top.
fn colour_bar(o: &mut String, idx: usize, r: Rect, (lo, hi): (f64, f64), label: &str) {
    let (bx, n) = (r.x + r.w + 16.0, COLORMAP_STOPS.len() - 1);
    let grad = r#"x1="0" y1="1" x2="0" y2="0""#;
    let _ = writeln!(o, r#"<defs><linearGradient id="cmap{idx}" {grad}>"#);
    for i in 0..=n {
        let (off, c) = (100 * i / n, colormap(i as f64 / n as f64));
        let _ = writeln!(o, r#"<stop offset="{off}%" stop-color="{c}"/>"#);
    }
    o.push_str("</linearGradient></defs>\n");
    let fill = format!(r##"fill="url(#cmap{idx})" stroke="#888""##);
    rect(o, bx, r.y, 12.0, r.h, &fill);
    text(o, bx + 16.0, r.y + 9.0, SMALL, &fmt_value(hi));
    text(o, bx + 16.0, r.y + r.h, SMALL, &fmt_value(lo));
    rotated(o, bx + 68.0, r.y + r.h / 2.0, 90, MID12, label);
}

/// Ticks of a linear axis: `values[0] <= lo`, `values.last() >= hi`, evenly `step` apart.
#[derive(Debug, Clone, PartialEq)]
pub struct Ticks {
    pub lo: f64,
    pub hi: f64,
    pub step: f64,
    pub values: Vec<f64>,
    pub labels: Vec<String>,
}

/// Nice ticks (a step of 1, 2 or 5 times 10^k, 4 to 8 ticks, as close to 6 as possible)
/// covering `[lo, hi]`; an empty or constant range is first padded by 10% of its value (or 1).
/// Labels use the decimals of the step, or scientific notation beyond `[1e-3, 1e6)`.
pub fn nice_ticks(lo: f64, hi: f64) -> Ticks {
    let (a, b) = (lo.clamp(-1e300, 1e300), hi.clamp(-1e300, 1e300));
    let (mut lo, mut hi) = (a.min(b), a.max(b));
    if lo.is_nan() {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()) || hi - lo < 1e-290 {
        let pad = if lo.abs() < 1e-290 {
            1.0
        } else {
            0.1 * lo.abs()
        };
        (lo, hi) = (lo - pad, hi + pad);
    }
    let e0 = (hi - lo).log10().floor() as i32;
    let mut best = (i64::MAX, 1, e0, 0, 0); // (score, m, e, k0, k1)
    for e in e0 - 2..=e0 + 1 {
        for m in [1, 2, 5] {
            let step = scaled(m, e);
            let k0 = (lo / step + 1e-9).floor() as i64;
            let k1 = (hi / step - 1e-9).ceil() as i64;
            let n = k1 - k0 + 1;
            let score = (n - 6).abs() + if (4..=8).contains(&n) { 0 } else { 100 };
            if score <= best.0 {
                best = (score, m, e, k0, k1);
            }
        }
    }
    let (_, m, e, k0, k1) = best;
    let values: Vec<f64> = (k0..=k1).map(|k| scaled(k * m, e)).collect();
    let max_abs = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let sci = !(1e-3..1e6).contains(&max_abs);
    let labels = (k0..=k1).map(|k| tick_label(k * m, e, sci)).collect();
    let (lo, hi, step) = (values[0], values[values.len() - 1], scaled(m, e));
    Ticks {
        lo,
        hi,
        step,
        values,
        labels,
    }
}

/// Label of the tick `n * 10^e`: fixed decimals from the step, or scientific notation.
fn tick_label(n: i64, e: i32, sci: bool) -> String {
    let v = scaled(n, e);
    if n == 0 {
        "0".to_string()
    } else if sci {
        let d = n.unsigned_abs().to_string().len() - 1;
        trim_mantissa(&format!("{v:.d$e}"))
    } else {
        let d = (-e).max(0) as usize;
        format!("{v:.d$}")
    }
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

fn trim_mantissa(s: &str) -> String {
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim_zeros(m)),
        None => s.to_string(),
    }
}

/// A value for a label: 3 significant digits, scientific outside `[1e-3, 1e6)`.
pub fn fmt_value(v: f64) -> String {
    let e = v.abs().log10().floor() as i32;
    if v == 0.0 {
        "0".to_string()
    } else if !v.is_finite() {
        format!("{v}")
    } else if (-3..6).contains(&e) {
        let d = (2 - e).max(0) as usize;
        trim_zeros(&format!("{v:.d$}")).to_string()
    } else {
        trim_mantissa(&format!("{v:.2e}"))
    }
}

/// A coordinate with at most 2 decimals, trailing zeros dropped, never `-0`.
fn num(v: f64) -> String {
    let s = format!("{v:.2}");
    let t = trim_zeros(&s);
    if t == "-0" {
        "0".to_string()
    } else {
        t.to_string()
    }
}

/// Index ranges of the runs of drawable points (finite x and y, y > 0 on a log axis).
fn pieces(x: &[f64], y: &[f64], log: bool) -> Vec<Range<usize>> {
    let n = x.len().min(y.len());
    let ok = |i: usize| x[i].is_finite() && y[i].is_finite() && (!log || y[i] > 0.0);
    let mut out: Vec<Range<usize>> = Vec::new();
    for i in (0..n).filter(|&i| ok(i)) {
        match out.last_mut() {
            Some(run) if run.end == i => run.end = i + 1,
            _ => out.push(i..i + 1),
        }
    }
    out
}

/// Min/max decimation of one finite run: consecutive points falling in the same of `columns`
/// equal columns of `[x0, x1]` are replaced by that group's min and max (in their order), so
/// the extremes survive exactly and a monotone run keeps at most about 2 points per column.
pub fn decimate(x: &[f64], y: &[f64], x0: f64, x1: f64, columns: usize) -> Vec<(f64, f64)> {
    let (n, cols) = (x.len().min(y.len()), columns.max(1) as f64);
    let scale = if x1 > x0 { cols / (x1 - x0) } else { 0.0 };
    let col = |v: f64| ((v - x0) * scale).floor().clamp(-1.0, cols) as i64;
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let (c, mut lo, mut hi, mut j) = (col(x[i]), i, i, i + 1);
        while j < n && col(x[j]) == c {
            lo = if y[j] < y[lo] { j } else { lo };
            hi = if y[j] > y[hi] { j } else { hi };
            j += 1;
        }
        out.push((x[lo.min(hi)], y[lo.min(hi)]));
        if lo != hi {
            out.push((x[lo.max(hi)], y[lo.max(hi)]));
        }
        i = j;
    }
    out
}

/// The colour map at `t` in `[0, 1]` (clamped; NaN maps to 0) as `#rrggbb`.
pub fn colormap(t: f64) -> String {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (COLORMAP_STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(COLORMAP_STOPS.len() - 2);
    let (f, a, b) = (s - i as f64, COLORMAP_STOPS[i], COLORMAP_STOPS[i + 1]);
    let c = |k: usize| (a[k] as f64 + f * (b[k] as f64 - a[k] as f64)).round() as u8;
    format!("#{:02x}{:02x}{:02x}", c(0), c(1), c(2))
}

/// Escapes `&`, `<`, `>`, `"` and `'` for XML text and attribute values.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every opened element is closed in order (the XML prolog skipped), no stray `>`.
    fn assert_balanced(svg: &str) {
        let (mut stack, mut rest) = (Vec::new(), svg);
        while let Some(start) = rest.find('<') {
            let end = start + rest[start..].find('>').expect("unterminated tag");
            let tag = &rest[start + 1..end];
            assert!(!rest[..start].contains('>'), "stray '>' before <{tag}>");
            rest = &rest[end + 1..];
            let bare = tag.trim_start_matches('/');
            let name: String = bare.chars().take_while(|c| c.is_alphanumeric()).collect();
            if tag.starts_with('/') {
                assert_eq!(stack.pop(), Some(name), "mismatched </{tag}>");
            } else if !tag.starts_with('?') && !tag.ends_with('/') {
                stack.push(name);
            }
        }
        assert!(stack.is_empty(), "unclosed: {stack:?}");
    }

    fn full_figure() -> Figure {
        let t: Vec<f64> = (0..500).map(|i| i as f64 * 0.01).collect();
        let sin = |a: f64| t.iter().map(|x| a * x.sin()).collect::<Vec<_>>();
        let mut fig = Figure::new("Joint <1> & \"fit\"");
        let mut p = Panel::new("angle", "t [s]", "q [rad]");
        p.series.push(Series::new("measured", t.clone(), sin(1.0)));
        p.series.push(Series {
            dashed: true,
            ..Series::new("predicted", t.clone(), sin(0.9))
        });
        p.bands.push(Band::new(1.0, 1.5, "worst #1"));
        fig.panels.push(p);
        let mut l = Panel::new("ladder", "step", "error");
        l.log_y = true;
        let y = vec![-1.0, 0.3, 0.03, 0.004, 0.0009];
        l.series
            .push(Series::new("err", vec![0.0, 1.0, 2.0, 3.0, 4.0], y));
        fig.panels.push(l);
        let mut s = Panel::new("pareto", "L_pos", "L_vel");
        s.points.push(Points {
            name: "candidates".into(),
            x: vec![1.0, 2.0, 3.0, f64::NAN],
            y: vec![3.0, 2.0, 1.5, 1.0],
            value: Some(vec![0.1, 0.5, 0.9, 0.2]),
            value_label: "L_acc".into(),
        });
        fig.panels.push(s);
        let mut b = Panel::new("regimes", "", "residual");
        for (i, v) in [0.2, -0.1, 0.5, 0.05, 0.3, 0.1, -0.2, 0.4]
            .iter()
            .enumerate()
        {
            b.bars
                .push(Bar::new(&format!("a rather long regime name {i}"), *v));
        }
        fig.panels.push(b);
        fig.panels.push(Panel::new("empty", "x", "y"));
        fig
    }

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        let ranges = [
            (0.0, 1.0),
            (-3.7, 12.2),
            (-250.0, -10.0),
            (0.1, 0.3),
            (1.0, 1.000001),
            (0.0, 1e-6),
            (-2e-6, -1e-6),
            (3e9, 7.5e12),
            (-1e15, 1e15),
            (42.0, 42.0),
        ];
        for (lo, hi) in ranges {
            let t = nice_ticks(lo, hi);
            let (n, eps) = (t.values.len(), 1e-9 * t.step);
            assert!((4..=8).contains(&n), "{lo}..{hi}: {n} ticks");
            let covers = t.values[0] <= lo + eps && t.values[n - 1] >= hi - eps;
            assert!(covers, "{lo}..{hi}: {t:?}");
            let mantissa = t.step / 10f64.powf(t.step.log10().floor());
            let nice = [1.0, 2.0, 5.0, 10.0]
                .iter()
                .any(|m| (mantissa - m).abs() < 1e-9);
            assert!(nice, "{lo}..{hi}: step {}", t.step);
            for w in t.values.windows(2) {
                let even = ((w[1] - w[0]) / t.step - 1.0).abs() < 1e-6;
                assert!(even, "{lo}..{hi}: uneven {w:?}");
            }
            for (l, v) in t.labels.iter().zip(&t.values) {
                let back: f64 = l.parse().unwrap();
                let clean = l.len() <= 12 && (back - v).abs() <= eps;
                assert!(clean, "{lo}..{hi}: noisy label {l}");
            }
            let mut labels = t.labels.clone();
            labels.dedup();
            assert_eq!(labels.len(), n, "{lo}..{hi}: {:?}", t.labels);
        }
        let labels = |lo, hi| nice_ticks(lo, hi).labels;
        assert_eq!(labels(0.0, 1.0), ["0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(labels(0.1, 0.3), ["0.10", "0.15", "0.20", "0.25", "0.30"]);
        assert_eq!(labels(0.0, 1e-6).last().unwrap(), "1e-6");
        assert_eq!(labels(0.0, 5e12).last().unwrap(), "5e12");
        let c = nice_ticks(42.0, 42.0);
        assert!(c.lo < 42.0 && c.hi > 42.0 && c.hi - c.lo < 20.0);
    }

    #[test]
    fn decimation_keeps_extremes_and_bounds_points() {
        let n = 100_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut y: Vec<f64> = x
            .iter()
            .map(|&t| (t * 1e-3).sin() + (t * 0.77).sin())
            .collect();
        (y[12_345], y[67_890]) = (7.5, -3.25);
        let d = decimate(&x, &y, 0.0, (n - 1) as f64, 800);
        assert!(d.len() <= 2 * 801 && d.len() >= 800, "{} points", d.len());
        assert!(d.contains(&(12_345.0, 7.5)) && d.contains(&(67_890.0, -3.25)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "order kept");
        assert_eq!(decimate(&x[..10], &y[..10], 0.0, 9.0, 800).len(), 10);
    }

    #[test]
    fn nan_and_non_positive_split_polylines() {
        let mut fig = Figure::new("");
        let x = vec![0.0, 1.0, 2.0, 3.0, 4.0];
        let mut p = Panel::new("", "", "");
        p.series
            .push(Series::new("s", x, vec![0.0, 1.0, f64::NAN, 2.0, 3.0]));
        fig.panels.push(p);
        assert_eq!(fig.to_svg().matches("<polyline").count(), 2);
        fig.panels[0].log_y = true;
        fig.panels[0].series[0].y = vec![1.0, 10.0, -1.0, 100.0, 1000.0];
        let svg = fig.to_svg();
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains(">1000</text>") && svg.contains(">10</text>"));
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(xml_escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        let svg = full_figure().to_svg();
        assert!(svg.contains(">Joint &lt;1&gt; &amp; &quot;fit&quot;</text>"));
        assert!(!svg.contains("<1>"));
    }

    #[test]
    fn tags_are_balanced_and_document_is_standalone() {
        let svg = full_figure().to_svg();
        assert_balanced(&svg);
        assert!(svg.contains(r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1""#));
        assert!(svg.contains("viewBox=\"0 0 900 ") && svg.contains("fill=\"white\""));
        for part in [
            "no data",
            "L_acc",
            "worst #1",
            "stroke-dasharray",
            "linearGradient",
        ] {
            assert!(svg.contains(part), "{part}");
        }
        assert!(std::panic::catch_unwind(|| assert_balanced("<svg><g></svg>")).is_err());
    }

    #[test]
    fn colormap_endpoints_are_the_stops() {
        assert_eq!(colormap(0.0), "#440154");
        assert_eq!(colormap(1.0), "#fde725");
        assert_eq!(colormap(0.5), "#21918c");
        assert_eq!(colormap(-3.0), colormap(0.0));
        assert_eq!(colormap(7.0), colormap(1.0));
    }

    #[test]
    fn bar_panel_has_one_rect_per_bar() {
        let mut fig = Figure::new("bars");
        let mut p = Panel::new("r", "", "");
        for (i, v) in [1.0, -2.0, 0.5, 3.0, 0.0].iter().enumerate() {
            p.bars.push(Bar::new(&format!("b{i}"), *v));
        }
        p.series
            .push(Series::new("ignored", vec![0.0, 1.0], vec![0.0, 1.0]));
        fig.panels.push(p);
        let svg = fig.to_svg();
        assert_eq!(svg.matches("class=\"bar\"").count(), 5);
        assert!(!svg.contains("<polyline") && !svg.contains("rotate(-40"));
        assert!(
            full_figure().to_svg().contains("rotate(-40"),
            "long labels rotate"
        );
    }

    #[test]
    fn output_is_deterministic() {
        let fig = full_figure();
        assert_eq!(fig.to_svg(), fig.to_svg());
        assert_eq!(fig.to_svg(), fig.clone().to_svg());
    }

    #[test]
    fn large_figure_stays_small_with_short_coordinates() {
        let t: Vec<f64> = (0..100_000).map(|i| i as f64 * 1e-3).collect();
        let mut fig = Figure::new("big");
        for j in 0..4 {
            let mut p = Panel::new(&format!("joint {j}"), "t [s]", "q");
            for k in 1..=3 {
                let y = t
                    .iter()
                    .map(|&x| (x * k as f64).sin() + 0.01 * (x * 1e3).cos());
                p.series
                    .push(Series::new(&format!("s{k}"), t.clone(), y.collect()));
            }
            fig.panels.push(p);
        }
        let svg = fig.to_svg();
        assert!(svg.len() < 1_000_000, "{} bytes", svg.len());
        for pts in svg.split("points=\"").skip(1) {
            for v in pts[..pts.find('"').unwrap()].split([' ', ',']) {
                let short = v.split_once('.').is_none_or(|(_, d)| d.len() <= 2);
                assert!(short, "long number {v}");
            }
        }
    }
}
