//! C ABI for checkpoints: the whole state of a solver in a file, and a solver from one.

use std::ffi::{c_char, c_int};

use super::handles::{self, Kind};
use super::output::c_path;
use super::solver::{solver_ref, MrisphSolver};
use super::{guard, write_out};

/// Saves the solver's whole state (particles, fields, time, MR mode, every parameter, the
/// statistics and the thread count) to a checkpoint file: a versioned binary format with a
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
        crate::io::checkpoint::save(&h.solver, &path)?;
        Ok(())
    })
}

/// Creates a solver from a checkpoint written by `mrisph_solver_save`; continuing it gives
/// bitwise the same results as the run that was saved. The log callback is not saved (set it
/// again). `*out` is set to NULL first.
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
        unsafe { write_out(out, std::ptr::null_mut(), "out")? };
        // SAFETY: by contract.
        let path = unsafe { c_path(path)? };
        let solver = crate::io::checkpoint::load(&path)?;
        let handle = handles::publish(Kind::Solver, Box::new(MrisphSolver::new(solver)))?;
        // SAFETY: checked non-null above.
        unsafe { *out = handle };
        Ok(())
    })
}
