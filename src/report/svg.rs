//! The SVG writer behind [`crate::report`]: figure model, layout, axes and ticks,
//! decimation, colours.
//!
//! Layout: the figure title on top, then one slot per panel, stacked. A data panel's slot is
//! `panel_height` pixels (or its own [`Panel::height`]; bar panels with rotated labels get
//! extra room below) and holds its title, a strip for the band labels when it has labelled
//! bands, the plot area with a frame, grid lines at "nice" ticks, tick labels and axis labels.
//! Legends and colour bars live in one side column right of every plot area, the same width
//! for all panels so that stacked time axes line up: a legend never covers data. A text
//! panel ([`Panel::table`]) is a small table instead, as tall as its rows. Axis ranges come
//! from finite data only (bands widen x) and are rounded out to whole ticks; a panel with
//! scatter markers instead keeps a margin of the largest marker's size plus 2 px around the
//! data, so no marker touches or crosses the frame. A `log_y` panel drops non-positive
//! values. A panel with [`Bar`]s is a bar panel: its series, bands and points are not drawn.
//! Series `i` takes colour `PALETTE[i % 8]` and dash pattern `DASHES[i % 4]`, so curves that
//! overlap still differ by more than colour. Polylines break at non-finite values and are
//! decimated to the min and max of each pixel column ([`decimate`]); coordinates carry at
//! most 2 decimals, so the same figure always gives the same bytes. Plot frames, legend boxes
//! and markers carry a `class` so that tests can find them.

use std::fmt::Write;
use std::ops::Range;

/// Categorical palette: series `i` takes colour `i % 8`, the scatter sets follow the series.
pub const PALETTE: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];
/// Dash patterns (`stroke-dasharray`; solid first): series `i` takes pattern `i % 4`.
pub const DASHES: [&str; 4] = ["", "7,3", "2,2", "9,3,2,3"];
/// Stops of the continuous colour map (viridis at 0, 1/4, 1/2, 3/4, 1), linearly interpolated.
pub const COLORMAP_STOPS: [[u8; 3]; 5] = [
    [0x44, 0x01, 0x54],
    [0x3b, 0x52, 0x8b],
    [0x21, 0x91, 0x8c],
    [0x5e, 0xc9, 0x62],
    [0xfd, 0xe7, 0x25],
];

const MARGIN_LEFT: f64 = 76.0;
const MARGIN_RIGHT: f64 = 16.0;
const MARGIN_TOP: f64 = 28.0;
/// Room above the frame for the labels of the bands.
const BAND_STRIP: f64 = 14.0;
const MARGIN_BOTTOM: f64 = 46.0;
/// Below the frame of a panel without an x label: the tick labels only.
const MARGIN_BOTTOM_BARE: f64 = 24.0;
/// Between a plot area and the side column of legends and colour bars.
const SIDE_GAP: f64 = 14.0;
/// Width of a colour bar with its value labels and rotated name.
const CBAR_ROOM: f64 = 92.0;
/// Advance of an average character of DejaVu Sans at 11 px (legend) and 12 px (tables), a
/// little generous so that boxes hold their text.
const CHAR_W: f64 = 6.6;
const CHAR_W_TABLE: f64 = 7.6;
/// A text panel: its first row's baseline below the slot top, and the row pitch.
const TABLE_TOP: f64 = 38.0;
const TABLE_ROW: f64 = 17.0;
const LEGEND_ROW: f64 = 15.0;

// Presentation attributes of the drawing elements.
const FRAME: &str = r##"class="frame" fill="none" stroke="#333""##;
const GRID: &str = r##"stroke="#e5e5e5""##;
const TICK: &str = r##"stroke="#333""##;
const BAND: &str = r##"fill="#f4a261" fill-opacity="0.25""##;
const BAND_TEXT: &str = r##"text-anchor="middle" font-size="10" fill="#8a4b0f""##;
const LEGEND_BOX: &str = r##"class="legend" fill="white" stroke="#ccc""##;
const NOTE: &str = r##"text-anchor="middle" font-size="12" fill="#888" font-style="italic""##;
const TITLE: &str = r#"text-anchor="middle" font-size="16" font-weight="bold""#;
const PANEL_TITLE: &str = r#"font-size="13" font-weight="bold""#;
const TABLE_HEAD: &str = r##"font-size="12" font-weight="bold" fill="#333""##;
const TABLE_CELL: &str = r#"font-size="12""#;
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
    /// Height of one data panel's slot in px, margins included (default 220).
    pub panel_height: f64,
    pub panels: Vec<Panel>,
}

/// One plot: lines, shaded bands and scatter markers, or (when `bars` is not empty) a bar
/// chart, or (when `table_header` or `table` is not empty) a text panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    /// The legend's name for the bands (no legend entry when empty).
    pub bands_name: String,
    pub points: Vec<Points>,
    pub bars: Vec<Bar>,
    pub log_y: bool,
    /// Height of this panel's slot in px instead of the figure's `panel_height`.
    pub height: Option<f64>,
    /// A text panel's column names (drawn bold) and rows, cells aligned in columns; a row of
    /// one cell spans them all.
    pub table_header: Vec<String>,
    pub table: Vec<Vec<String>>,
}

