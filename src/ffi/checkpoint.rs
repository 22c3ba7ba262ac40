//! C ABI for checkpoints: the whole state of a solver in a file, and a solver from one.

use std::ffi::{c_char, c_int};

use super::dim::{check_dim, dims, Dims};
use super::handles::{self, Kind};
use super::output::c_path;
use super::solver::{solver_ref, MrisphSolver};
use super::{guard, write_out, Failure};
use crate::space::{D2, D3};

/// Saves the solver's whole state (its dimension, particles, fields, time, MR mode, every
/// parameter, the statistics and the thread count) to a checkpoint file: a versioned binary format with a
/// CRC-32, written to a temporary file and renamed over `path`, so that a crash mid-write never
/// destroys the previous checkpoint.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`s` or `path`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an empty path), MRISPH_ERROR_IO (the file cannot be written).
///
/// Safety: `s` must be NULL or a live solver handle; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_save(s: *const MrisphSolver, path: *const c_char) -> c_int {
    guard("mrisph_solver_save", || {
        // SAFETY: by contract.
        let h = unsafe { solver_ref(s)? };
        // SAFETY: by contract.
        let path = unsafe { c_path(path)? };
        dims!(&h.solver, solver => crate::io::checkpoint::save(solver, &path))?;
        Ok(())
    })
}

/// Creates a solver from a checkpoint written by `mrisph_solver_save`, of the dimension the
/// file records (files of formats 2 to 4 are 2-D); continuing it gives bitwise
/// the same results as the run that was saved. The log callback is not saved (set it again).
/// `*out` is set to NULL first.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`path` or `out`), MRISPH_ERROR_INVALID_ARGUMENT (an empty
/// path), MRISPH_ERROR_IO (the file cannot be read), MRISPH_ERROR_CHECKPOINT (truncated,
/// corrupted, another format version, not a checkpoint: the message says which).
///
/// Safety: `path` must be NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_load(
    path: *const c_char,
    out: *mut *mut MrisphSolver,
) -> c_int {
    guard("mrisph_solver_load", || {
        // SAFETY: by contract.
        unsafe { load(path, None, out) }
    })
}

/// Creates a solver from a checkpoint as `mrisph_solver_load` does, but only from a file of
/// dimension `dim` (2 or 3), the one the host is written for: a checkpoint of the other
/// dimension is refused with a message naming both.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`path` or `out`), MRISPH_ERROR_INVALID_ARGUMENT (`dim`
/// neither 2 nor 3, an empty path), MRISPH_ERROR_IO (the file cannot be read),
/// MRISPH_ERROR_CHECKPOINT (a checkpoint of the other dimension; truncated, corrupted, another
/// format version, not a checkpoint: the message says which).
///
/// Safety: `path` must be NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_solver_load_dim(
    path: *const c_char,
    dim: c_int,
    out: *mut *mut MrisphSolver,
) -> c_int {
    guard("mrisph_solver_load_dim", || {
        // SAFETY: by contract.
        unsafe { load(path, Some(dim), out) }
    })
}

/// The body of both load functions: any dimension with `dim` None.
///
/// Safety: as for `mrisph_solver_load`.
unsafe fn load(
    path: *const c_char,
    dim: Option<c_int>,
    out: *mut *mut MrisphSolver,
) -> Result<(), Failure> {
    use crate::io::checkpoint;
    // SAFETY: by contract.
    unsafe { write_out(out, std::ptr::null_mut(), "out")? };
    let dim = dim.map(|d| check_dim(d, "dim")).transpose()?;
    // SAFETY: by contract.
    let path = unsafe { c_path(path)? };
    let file_dim = match dim {
        Some(d) => d,
        None => checkpoint::dimension(&path)? as c_int,
    };
    let solver = match file_dim {
        2 => Dims::Two(checkpoint::load::<D2>(&path)?),
        _ => Dims::Three(checkpoint::load::<D3>(&path)?),
    };
    let handle = handles::publish(Kind::Solver, Box::new(MrisphSolver::new(solver)))?;
    // SAFETY: checked non-null above.
    unsafe { *out = handle };
    Ok(())
}
