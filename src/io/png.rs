//! PNG maps of particle fields: each particle drawn at its position with its own size, one panel
//! per field side by side, a fixed colour scale with a labelled colour bar.
//!
//! Drawing and PNG encoding use plotters' bitmap backend; text uses the 8x8 bitmap glyphs of the
//! `font8x8` crate, so nothing depends on system fonts.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use crate::error::{Error, Result};

/// One panel: a title and a field on particles.
#[derive(Debug, Clone, Copy)]
pub struct Panel<'a> {
    /// Text above the panel.
    pub title: &'a str,
    /// Particle x coordinates.
    pub x: &'a [f64],
    /// Particle y coordinates.
    pub y: &'a [f64],
    /// Particle spacings (each particle is drawn as a square of side 1.4 d, centred on it).
    pub spacing: &'a [f64],
    /// The values to colour.
    pub values: &'a [f64],
}

/// The x and y coordinates of a particle set for a [`Panel`]: PNG maps draw the plane, so a
/// 3-D set is refused with [`Error::Unsupported`] (write VTK for ParaView instead).
pub fn panel_coordinates<S: crate::space::Space>(
    set: &crate::particles::ParticleSet<S>,
) -> Result<(&[f64], &[f64])> {
    if S::D != 2 {
        return Err(Error::Unsupported(format!(
            "PNG maps of a {} particle set (PNG maps draw the plane: write VTK files for \
             ParaView instead)",
            S::NAME
        )));
    }
    Ok((set.coord(0), set.coord(1)))
}

/// The colour map of a picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColourMap {
    /// Blue - light grey - red, for signed fields (pressure, errors with sign).
    Diverging,
    /// Viridis, for magnitudes (|error|).
    Sequential,
}

/// A fixed colour scale: values outside [min, max] take the end colours.
#[derive(Debug, Clone, PartialEq)]
pub struct ColourScale {
    /// The colour map.
    pub map: ColourMap,
    /// Value of the lowest colour.
    pub min: f64,
    /// Value of the highest colour.
    pub max: f64,
    /// Label of the colour bar (for example `"p [Pa]"`).
    pub label: String,
}

impl ColourScale {
    fn colour(&self, value: f64) -> RGBColor {
        let t = ((value - self.min) / (self.max - self.min)).clamp(0.0, 1.0);
        match self.map {
            ColourMap::Sequential => ViridisRGB::get_color(t),
            ColourMap::Diverging => {
                // Moreland's cool-warm end points with a light grey centre.
                let (a, m, b) = (
                    [59.0, 76.0, 192.0],
                    [221.0, 221.0, 221.0],
                    [180.0, 4.0, 38.0],
                );
                let (from, to, s) = if t < 0.5 {
                    (a, m, 2.0 * t)
                } else {
                    (m, b, 2.0 * t - 1.0)
                };
                let c = |k: usize| (from[k] + (to[k] - from[k]) * s).round() as u8;
                RGBColor(c(0), c(1), c(2))
            }
        }
    }
}

const MARGIN: i32 = 16;
const TITLE: i32 = 28;
const BAR_WIDTH: i32 = 18;
const TEXT_SCALE: i32 = 2;
/// Side of a particle's square in units of its spacing: a little over 1, so that a deformed
/// lattice still covers the plane.
const COVER: f64 = 1.4;

