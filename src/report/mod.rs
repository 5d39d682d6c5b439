//! Report figures: a small, dependency-free SVG plotter for the reports that `pam diagnose`
//! (measured vs predicted angles with the worst windows shaded, residual-vs-regime bars, the
//! error ladder) and `pam pareto` (L_pos vs L_vel scatter coloured by a third value) write.
//!
//! This module owns the figure model ([`Figure`] of vertically stacked [`Panel`]s holding
//! [`Series`] polylines, shaded [`Band`]s, scatter [`Points`] and categorical [`Bar`]s) and
//! its rendering to standalone SVG 1.1 text ([`Figure::to_svg`]). The SVG is written by hand:
//! nice 1-2-5 ticks, log10 axes, min/max decimation of long series per pixel column, a fixed
//! categorical palette and a viridis-like colour map. Output is deterministic (same figure,
//! same bytes). Nothing here reads or writes files; callers decide where the text goes.

pub mod svg;

pub use svg::{Band, Bar, Figure, Panel, Points, Series};