/// A polyline; a non-finite `x` or `y` (or a non-positive `y` on a log axis) leaves a gap.
/// An empty name keeps it out of the legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// A colour (`#rrggbb`) instead of the palette's; the dash pattern stays the index's.
    pub colour: Option<String>,
    /// Stroke width in px instead of 1.5 (a wide line under thin ones stays visible where
    /// they coincide).
    pub width: Option<f64>,
    /// A dash pattern, `DASHES[d % 4]`, instead of the index's (0: solid).
    pub dash: Option<usize>,
}

/// A shaded vertical interval `[x0, x1]` with its label above the plot; non-finite ends hide it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    pub x0: f64,
    pub x1: f64,
    pub label: String,
}

/// The shape of scatter markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// A small disc with a thin outline.
    #[default]
    Circle,
    /// A larger diamond with a dark outline: marks a set (a Pareto front) without recolouring
    /// it.
    Diamond,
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
    pub marker: Marker,
}

/// One bar of a categorical bar chart; a non-finite value draws no bar, only its label.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Bar {
    pub label: String,
    pub value: f64,
}

impl Series {
    pub fn new(name: &str, x: Vec<f64>, y: Vec<f64>) -> Series {
        let (name, colour, width) = (name.to_string(), None, None);
        Series {
            name,
            x,
            y,
            colour,
            width,
            dash: None,
        }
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

impl Marker {
    /// Half the marker's drawn size in px, outline included.
    fn extent(self) -> f64 {
        match self {
            Marker::Circle => 3.0 + 0.2,
            Marker::Diamond => 5.5 + 0.7,
        }
    }

    fn draw(self, o: &mut String, x: f64, y: f64, fill: &str, class: &str) {
        match self {
            Marker::Circle => {
                let style =
                    format!(r##"class="{class}" fill="{fill}" stroke="#333" stroke-width="0.4""##);
                circle(o, x, y, 3.0, &style);
            }
            Marker::Diamond => {
                let s = 5.5;
                let pts = [(x, y - s), (x + s, y), (x, y + s), (x - s, y)];
                let pts: Vec<String> = pts.iter().map(|&(a, b)| pair(a, b)).collect();
                let _ = writeln!(
                    o,
                    r##"<polygon class="{class}" points="{}" fill="{fill}" stroke="#111" stroke-width="1.4" stroke-linejoin="round"/>"##,
                    pts.join(" ")
                );
            }
        }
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
        let ph = finite_or(self.panel_height, 220.0);
        let title_h = if self.title.is_empty() { 8.0 } else { 36.0 };
        let side = self
            .panels
            .iter()
            .map(Panel::side_width)
            .fold(0.0, f64::max);
        let plot_w = (width - MARGIN_LEFT - MARGIN_RIGHT - side).max(40.0);
        let slots: Vec<f64> = self
            .panels
            .iter()
            .map(|p| p.slot_height(ph, width, plot_w))
            .collect();
        let height = title_h + slots.iter().sum::<f64>() + 8.0;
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
        for (i, (p, slot)) in self.panels.iter().zip(&slots).enumerate() {
            p.render(&mut o, i, top, (width, plot_w), *slot);
            top += slot;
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

/// What a legend entry shows beside its name.
enum Key {
    Line {
        colour: String,
        dash: &'static str,
        width: f64,
    },
    Marker {
        colour: String,
        marker: Marker,
    },
    Band,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Panel {
        let mut p = Panel::default();
        (p.title, p.x_label, p.y_label) = (title.into(), x_label.into(), y_label.into());
        p
    }

    fn is_table(&self) -> bool {
        !self.table_header.is_empty() || !self.table.is_empty()
    }

    /// A panel drawn with x and y axes (not a bar chart, not a table).
    fn is_xy(&self) -> bool {
        self.bars.is_empty() && !self.is_table()
    }

    fn has_cbar(&self) -> bool {
        self.is_xy() && self.points.iter().any(|p| p.value.is_some())
    }

    fn band_strip(&self) -> bool {
        self.is_xy() && self.bands.iter().any(|b| !b.label.is_empty())
    }

    fn margin_top(&self) -> f64 {
        MARGIN_TOP + if self.band_strip() { BAND_STRIP } else { 0.0 }
    }

    fn margin_bottom(&self) -> f64 {
        match self.x_label.is_empty() {
            true => MARGIN_BOTTOM_BARE,
            false => MARGIN_BOTTOM,
        }
    }

    /// Height of the panel's slot: a text panel is as tall as its rows; a data panel takes
    /// `ph` (or its own height), at least 40 px of plot, plus room for rotated bar labels.
    fn slot_height(&self, ph: f64, width: f64, plot_w: f64) -> f64 {
        if self.is_table() {
            let rows = self.table_rows(width).len();
            return TABLE_TOP + TABLE_ROW * (rows as f64 - 1.0) + 14.0;
        }
        let h = self.height.map_or(ph, |h| finite_or(h, ph));
        // The plot is at least 40 px high, and as high as the side column's legend (and a
        // 30 px colour bar below it): the legend never reaches into the next panel.
        let legend = self.legend_size().map_or(0.0, |(_, h)| h);
        let side = match self.has_cbar() {
            true => legend + 14.0 * f64::from(legend > 0.0) + 30.0,
            false => legend,
        };
        let h = h.max(self.margin_top() + self.margin_bottom() + side.max(40.0));
        h + self.bar_labels(plot_w).1
    }

    /// Whether bar labels are rotated, and the extra room below the plot they then need.
    fn bar_labels(&self, plot_w: f64) -> (bool, f64) {
        let longest = self.bars.iter().map(|b| b.label.chars().count()).max();
        let longest = longest.unwrap_or(0) as f64;
        let slot = plot_w / self.bars.len().max(1) as f64;
        let rotate = longest * CHAR_W > 0.95 * slot;
        let extra = (longest * 4.0 - 8.0).clamp(0.0, 120.0);
        (rotate, if rotate { extra } else { 0.0 })
    }

    /// The legend's entries: named series (a line sample in their colour and dash), named
    /// point sets (their marker; the colour map's middle for valued sets), the bands.
    fn legend_entries(&self) -> Vec<(&str, Key)> {
        let mut entries = Vec::new();
        for (i, s) in self.series.iter().enumerate() {
            let (colour, dash) = series_style(i);
            let dash = s.dash.map_or(dash, |d| DASHES[d % DASHES.len()]);
            let colour = s.colour.clone().unwrap_or(colour.to_string());
            let width = s.width.map_or(2.0, |w| finite_or(w, 2.0).clamp(2.0, 4.0));
            let key = Key::Line {
                colour,
                dash,
                width,
            };
            entries.push((s.name.as_str(), key));
        }
        for (j, p) in self.points.iter().enumerate() {
            let colour = match p.value {
                Some(_) => colormap(0.5),
                None => PALETTE[(self.series.len() + j) % PALETTE.len()].to_string(),
            };
            let marker = p.marker;
            entries.push((p.name.as_str(), Key::Marker { colour, marker }));
        }
        if !self.bands.is_empty() {
            entries.push((self.bands_name.as_str(), Key::Band));
        }
        entries.retain(|e| !e.0.is_empty());
        entries
    }

    /// Width and height of the legend box, None without entries.
    fn legend_size(&self) -> Option<(f64, f64)> {
        if !self.is_xy() {
            return None;
        }
        let entries = self.legend_entries();
        let longest = entries.iter().map(|e| e.0.chars().count()).max()?;
        let bh = entries.len() as f64 * LEGEND_ROW + 8.0;
        Some((longest as f64 * CHAR_W + 46.0, bh))
    }

    /// Width this panel needs in the side column (gap included), 0 when it needs none.
    fn side_width(&self) -> f64 {
        if !self.is_xy() {
            return 0.0;
        }
        let legend = self.legend_size().map_or(0.0, |(w, _)| w);
        let cbar = if self.has_cbar() { CBAR_ROOM } else { 0.0 };
        match legend.max(cbar) {
            0.0 => 0.0,
            w => SIDE_GAP + w,
        }
    }

    fn y_ok(&self, y: f64) -> bool {
        y.is_finite() && (!self.log_y || y > 0.0)
    }

    fn render(&self, o: &mut String, idx: usize, top: f64, widths: (f64, f64), slot: f64) {
        let (width, plot_w) = widths;
        o.push_str("<g class=\"panel\">\n");
        text(o, MARGIN_LEFT, top + 18.0, PANEL_TITLE, &self.title);
        if self.is_table() {
            self.render_table(o, top, width);
            o.push_str("</g>\n");
            return;
        }
        let extra = self.bar_labels(plot_w).1;
        let (mt, mb) = (self.margin_top(), self.margin_bottom());
        let r = Rect {
            x: MARGIN_LEFT,
            y: top + mt,
            w: plot_w,
            h: slot - extra - mt - mb,
        };
        let (cx, cy) = (r.x + r.w / 2.0, r.y + r.h / 2.0);
        text(o, cx, r.y + r.h + 36.0 + extra, MID12, &self.x_label);
        rotated(o, r.x - 62.0, cy, -90, MID12, &self.y_label);
        let drawn = match self.bars.is_empty() {
            true => self.render_xy(o, idx, r),
            false => self.render_bars(o, r),
        };
        if drawn.is_none() {
            text(o, cx, cy, NOTE, "no data");
        }
        rect(o, r.x, r.y, r.w, r.h, FRAME);
        o.push_str("</g>\n");
    }

    /// The rows of a text panel with their style: the header (bold) and the rows, a spanning
    /// row wrapped at spaces to the figure's width (its continuation lines indented).
    fn table_rows(&self, width: f64) -> Vec<(Vec<String>, &'static str)> {
        let ncols = self
            .table
            .iter()
            .chain([&self.table_header])
            .map(Vec::len)
            .max();
        let spans = |r: &Vec<String>| r.len() == 1 && ncols.unwrap_or(0) > 1;
        let chars = ((width - MARGIN_LEFT - MARGIN_RIGHT) / CHAR_W_TABLE).max(10.0) as usize;
        let mut rows = Vec::new();
        if !self.table_header.is_empty() {
            rows.push((self.table_header.clone(), TABLE_HEAD));
        }
        for r in &self.table {
            match r.as_slice() {
                [cell] if spans(r) || cell.chars().count() > chars => {
                    let lines = wrap(cell, chars);
                    rows.extend(lines.into_iter().map(|l| (vec![l], TABLE_CELL)));
                }
                _ => rows.push((r.clone(), TABLE_CELL)),
            }
        }
        rows
    }

    /// The table below the title, each column as wide as its longest cell; a row of one cell
    /// (when others have more) spans the columns.
    fn render_table(&self, o: &mut String, top: f64, width: f64) {
        let rows = self.table_rows(width);
        let ncols = rows.iter().map(|(r, _)| r.len()).max().unwrap_or(0);
        let mut xs = vec![MARGIN_LEFT];
        for c in 0..ncols {
            let cells = rows.iter().filter(|(r, _)| r.len() > 1 || ncols == 1);
            let cells = cells.filter_map(|(r, _)| r.get(c));
            let chars = cells.map(|s| s.chars().count()).max().unwrap_or(0);
            xs.push(xs[c] + chars as f64 * CHAR_W_TABLE + 18.0);
        }
        for (k, (row, style)) in rows.iter().enumerate() {
            let y = top + TABLE_TOP + TABLE_ROW * k as f64;
            for (c, cell) in row.iter().enumerate() {
                // XML drops leading spaces: a wrapped line's indent is a shift instead.
                let (cell, dx) = match cell.strip_prefix("  ") {
                    Some(rest) => (rest, 2.0 * CHAR_W_TABLE),
                    None => (cell.as_str(), 0.0),
                };
                text(o, xs[c] + dx, y, style, cell);
            }
        }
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
        let mut xa = Axis::linear(x0, x1);
        let mut ya = match self.log_y {
            true => Axis::log(y0, y1),
            false => Axis::linear(y0, y1),
        };
        // Markers keep clear of the frame: a margin of the largest marker plus 2 px.
        let extent = self.points.iter().filter(|p| !p.x.is_empty());
        if let Some(e) = extent.map(|p| p.marker.extent()).reduce(f64::max) {
            xa = xa.with_margin(x0, x1, (e + 2.0) / r.w);
            ya = ya.with_margin(y0, y1, (e + 2.0) / r.h);
        }
        grid(o, r, Some(&xa), &ya);
        let px = |x: f64| r.x + xa.frac(x) * r.w;
        let py = |y: f64| r.y + r.h - ya.frac(y) * r.h;
        for (a, c, label) in bands {
            let (a, c) = (px(a), px(c));
            rect(o, a, r.y, c - a, r.h, BAND);
            text(o, (a + c) / 2.0, r.y - 3.0, BAND_TEXT, label);
        }
        for (i, s) in self.series.iter().enumerate() {
            let (colour, dash) = series_style(i);
            let dash = s.dash.map_or(dash, |d| DASHES[d % DASHES.len()]);
            let colour = s.colour.as_deref().unwrap_or(colour);
            let dash = match dash {
                "" => String::new(),
                d => format!(r#" stroke-dasharray="{d}""#),
            };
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
                    r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="{}"{dash}/>"#,
                    coords.join(" "),
                    num(s.width.map_or(1.5, |w| finite_or(w, 1.5).clamp(0.2, 8.0)))
                );
            }
        }
        let valued = self.points.iter().filter_map(|p| p.value.as_ref());
        let vrange = span(valued.flatten().copied().filter(|v| v.is_finite()));
        for (j, p) in self.points.iter().enumerate() {
            let base = PALETTE[(self.series.len() + j) % PALETTE.len()];
            let class = format!("marker set{j}");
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
                p.marker.draw(o, px(x), py(y), &fill, &class);
            }
        }
        let side_x = r.x + r.w + SIDE_GAP;
        let mut cbar_top = r.y;
        if let Some((bw, bh)) = self.legend_size() {
            self.legend(o, side_x, r.y, bw, bh);
            cbar_top += bh + 14.0;
        }
        if let (true, Some(range)) = (self.has_cbar(), vrange) {
            let first = self.points.iter().find(|p| p.value.is_some());
            let label = first.map_or("", |p| &p.value_label);
            let (y0, y1) = (cbar_top.min(r.y + r.h - 30.0), r.y + r.h);
            colour_bar(o, idx, side_x, (y0, y1), range, label);
        }
        Some(())
    }

    /// The legend box at `(bx, by)` in the side column, outside the plot area.
    fn legend(&self, o: &mut String, bx: f64, by: f64, bw: f64, bh: f64) {
        rect(o, bx, by, bw, bh, LEGEND_BOX);
        for (k, (name, key)) in self.legend_entries().iter().enumerate() {
            let y = by + 4.0 + LEGEND_ROW * (k as f64 + 0.5);
            match key {
                Key::Line {
                    colour,
                    dash,
                    width,
                } => {
                    let dash = match *dash {
                        "" => String::new(),
                        d => format!(r#" stroke-dasharray="{d}""#),
                    };
                    let style = format!("stroke=\"{colour}\" stroke-width=\"{width}\"{dash}");
                    line(o, bx + 6.0, y, bx + 34.0, y, &style);
                }
                Key::Marker { colour, marker } => marker.draw(o, bx + 20.0, y, colour, "key"),
                Key::Band => rect(o, bx + 8.0, y - 5.0, 24.0, 10.0, BAND),
            }
            text(o, bx + 40.0, y + 4.0, r#"font-size="11""#, name);
        }
    }

    /// The bar chart with value labels; None when no bar has a drawable value.
    fn render_bars(&self, o: &mut String, r: Rect) -> Option<()> {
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
        let rotate = self.bar_labels(r.w).0;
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

/// `s` in lines of at most `chars` characters, broken at spaces (a longer word is cut), the
/// lines after the first indented by two spaces.
fn wrap(s: &str, chars: usize) -> Vec<String> {
    let chars = chars.max(4);
    let mut lines = Vec::new();
    let (mut cur, mut empty) = (String::new(), true);
    for word in s.split(' ') {
        if !empty && cur.chars().count() + 1 + word.chars().count() > chars {
            lines.push(std::mem::replace(&mut cur, "  ".to_string()));
            empty = true;
        }
        if !empty {
            cur.push(' ');
        }
        cur.push_str(word);
        empty = false;
        while cur.chars().count() > chars {
            lines.push(cur.chars().take(chars).collect());
            cur = format!("  {}", cur.chars().skip(chars).collect::<String>());
        }
    }
    lines.push(cur);
    lines
}

/// Colour and dash pattern of series `i`.
fn series_style(i: usize) -> (&'static str, &'static str) {
    (PALETTE[i % PALETTE.len()], DASHES[i % DASHES.len()])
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

    /// The axis over the data `[d0, d1]` widened by `frac` of its length on each side (so
    /// that data lies at least `frac` of the plot's size inside the frame), instead of
    /// rounded out to whole ticks; the ticks outside the new range go. A constant range
    /// keeps the tick-rounded axis, which has the data in its middle.
    fn with_margin(self, d0: f64, d1: f64, frac: f64) -> Axis {
        let t = |v: f64| if self.log { v.log10() } else { v };
        let (t0, t1) = (t(d0), t(d1));
        let frac = frac.clamp(0.0, 0.4);
        if t1 <= t0 || !(t1 - t0).is_finite() {
            return self;
        }
        let u = (t1 - t0) * frac / (1.0 - 2.0 * frac);
        let (lo, hi) = (t0 - u, t1 + u);
        let ticks = self
            .ticks
            .into_iter()
            .filter(|(v, _)| (lo..=hi).contains(&t(*v)))
            .collect();
        Axis {
            lo,
            hi,
            log: self.log,
            ticks,
        }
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
    // On a short axis whose labels would crowd (less than 16 px apart), every other tick is
    // labelled, 0 among them where it is a tick.
    let ys: Vec<f64> = ya
        .ticks
        .iter()
        .map(|(v, _)| bottom - ya.frac(*v) * r.h)
        .collect();
    let crowded = ys.windows(2).any(|w| (w[0] - w[1]).abs() < 16.0);
    let zero = ya.ticks.iter().position(|(v, _)| *v == 0.0).unwrap_or(0);
    for (k, ((_, label), y)) in ya.ticks.iter().zip(ys).enumerate() {
        line(o, r.x, y, r.x + r.w, y, GRID);
        line(o, r.x - 4.0, y, r.x, y, TICK);
        if !crowded || k % 2 == zero % 2 {
            text(o, r.x - 6.0, y + 3.5, END10, label);
        }
    }
    for (v, label) in xa.iter().flat_map(|a| &a.ticks) {
        let x = r.x + xa.map_or(0.0, |a| a.frac(*v)) * r.w;
        line(o, x, r.y, x, bottom, GRID);
        line(o, x, bottom, x, bottom + 4.0, TICK);
        text(o, x, bottom + 16.0, MID10, label);
    }
}

/// A vertical colour bar at `x` from `y0` to `y1`, min at the bottom and max at the top.
fn colour_bar(
    o: &mut String,
    idx: usize,
    x: f64,
    (y0, y1): (f64, f64),
    range: (f64, f64),
    label: &str,
) {
    let ((lo, hi), n) = (range, COLORMAP_STOPS.len() - 1);
    let grad = r#"x1="0" y1="1" x2="0" y2="0""#;
    let _ = writeln!(o, r#"<defs><linearGradient id="cmap{idx}" {grad}>"#);
    for i in 0..=n {
        let (off, c) = (100 * i / n, colormap(i as f64 / n as f64));
        let _ = writeln!(o, r#"<stop offset="{off}%" stop-color="{c}"/>"#);
    }
    o.push_str("</linearGradient></defs>\n");
    let fill = format!(r##"class="cbar" fill="url(#cmap{idx})" stroke="#888""##);
    rect(o, x, y0, 12.0, y1 - y0, &fill);
    text(o, x + 16.0, y0 + 9.0, SMALL, &fmt_value(hi));
    text(o, x + 16.0, y1, SMALL, &fmt_value(lo));
    rotated(o, x + 70.0, (y0 + y1) / 2.0, 90, MID12, label);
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
        p.series.push(Series::new("predicted", t.clone(), sin(0.9)));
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
            ..Points::default()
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

    /// The value of attribute `name` in one tag's text.
    fn attr(tag: &str, name: &str) -> Option<String> {
        let key = format!(" {name}=\"");
        let start = tag.find(&key)? + key.len();
        Some(tag[start..start + tag[start..].find('"')?].to_string())
    }

    fn attr_f(tag: &str, name: &str) -> f64 {
        attr(tag, name).and_then(|v| v.parse().ok()).expect(name)
    }

    /// The tags (text between `<` and `>`) of every panel group, per panel.
    fn panel_tags(svg: &str) -> Vec<Vec<&str>> {
        let groups = svg.split("<g class=\"panel\">").skip(1);
        let groups = groups.map(|g| &g[..g.find("</g>").expect("closed group")]);
        fn tags(g: &str) -> Vec<&str> {
            let tags = g.split('<').skip(1);
            tags.map(|t| &t[..t.find('>').unwrap()]).collect()
        }
        groups.map(tags).collect()
    }

    /// A box `[x0, x1] x [y0, y1]` in px.
    #[derive(Debug, Clone, Copy)]
    struct Px {
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
    }

    impl Px {
        fn of_rect(tag: &str) -> Px {
            let (x, y) = (attr_f(tag, "x"), attr_f(tag, "y"));
            let (w, h) = (attr_f(tag, "width"), attr_f(tag, "height"));
            Px {
                x0: x,
                y0: y,
                x1: x + w,
                y1: y + h,
            }
        }
        fn around(x: f64, y: f64, r: f64) -> Px {
            let (x0, y0, x1, y1) = (x - r, y - r, x + r, y + r);
            Px { x0, y0, x1, y1 }
        }
        fn intersects(&self, o: &Px) -> bool {
            self.x0 <= o.x1 && o.x0 <= self.x1 && self.y0 <= o.y1 && o.y0 <= self.y1
        }
        /// `o` lies inside this box with at least `gap` px to spare on every side.
        fn holds(&self, o: &Px, gap: f64) -> bool {
            o.x0 >= self.x0 + gap
                && o.x1 <= self.x1 - gap
                && o.y0 >= self.y0 + gap
                && o.y1 <= self.y1 - gap
        }
    }

    fn coords(list: &str) -> Vec<(f64, f64)> {
        list.split(' ')
            .map(|p| {
                let (x, y) = p.split_once(',').expect("x,y");
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }

    /// What a panel drew in pixel space: its frame, its legend box, every polyline vertex,
    /// and the bounding box of every data marker (circles and diamonds drawn with the data,
    /// not the legend's sample markers).
    struct Drawn {
        frame: Px,
        legend: Option<Px>,
        vertices: Vec<(f64, f64)>,
        markers: Vec<(Px, String)>,
    }

    fn drawn(tags: &[&str]) -> Drawn {
        let frame = tags.iter().find(|t| t.contains("class=\"frame\"")).unwrap();
        let legend = tags.iter().find(|t| t.contains("class=\"legend\""));
        let mut d = Drawn {
            frame: Px::of_rect(frame),
            legend: legend.map(|t| Px::of_rect(t)),
            vertices: Vec::new(),
            markers: Vec::new(),
        };
        for t in tags {
            let class = attr(t, "class").unwrap_or_default();
            let fill = attr(t, "fill").unwrap_or_default();
            if t.starts_with("polyline") {
                d.vertices.extend(coords(&attr(t, "points").unwrap()));
            } else if t.starts_with("circle") && class != "key" {
                let r = attr_f(t, "r")
                    + attr(t, "stroke-width").map_or(0.0, |w| w.parse::<f64>().unwrap() / 2.0);
                d.markers
                    .push((Px::around(attr_f(t, "cx"), attr_f(t, "cy"), r), fill));
            } else if t.starts_with("polygon") && class.starts_with("marker") {
                let pts = coords(&attr(t, "points").unwrap());
                let half = attr_f(t, "stroke-width") / 2.0;
                let (xs, ys): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
                let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min) - half;
                let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max) + half;
                let b = Px {
                    x0: lo(&xs),
                    y0: lo(&ys),
                    x1: hi(&xs),
                    y1: hi(&ys),
                };
                d.markers.push((b, fill));
            }
        }
        d
    }

    /// Panels whose data fill the whole plot area, the top-right corner included (where a
    /// legend used to sit): lines, a scatter with a colour bar and outlined markers, bands.
    fn crowded_figure() -> Figure {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.005).collect();
        let mut fig = Figure::new("crowded");
        let mut p = Panel::new("lines", "", "q (rad)");
        for k in 0..4 {
            // Sweeps from the bottom-left to the top-right corner, and back.
            let y = t.iter().map(|&x| (x * (k + 1) as f64).sin() * x / 10.0);
            let mut s = Series::new(&format!("a long series name {k}"), t.clone(), y.collect());
            s.width = Some(1.0 + k as f64);
            p.series.push(s);
        }
        p.series
            .push(Series::new("corner", vec![9.0, 10.0], vec![1.0, 1.0]));
        p.bands.push(Band::new(8.0, 9.5, "#1"));
        p.bands_name = "worst windows".into();
        fig.panels.push(p);
        let mut s = Panel::new("scatter", "x", "y");
        let grid: Vec<(f64, f64)> = (0..=10)
            .flat_map(|i| (0..=10).map(move |j| (i as f64 / 10.0, j as f64)))
            .collect();
        s.points.push(Points {
            name: "trials".into(),
            x: grid.iter().map(|g| g.0).collect(),
            y: grid.iter().map(|g| g.1).collect(),
            value: Some(grid.iter().map(|g| g.0 * g.1).collect()),
            value_label: "p0".into(),
            marker: Marker::Circle,
        });
        s.points.push(Points {
            name: "front".into(),
            x: vec![0.0, 1.0, 0.5],
            y: vec![10.0, 0.0, 5.0],
            value: Some(vec![0.0, 10.0, 2.5]),
            value_label: "p0".into(),
            marker: Marker::Diamond,
        });
        fig.panels.push(s);
        let mut l = Panel::new("log scatter", "x", "y");
        l.log_y = true;
        l.points.push(Points {
            name: "set".into(),
            x: vec![-5.0, 0.0, 5.0],
            y: vec![1e-3, 1.0, 1e3],
            ..Points::default()
        });
        fig.panels.push(l);
        fig
    }

    #[test]
    fn legends_never_cover_data() {
        let mut figures = vec![crowded_figure(), full_figure()];
        let mut narrow = crowded_figure();
        narrow.width = 300.0;
        figures.push(narrow);
        let mut checked = 0;
        for fig in figures {
            let svg = fig.to_svg();
            for tags in panel_tags(&svg) {
                let d = drawn(&tags);
                let Some(legend) = d.legend else { continue };
                assert!(!legend.intersects(&d.frame), "{legend:?} on {:?}", d.frame);
                for &(x, y) in &d.vertices {
                    assert!(!legend.intersects(&Px::around(x, y, 0.0)), "vertex {x},{y}");
                }
                for (m, _) in &d.markers {
                    assert!(!legend.intersects(m), "marker {m:?} under {legend:?}");
                }
                checked += d.vertices.len() + d.markers.len();
            }
        }
        assert!(checked > 1000, "{checked} points checked");
        // A short panel with a long legend grows to hold it: the legend ends above the frame's
        // bottom, so it never reaches the panel below.
        let mut fig = Figure::new("");
        let mut p = Panel::new("many", "", "");
        p.height = Some(80.0);
        for k in 0..10 {
            let y = vec![k as f64, k as f64 + 1.0];
            p.series
                .push(Series::new(&format!("s{k}"), vec![0.0, 1.0], y));
        }
        fig.panels.push(p);
        fig.panels.push(Panel::new("next", "x", "y"));
        let d = drawn(&panel_tags(&fig.to_svg())[0]);
        assert!(
            d.legend.unwrap().y1 <= d.frame.y1,
            "{:?} {:?}",
            d.legend,
            d.frame
        );
        // Every panel's frame starts and ends at the same x: stacked time axes line up.
        let svg = crowded_figure().to_svg();
        let frames: Vec<Px> = panel_tags(&svg).iter().map(|t| drawn(t).frame).collect();
        assert!(frames
            .windows(2)
            .all(|w| w[0].x0 == w[1].x0 && w[0].x1 == w[1].x1));
    }

    #[test]
    fn markers_lie_wholly_inside_the_plot_area() {
        let mut fig = crowded_figure();
        // Also a single point and a constant coordinate.
        let mut one = Panel::new("one point", "x", "y");
        one.points.push(Points {
            name: "p".into(),
            x: vec![3.0],
            y: vec![0.0],
            marker: Marker::Diamond,
            ..Points::default()
        });
        fig.panels.push(one);
        let svg = fig.to_svg();
        let mut n = 0;
        for tags in panel_tags(&svg) {
            let d = drawn(&tags);
            for (m, _) in &d.markers {
                assert!(d.frame.holds(m, 1.0), "{m:?} not inside {:?}", d.frame);
                n += 1;
            }
        }
        assert_eq!(n, 121 + 3 + 3 + 1);
        // Without markers, lines keep their tick-rounded axes: the first x tick (t = 0, the
        // first sample) is at the frame's left edge.
        let tags = &panel_tags(&svg)[0];
        let left = drawn(tags).frame.x0;
        let ticks = tags
            .iter()
            .filter(|t| t.starts_with("text") && t.contains("middle"));
        assert!(ticks.map(|t| attr_f(t, "x")).any(|x| x == left));
    }

    /// The outlined markers of a set keep the colour map's colour for their value (the front
    /// is marked by shape, not by recolouring), on the scale of every valued set.
    #[test]
    fn outlined_markers_keep_their_value_colour() {
        let svg = crowded_figure().to_svg();
        let fills: Vec<String> = svg
            .lines()
            .filter(|l| l.starts_with("<polygon class=\"marker set1\""))
            .map(|l| attr(l, "fill").unwrap())
            .collect();
        // Values 0, 10, 2.5 on the shared range [0, 10].
        assert_eq!(fills, [colormap(0.0), colormap(1.0), colormap(0.25)]);
        assert!(svg.contains(r##"stroke="#111""##));
        // The legend shows both shapes.
        assert!(svg.contains("<polygon class=\"key\""));
    }

    #[test]
    fn series_differ_by_dash_pattern_as_well_as_colour() {
        let svg = crowded_figure().to_svg();
        let tags = &panel_tags(&svg)[0];
        let style = |t: &&&str| {
            let dash = attr(t, "stroke-dasharray").unwrap_or_default();
            (attr(t, "stroke").unwrap(), dash)
        };
        let lines: Vec<(String, String)> = tags
            .iter()
            .filter(|t| t.starts_with("polyline"))
            .map(|t| style(&t))
            .collect();
        assert_eq!(lines.len(), 5);
        let mut dashes: Vec<&String> = lines.iter().map(|l| &l.1).collect();
        dashes.truncate(4);
        dashes.dedup();
        assert_eq!(dashes.len(), 4, "{lines:?}");
        // The legend's samples show the same colour and dash as their lines.
        let samples: Vec<(String, String)> = tags
            .iter()
            .filter(|t| {
                t.starts_with("line") && t.contains("stroke-width") && !t.contains("e5e5e5")
            })
            .filter(|t| attr(t, "stroke") != Some("#333".into()))
            .map(|t| style(&t))
            .collect();
        assert_eq!(samples, lines);
        let widths: Vec<String> = tags
            .iter()
            .filter(|t| t.starts_with("polyline"))
            .map(|t| attr(t, "stroke-width").unwrap())
            .collect();
        assert_eq!(widths, ["1", "2", "3", "4", "1.5"]);
    }

    #[test]
    fn a_table_panel_aligns_its_columns() {
        let mut fig = Figure::new("");
        let mut t = Panel::new("effects", "", "");
        t.table_header = vec!["rank".into(), "effect".into(), "p".into()];
        t.table
            .push(vec!["1.".into(), "friction".into(), "0.005".into()]);
        t.table.push(vec![
            "2.".into(),
            "a much longer name".into(),
            "0.010".into(),
        ]);
        t.table
            .push(vec!["one cell that spans every column of the table".into()]);
        fig.panels.push(t);
        fig.panels.push(Panel::new("after", "x", "y"));
        let svg = fig.to_svg();
        let x_of = |s: &str| {
            let line = svg
                .lines()
                .find(|l| l.ends_with(&format!(">{s}</text>")))
                .expect(s);
            attr_f(line, "x")
        };
        assert_eq!(x_of("rank"), x_of("1."));
        assert_eq!(
            x_of("rank"),
            x_of("one cell that spans every column of the table")
        );
        assert_eq!(x_of("effect"), x_of("friction"));
        assert_eq!(x_of("p"), x_of("0.005"));
        // The second column is as wide as its longest cell, not the spanning row.
        let w = x_of("p") - x_of("effect");
        assert!(
            w > 18.0 * CHAR_W_TABLE && w < 19.0 * CHAR_W_TABLE + 20.0,
            "{w}"
        );
        assert!(x_of("effect") - x_of("rank") < 10.0 * CHAR_W_TABLE);
        let head = svg.lines().find(|l| l.ends_with(">rank</text>")).unwrap();
        assert!(head.contains("font-weight=\"bold\""));
        // A text panel has no axes; the next panel starts below its last row.
        let frames: Vec<Px> = panel_tags(&svg)
            .iter()
            .filter_map(|t| {
                t.iter()
                    .find(|t| t.contains("class=\"frame\""))
                    .map(|t| Px::of_rect(t))
            })
            .collect();
        assert_eq!(frames.len(), 1);
        let last = svg.lines().find(|l| l.contains(">one cell")).unwrap();
        assert!(frames[0].y0 > attr_f(last, "y") + 20.0);
    }

    #[test]
    fn long_rows_wrap_at_spaces_within_the_figure() {
        let words = "pam fit-gp train.parquet --features 'q[t..t-2], p[t]' --select kmeans";
        let long = format!("add the first: {words} {words} {words}");
        let lines = wrap(&long, 60);
        assert!(lines.len() >= 3 && lines.iter().all(|l| l.chars().count() <= 60));
        assert!(lines[1..]
            .iter()
            .all(|l| l.starts_with("  ") && !l.starts_with("   ")));
        let back: Vec<&str> = lines.iter().map(|l| l.trim()).collect();
        assert_eq!(back.join(" "), long, "nothing lost");
        assert_eq!(wrap("short", 60), ["short"]);
        let cut = wrap(&"x".repeat(25), 10);
        assert_eq!(
            cut,
            [
                "x".repeat(10),
                format!("  {}", "x".repeat(8)),
                format!("  {}", "x".repeat(7))
            ]
        );
        // In a figure: every line of the row fits the width, and the panel grows with them.
        let mut fig = Figure::new("");
        let mut t = Panel::new("effects", "", "");
        t.table.push(vec![long.clone()]);
        fig.panels.push(t);
        let one = Figure {
            panels: vec![Panel {
                table: vec![vec!["short".into()]],
                ..Panel::default()
            }],
            ..fig.clone()
        };
        let svg = fig.to_svg();
        let rows: Vec<&str> = svg
            .lines()
            .filter(|l| l.contains(r#"font-size="12">"#))
            .collect();
        assert_eq!(
            rows.len(),
            wrap(&long, ((900.0 - 92.0) / CHAR_W_TABLE) as usize).len()
        );
        for r in &rows {
            let text = &r[r.find('>').unwrap() + 1..r.len() - 7];
            assert!(
                attr_f(r, "x") + text.chars().count() as f64 * CHAR_W_TABLE <= 900.0 - 16.0,
                "{r}"
            );
        }
        let height = |svg: &str| attr_f(svg.lines().nth(1).unwrap(), "height");
        let extra = height(&svg) - height(&one.to_svg());
        assert_eq!(extra, TABLE_ROW * (rows.len() - 1) as f64);
    }

    #[test]
    fn a_short_axis_labels_every_other_tick() {
        let mut fig = Figure::new("");
        let x: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 0.006 * (v * 0.3).sin()).collect();
        let mut p = Panel::new("short", "t", "e");
        p.height = Some(120.0);
        p.series.push(Series::new("", x.clone(), y.clone()));
        fig.panels.push(p);
        let mut tall = Panel::new("tall", "t", "e");
        tall.series.push(Series::new("", x, y));
        tall.height = Some(400.0);
        fig.panels.push(tall);
        let svg = fig.to_svg();
        let labels = |tags: &Vec<&str>| {
            tags.iter()
                .filter(|t| t.contains("text-anchor=\"end\""))
                .count()
        };
        let ticks = |tags: &Vec<&str>| {
            tags.iter()
                .filter(|t| t.contains(r##"stroke="#e5e5e5""##))
                .count()
        };
        let panels = panel_tags(&svg);
        let (short, tall) = (&panels[0], &panels[1]);
        // Both axes have the same ticks (grid lines, x and y), the short one half the labels.
        assert_eq!(ticks(short), ticks(tall));
        let n = labels(tall);
        assert!(n >= 5, "{n}");
        let m = labels(short);
        assert!(m == n / 2 || m == n.div_ceil(2), "{m} of {n}");
        // 0 is among the labels kept.
        let group = svg.split("<g class=\"panel\">").nth(1).unwrap();
        assert!(group.contains(r#"text-anchor="end" font-size="10">0</text>"#));
    }
}