/// The bounding box (lower and upper corners) of every panel's particles, after checking the
/// panels, the scale and the size.
fn checked_extent(
    panels: &[Panel<'_>],
    scale: &ColourScale,
    panel_px: u32,
) -> Result<([f64; 2], [f64; 2])> {
    let invalid = |m: String| Err(Error::InvalidArgument(m));
    if panels.is_empty() {
        return invalid("a picture needs at least one panel".into());
    }
    if !(scale.min.is_finite() && scale.max.is_finite() && scale.max > scale.min) {
        return invalid(format!(
            "colour scale [{}, {}] must be finite and increasing",
            scale.min, scale.max
        ));
    }
    if !(64..=4096).contains(&panel_px) {
        return invalid(format!("panel size {panel_px} px must lie in [64, 4096]"));
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in panels {
        let n = p.values.len();
        if p.x.len() != n || p.y.len() != n || p.spacing.len() != n || n == 0 {
            return invalid(format!(
                "panel \"{}\": x, y, spacing and values must have one equal, non-zero length",
                p.title
            ));
        }
        for i in 0..n {
            let (x, y, d) = (p.x[i], p.y[i], p.spacing[i]);
            if !(x.is_finite()
                && y.is_finite()
                && d.is_finite()
                && d > 0.0
                && p.values[i].is_finite())
            {
                return invalid(format!(
                    "panel \"{}\": particle {i} has a non-finite value or bad spacing",
                    p.title
                ));
            }
            lo = [lo[0].min(x - 0.5 * d), lo[1].min(y - 0.5 * d)];
            hi = [hi[0].max(x + 0.5 * d), hi[1].max(y + 0.5 * d)];
        }
    }
    Ok((lo, hi))
}

/// Where a picture's parts go, in pixels.
struct PictureLayout {
    side: i32,
    width: i32,
    height: i32,
    lo: [f64; 2],
    px_per_unit: f64,
}

/// Draws one panel (title, frame, particles) with its left edge at `x0`.
fn draw_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel<'_>,
    x0: i32,
    at: &PictureLayout,
    scale: &ColourScale,
) -> std::result::Result<(), String> {
    let (side, lo) = (at.side, at.lo);
    let y0 = MARGIN + TITLE;
    draw_text(root, p.title, x0, MARGIN, &BLACK)?;
    root.draw(&Rectangle::new(
        [(x0 - 1, y0 - 1), (x0 + side, y0 + side)],
        BLACK.stroke_width(1),
    ))
    .map_err(|e| e.to_string())?;
    // Draw in the panel's own clipped area, in its local pixel coordinates.
    let area = root.clone().shrink((x0, y0), (side as u32, side as u32));
    let px = |x: f64| (x - lo[0]) * at.px_per_unit;
    let py = |y: f64| f64::from(side) - (y - lo[1]) * at.px_per_unit;
    for i in 0..p.values.len() {
        let half = 0.5 * COVER * p.spacing[i];
        let a = (
            px(p.x[i] - half).floor() as i32,
            py(p.y[i] + half).floor() as i32,
        );
        let b = (
            (px(p.x[i] + half).ceil() as i32).max(a.0 + 1),
            (py(p.y[i] - half).ceil() as i32).max(a.1 + 1),
        );
        area.draw(&Rectangle::new([a, b], scale.colour(p.values[i]).filled()))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Draws the colour bar with its label and five labelled ticks, its left edge at `bx`.
fn draw_colour_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    scale: &ColourScale,
    bx: i32,
    side: i32,
) -> std::result::Result<(), String> {
    let (by0, by1) = (MARGIN + TITLE, MARGIN + TITLE + side);
    draw_text(root, &scale.label, bx, MARGIN, &BLACK)?;
    for yp in by0..by1 {
        let t = f64::from(by1 - 1 - yp) / f64::from(by1 - by0 - 1);
        let c = scale.colour(scale.min + t * (scale.max - scale.min));
        root.draw(&Rectangle::new(
            [(bx, yp), (bx + BAR_WIDTH, yp + 1)],
            c.filled(),
        ))
        .map_err(|e| e.to_string())?;
    }
    for k in 0..5 {
        let t = f64::from(k) / 4.0;
        let yp = by1 - 1 - (t * f64::from(by1 - by0 - 1)).round() as i32;
        root.draw(&Rectangle::new(
            [(bx + BAR_WIDTH, yp), (bx + BAR_WIDTH + 5, yp + 1)],
            BLACK.filled(),
        ))
        .map_err(|e| e.to_string())?;
        let label = format_tick(scale.min + t * (scale.max - scale.min));
        draw_text(
            root,
            &label,
            bx + BAR_WIDTH + 8,
            yp - 4 * TEXT_SCALE,
            &BLACK,
        )?;
    }
    Ok(())
}

/// Writes the panels side by side into a PNG file (atomically) and returns its size in pixels.
/// `panel_px` is the side of a panel's square drawing area.
pub fn write_panels(
    path: &Path,
    panels: &[Panel<'_>],
    scale: &ColourScale,
    panel_px: u32,
) -> Result<(u32, u32)> {
    let (lo, hi) = checked_extent(panels, scale, panel_px)?;
    let side = panel_px as i32;
    let ticks: Vec<String> = (0..5)
        .map(|k| format_tick(scale.min + f64::from(k) / 4.0 * (scale.max - scale.min)))
        .collect();
    let glyph = 8 * TEXT_SCALE;
    let tick_width = ticks.iter().map(|t| t.len() as i32).max().unwrap_or(0) * glyph;
    let bar_area = 8 + (BAR_WIDTH + 8 + tick_width).max(scale.label.len() as i32 * glyph) + MARGIN;
    let at = PictureLayout {
        side,
        width: MARGIN + panels.len() as i32 * (side + MARGIN) + bar_area,
        height: MARGIN + TITLE + side + MARGIN,
        lo,
        px_per_unit: f64::from(side) / (hi[0] - lo[0]).max(hi[1] - lo[1]),
    };
    let file_name = path
        .file_name()
        .and_then(|f| f.to_str())
        .ok_or_else(|| Error::Io {
            path: path.display().to_string(),
            reason: "the path names no file".into(),
        })?;
    let tmp = path.with_file_name(format!(".{file_name}.tmp{}.png", std::process::id()));
    let draw_error = |e: String| Error::Io {
        path: path.display().to_string(),
        reason: format!("cannot draw or encode the PNG: {e}"),
    };
    let drawn = (|| {
        let root =
            BitMapBackend::new(&tmp, (at.width as u32, at.height as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (k, p) in panels.iter().enumerate() {
            draw_panel(&root, p, MARGIN + k as i32 * (side + MARGIN), &at, scale)?;
        }
        let bx = MARGIN + panels.len() as i32 * (side + MARGIN) + 8;
        draw_colour_bar(&root, scale, bx, side)?;
        root.present().map_err(|e| e.to_string())
    })();
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&tmp);
        return Err(draw_error(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::Io {
            path: path.display().to_string(),
            reason: format!("cannot rename into place: {e}"),
        }
    })?;
    Ok((at.width as u32, at.height as u32))
}

/// A tick label with three significant digits: plain for moderate magnitudes, scientific
/// otherwise.
fn format_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-2..1e5).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

/// Draws ASCII text with the 8x8 bitmap glyphs, scaled by `TEXT_SCALE`; other characters are
/// drawn as '?'.
fn draw_text<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    text: &str,
    x: i32,
    y: i32,
    colour: &RGBColor,
) -> std::result::Result<(), String> {
    for (k, ch) in text.chars().enumerate() {
        let code = if ch.is_ascii() {
            ch as usize
        } else {
            '?' as usize
        };
        let glyph = font8x8::legacy::BASIC_LEGACY[code];
        let gx = x + k as i32 * 8 * TEXT_SCALE;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    let px = gx + col * TEXT_SCALE;
                    let py = y + row as i32 * TEXT_SCALE;
                    root.draw(&Rectangle::new(
                        [(px, py), (px + TEXT_SCALE, py + TEXT_SCALE)],
                        colour.filled(),
                    ))
                    .map_err(|e| e.to_string())?;
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_and_colours() {
        assert_eq!(format_tick(-500.0), "-500");
        assert_eq!(format_tick(499.998), "500");
        assert_eq!(format_tick(-249.999), "-250");
        assert_eq!(format_tick(0.25), "0.25");
        assert_eq!(format_tick(12.5), "12.5");
        assert_eq!(format_tick(1.5e-4), "1.50e-4");
        let s = ColourScale {
            map: ColourMap::Diverging,
            min: -1.0,
            max: 1.0,
            label: String::new(),
        };
        assert_eq!(s.colour(-5.0), RGBColor(59, 76, 192));
        assert_eq!(s.colour(0.0), RGBColor(221, 221, 221));
        assert_eq!(s.colour(1.0), RGBColor(180, 4, 38));
    }
}
