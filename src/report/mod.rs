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
//! [`svg_to_png`] rasterises a figure with librsvg's `rsvg-convert` program, where the
//! machine has it (rather than the resvg crate stack, whose text rendering also needs the
//! system's fonts and which would add several crates to a cold build).

pub mod svg;

pub use svg::{Band, Bar, Figure, Panel, Points, Series};

/// PNG bytes of an SVG document at twice its size, rendered by `rsvg-convert` (Debian and
/// Ubuntu: package librsvg2-bin). Errors say what is missing or what the renderer said.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, String> {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new("rsvg-convert")
        .args([
            "--format",
            "png",
            "--zoom",
            "2",
            "--background-color",
            "white",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                "PNG output needs the rsvg-convert program (Debian/Ubuntu: apt install \
                 librsvg2-bin); or write the plot as .svg"
                    .to_string()
            } else {
                format!("cannot run rsvg-convert: {e}")
            }
        })?;
    // Write from another thread: a large image on stdout must not block our write.
    let mut stdin = child.stdin.take().expect("piped stdin");
    let text = svg.as_bytes().to_vec();
    let writer = std::thread::spawn(move || stdin.write_all(&text));
    let out = child
        .wait_with_output()
        .map_err(|e| format!("rsvg-convert failed: {e}"))?;
    let _ = writer.join();
    if !out.status.success() || !out.stdout.starts_with(b"\x89PNG") {
        let why = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "rsvg-convert failed: {}",
            why.lines().next().unwrap_or("no PNG written")
        ));
    }
    Ok(out.stdout)
}
