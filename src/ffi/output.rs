//! C ABI for output: VTK files and series, PNG maps.

use std::ffi::{c_char, c_int, CStr};
use std::path::PathBuf;

use super::dim::dims;
use super::handles::{self, Kind};
use super::solver::{solver_ref, MrisphSolver};
use super::{guard, input_slice, write_out, Failure};
use crate::io::vtk::{write_vtp, VtkSeries};

/// Colour map: blue - grey - red, for signed fields.
pub const MRISPH_COLOUR_MAP_DIVERGING: c_int = 0;
/// Colour map: viridis, for magnitudes.
pub const MRISPH_COLOUR_MAP_SEQUENTIAL: c_int = 1;

/// One panel of a PNG map (`mrisph_write_png`): `n` particles of the plane with interleaved
/// positions (2n values: PNG maps are 2-D only; a 3-D host passes the two coordinates of its
/// view), spacings (n) and the values to colour (n). An element of an array, so it carries
/// no size: its layout is fixed within an ABI version.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MrisphPanel {
    /// Text above the panel (NUL-terminated; ASCII is drawn as is, other characters as '?').
    pub title: *const c_char,
    /// Number of particles.
    pub n: usize,
    /// Positions x0, y0, x1, y1, ... (2n values).
    pub positions: *const f64,
    /// Spacings (n values): each particle is drawn as a square of its spacing.
    pub spacing: *const f64,
    /// Values (n).
    pub values: *const f64,
}

/// An opaque VTK time series: `.vtp` files plus a `.pvd` index that ParaView opens.
pub struct MrisphVtkSeries {
    series: VtkSeries,
}

/// Converts a C path.
///
/// Safety: `path` must be NULL or a NUL-terminated string.
pub(crate) unsafe fn c_path(path: *const c_char) -> Result<PathBuf, Failure> {
    if path.is_null() {
        return Err(Failure::null("path"));
    }
    // SAFETY: non-null and NUL-terminated by contract.
    let bytes = unsafe { CStr::from_ptr(path) }.to_bytes();
    if bytes.is_empty() {
        return Err(Failure::invalid("path is empty"));
    }
    use std::os::unix::ffi::OsStrExt;
    Ok(PathBuf::from(std::ffi::OsStr::from_bytes(bytes)))
}

/// Writes the solver's particles and fields to an XML PolyData file (`.vtp`: one vertex per
/// particle, positions of a periodic set wrapped into the box, z = 0 in 2-D; point arrays
/// velocity (3 components, w = 0 in 2-D), pressure, density, spacing, smoothing_length, id,
/// kind, free_surface), written atomically. The time is added to the
/// "output" phase of the stats.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `path`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an empty path), MRISPH_ERROR_IO (the file cannot be written:
/// the message names it and the reason).
///
/// Safety: `s` must be NULL or a live solver handle; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_write_vtk(
    s: *const MrisphSolver,
    path: *const c_char,
) -> c_int {
    guard("mrisph_solver_write_vtk", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        // SAFETY: by contract.
        let path = unsafe { c_path(path)? };
        dims!(&h.solver, solver => write_vtp(&path, solver))?;
        Ok(())
    })
}

/// Starts a VTK time series indexed by `pvd_path` (must end in `.pvd`; its folder must exist).
/// Each `mrisph_vtk_series_write` adds `<name>_<index>.vtp` beside it and rewrites the index.
/// `*out` is set to NULL first.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`pvd_path` or `out`), MRISPH_ERROR_INVALID_ARGUMENT (an
/// empty path, or one that does not end in `.pvd`), MRISPH_ERROR_IO (the folder does not
/// exist).
///
/// Safety: `pvd_path` must be NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_vtk_series_create(
    pvd_path: *const c_char,
    out: *mut *mut MrisphVtkSeries,
) -> c_int {
    guard("mrisph_vtk_series_create", || {
        // SAFETY: by contract.
        unsafe { write_out(out, std::ptr::null_mut(), "out")? };
        // SAFETY: by contract.
        let path = unsafe { c_path(pvd_path)? };
        let series = VtkSeries::new(&path)?;
        let handle = handles::publish(Kind::VtkSeries, Box::new(MrisphVtkSeries { series }))?;
        // SAFETY: checked non-null above.
        unsafe { *out = handle };
        Ok(())
    })
}

/// Writes the solver's current state as the next file of the series, labelled with the
/// solver's time, and updates the `.pvd` index (the time counts as output in the stats).
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`series` or `s`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_IO (a file cannot be written).
///
/// Safety: `series` must be NULL or a live series handle; `s` NULL or a live solver handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_vtk_series_write(
    series: *mut MrisphVtkSeries,
    s: *const MrisphSolver,
) -> c_int {
    guard("mrisph_vtk_series_write", || {
        // SAFETY: by contract.
        let series = unsafe { handles::get_mut(Kind::VtkSeries, series)? };
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        dims!(&h.solver, solver => series.series.write(solver))?;
        Ok(())
    })
}

/// Number of files a series has written (into `*count`).
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`series` or `count`), MRISPH_ERROR_INVALID_HANDLE.
///
/// Safety: `series` must be NULL or a live series handle; `count` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_vtk_series_len(
    series: *const MrisphVtkSeries,
    count: *mut usize,
) -> c_int {
    guard("mrisph_vtk_series_len", || {
        // SAFETY: by contract.
        let series = unsafe { handles::get(Kind::VtkSeries, series)? };
        // SAFETY: by contract.
        unsafe { write_out(count, series.series.len(), "count") }
    })
}

/// Destroys a series handle (the files stay). Afterwards the handle value is dead: the caller's
/// copy of it dangles, must not be used again, and is refused by every function
/// (MRISPH_ERROR_INVALID_HANDLE) even after new handles are created (handle values are never
/// reused). NULL, a dead handle and a handle of another kind are no-ops.
///
/// Safety: no other thread may be using `series` during the call.
#[no_mangle]
pub unsafe extern "C" fn mrisph_vtk_series_destroy(series: *mut MrisphVtkSeries) {
    // SAFETY: one thread at a time by contract; the registry ignores anything not live.
    unsafe { handles::destroy(Kind::VtkSeries, series) };
}

/// Writes a PNG map of `n_panels` particle fields of the plane side by side (each particle a square of 1.4
/// times its spacing, centred on it, a fixed colour scale [min, max] shared by every panel, a
/// colour bar with five labelled ticks and `label` above it). `colour_map` is
/// `MRISPH_COLOUR_MAP_DIVERGING` or `MRISPH_COLOUR_MAP_SEQUENTIAL`; `panel_px` (64 to 4096) is
/// the side of each panel in pixels. The image is `panel_px + 60` pixels high and
/// `16 + n_panels (panel_px + 16)` pixels wide plus the colour bar (wide enough for its
/// labels). Written atomically.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`path`, `panels` or a panel's buffers),
/// MRISPH_ERROR_INVALID_ARGUMENT (no panel, an unknown colour map, min >= max, a size out of
/// range, non-finite values), MRISPH_ERROR_BUFFER_SIZE (`n_panels` or a panel's `n` larger than
/// any buffer can be), MRISPH_ERROR_IO (the file cannot be written), MRISPH_ERROR_UNSUPPORTED
/// (the library was built without the `png` feature).
///
/// Safety: `path` and `label` must be NULL or NUL-terminated strings; `panels` NULL or
/// `n_panels` readable panels whose buffers hold the lengths they state.
#[no_mangle]
pub unsafe extern "C" fn mrisph_write_png(
    path: *const c_char,
    n_panels: usize,
    panels: *const MrisphPanel,
    colour_map: c_int,
    min: f64,
    max: f64,
    label: *const c_char,
    panel_px: u32,
) -> c_int {
    guard("mrisph_write_png", || {
        // SAFETY: by contract.
        let path = unsafe { c_path(path)? };
        if n_panels == 0 {
            return Err(Failure::invalid("n_panels must be at least 1"));
        }
        // SAFETY: by contract.
        let panels = unsafe { input_slice(panels, n_panels, "panels")? };
        // SAFETY: by contract.
        let label = unsafe { c_text(label) };
        let mut fields = Vec::with_capacity(n_panels);
        for (k, p) in panels.iter().enumerate() {
            let two_n =
                p.n.checked_mul(2)
                    .ok_or_else(|| Failure::invalid(format!("panel {k}: n too large")))?;
            // SAFETY: by contract.
            let pos = unsafe { input_slice(p.positions, two_n, "panel positions")? };
            // SAFETY: by contract.
            let spacing = unsafe { input_slice(p.spacing, p.n, "panel spacing")? };
            // SAFETY: by contract.
            let values = unsafe { input_slice(p.values, p.n, "panel values")? };
            // SAFETY: by contract.
            let title = unsafe { c_text(p.title) };
            fields.push((title, pos, spacing, values));
        }
        png_panels(&path, &fields, colour_map, [min, max], label, panel_px)
    })
}

/// A C string as text ("" for NULL).
///
/// Safety: `text` must be NULL or a NUL-terminated string.
unsafe fn c_text(text: *const c_char) -> String {
    if text.is_null() {
        String::new()
    } else {
        // SAFETY: non-null and NUL-terminated by contract.
        unsafe { CStr::from_ptr(text) }
            .to_string_lossy()
            .into_owned()
    }
}

/// The panels' fields: title, interleaved positions, spacings, values.
type PanelFields<'a> = (String, &'a [f64], &'a [f64], &'a [f64]);

#[cfg(feature = "png")]
fn png_panels(
    path: &std::path::Path,
    fields: &[PanelFields<'_>],
    colour_map: c_int,
    [min, max]: [f64; 2],
    label: String,
    panel_px: u32,
) -> Result<(), Failure> {
    use crate::io::png::{write_panels, ColourMap, ColourScale, Panel};
    let map = match colour_map {
        MRISPH_COLOUR_MAP_DIVERGING => ColourMap::Diverging,
        MRISPH_COLOUR_MAP_SEQUENTIAL => ColourMap::Sequential,
        other => return Err(Failure::invalid(format!("unknown colour map {other}"))),
    };
    let coordinates: Vec<(Vec<f64>, Vec<f64>)> = fields
        .iter()
        .map(|(_, pos, _, _)| {
            (
                pos.chunks_exact(2).map(|c| c[0]).collect(),
                pos.chunks_exact(2).map(|c| c[1]).collect(),
            )
        })
        .collect();
    let panels: Vec<Panel<'_>> = fields
        .iter()
        .zip(&coordinates)
        .map(|((title, _, spacing, values), (x, y))| Panel {
            title,
            x,
            y,
            spacing,
            values,
        })
        .collect();
    let scale = ColourScale {
        map,
        min,
        max,
        label,
    };
    write_panels(path, &panels, &scale, panel_px)?;
    Ok(())
}

#[cfg(not(feature = "png"))]
fn png_panels(
    _path: &std::path::Path,
    _fields: &[PanelFields<'_>],
    _colour_map: c_int,
    _range: [f64; 2],
    _label: String,
    _panel_px: u32,
) -> Result<(), Failure> {
    Err(crate::error::Error::Unsupported(
        "PNG output (rebuild mrisph with the default `png` feature)".into(),
    )
    .into())
}
