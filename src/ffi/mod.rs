//! The C ABI: a thin layer that validates, catches panics, converts and forwards.
//!
//! Nothing here computes physics. Every exported function returns a status code (`MRISPH_OK` or
//! one of the `MRISPH_ERROR_*` codes) except destroy functions, which accept NULL, and the
//! version/message getters. On failure `mrisph_last_error_message` tells the cause in words.
//! Panics never cross the boundary: they become `MRISPH_ERROR_INTERNAL`.
//!
//! Versions: for 0.x the minor version is the ABI version (from 1.0 on, the major version; its
//! number `MRISPH_ABI_VERSION` is then 1000 times the major version), and
//! the shared library's soname changes with it (`libmrisph.so.0.MINOR`, later
//! `libmrisph.so.MAJOR`; build.rs derives it). A host compares `MRISPH_ABI_VERSION` of the
//! header it was compiled against with the loaded library through `mrisph_check_abi`.
//!
//! Structs that may grow carry their size: their first member is a `size_t size` that the
//! caller sets to `sizeof` the struct before the call; the library checks it against the
//! layouts it knows (`check_struct_size`) and refuses any other with
//! `MRISPH_ERROR_BUFFER_SIZE`, leaving the struct untouched.
//!
//! The modules follow the order in which a user meets the functions, which is also their order
//! in the generated header: version and errors (here), particle sets, operators, solver
//! parameters and solver, output, checkpoints. Each function's doc comment is written as C
//! documentation: what it does, an "Errors:" paragraph listing every status it returns besides
//! `MRISPH_OK` (and `MRISPH_ERROR_INTERNAL`, which any function may return on a bug), and a
//! "Safety:" paragraph with the pointer contract.

// The safety contract of every exported function is its doc comment's "Safety:" paragraph: a
// Markdown heading would read badly in the C header, which carries these comments.
#![allow(clippy::missing_safety_doc)]

mod dim;
mod handles;
mod particles;
mod operators;
mod parameter_codes;
mod solver;
mod advance;
mod output;
mod checkpoint;
#[cfg(test)]
mod render;

use std::cell::RefCell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::error::Error;

pub use advance::*;
pub use checkpoint::*;
pub use operators::*;
pub use output::*;
pub use parameter_codes::*;
pub use particles::*;
pub use solver::*;

/// Major version of the library (semantic versioning).
pub const MRISPH_VERSION_MAJOR: c_int = 0;
/// Minor version of the library.
pub const MRISPH_VERSION_MINOR: c_int = 4;
/// Patch version of the library.
pub const MRISPH_VERSION_PATCH: c_int = 0;
/// ABI version of this header: for 0.x releases the minor version, from 1.0 on 1000 times the
/// major version (so that the numbers of 0.x and of later releases never meet: 0.3 gives 3,
/// 3.x would give 3000). It changes whenever the ABI does (a function, struct layout or meaning changes), and
/// with it the soname (`libmrisph.so.0.MINOR`, from 1.0 on `libmrisph.so.MAJOR`). Pass it to
/// `mrisph_check_abi` at start-up to make sure the loaded library is the one the program was
/// compiled for.
pub const MRISPH_ABI_VERSION: c_int = 4;

/// Success.
pub const MRISPH_OK: c_int = 0;
/// A required pointer argument (handle, buffer or out-parameter) was NULL.
pub const MRISPH_ERROR_NULL_POINTER: c_int = 1;
/// An argument is out of range: unknown mode, order or code, non-finite or non-positive value,
/// an empty particle set, a periodic box too small for the smoothing length.
pub const MRISPH_ERROR_INVALID_ARGUMENT: c_int = 2;
/// A buffer length does not match what the call needs (too short, too long, or overflowing).
pub const MRISPH_ERROR_BUFFER_SIZE: c_int = 3;
/// An internal error (a caught panic: a bug in mrisph, please report it). The handle is still
/// safe to destroy.
pub const MRISPH_ERROR_INTERNAL: c_int = 4;
/// The pressure Poisson solver did not converge within its iteration limit; the step was not
/// taken and every field is as before it.
pub const MRISPH_ERROR_SOLVER: c_int = 5;
/// A step produced a non-finite value (NaN or infinity); the step was not taken and every field
/// is as before it.
pub const MRISPH_ERROR_NON_FINITE: c_int = 6;
/// A file could not be written (or read); the message names the file and the system's reason.
pub const MRISPH_ERROR_IO: c_int = 7;
/// A handle argument is not NULL but not a live handle of the expected kind either (never
/// created, already destroyed, or a handle of another kind).
pub const MRISPH_ERROR_INVALID_HANDLE: c_int = 8;
/// The time step would move a particle further than the CFL limit allows
/// (`MRISPH_PARAM_MAX_CFL`); the step was not taken.
pub const MRISPH_ERROR_TIME_STEP: c_int = 9;
/// Too many particles have singular or ill-conditioned moment matrices
/// (`MRISPH_PARAM_MAX_FALLBACK_FRACTION`); the message names the worst; the step was not taken.
pub const MRISPH_ERROR_DEFICIENT_STENCILS: c_int = 10;
/// The pressure Poisson solve diverged (breakdown, NaN or a growing residual); the step was not
/// taken.
pub const MRISPH_ERROR_PPE_DIVERGED: c_int = 11;
/// A checkpoint file is truncated, corrupted (checksum), of another format version, or not a
/// checkpoint at all.
pub const MRISPH_ERROR_CHECKPOINT: c_int = 12;
/// The call is not available here: the library was built without the feature it needs (PNG
/// output without the `png` cargo feature), or the handle is of the other dimension than the
/// call's arguments (a 2-D function on a 3-D set and back; the message names the function to
/// use instead).
pub const MRISPH_ERROR_UNSUPPORTED: c_int = 13;
/// A fluid particle would leave the domain the walls enclose (beyond their bounding box by more
/// than `MRISPH_PARAM_DOMAIN_MARGIN` of its size); the step was not taken.
pub const MRISPH_ERROR_LEFT_DOMAIN: c_int = 14;
/// The library loaded at run time has another ABI version than the header the program was
/// compiled against (`mrisph_check_abi`); the message names both.
pub const MRISPH_ERROR_ABI_MISMATCH: c_int = 15;

/// Particle kind: fluid (moves with the flow).
pub const MRISPH_KIND_FLUID: c_int = 0;
/// Particle kind: wall (fixed, or moving with its prescribed velocity).
pub const MRISPH_KIND_WALL: c_int = 1;

/// Multi-resolution mode: every operation on the largest smoothing length.
pub const MRISPH_MR_FIXED: c_int = 0;
/// Multi-resolution mode: every operation on the pair mean (h_i + h_j) / 2.
pub const MRISPH_MR_VARIABLE: c_int = 1;
/// Multi-resolution mode: kernel sums on the largest smoothing length, derivatives on the pair
/// mean (the method's proposal).
pub const MRISPH_MR_HYBRID: c_int = 2;

/// Operator order: standard (zeroth-order) SPH operators.
pub const MRISPH_OPERATOR_ZEROTH_ORDER: c_int = 0;
/// Operator order: high-order Taylor-series-consistent operators.
pub const MRISPH_OPERATOR_HIGH_ORDER: c_int = 1;

/// A failure on its way out of the ABI: a status code and a message.
#[derive(Debug)]
pub(crate) struct Failure {
    status: c_int,
    message: String,
}

impl Failure {
    pub(crate) fn new(status: c_int, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }

    pub(crate) fn null(what: &str) -> Self {
        Self::new(MRISPH_ERROR_NULL_POINTER, format!("{what} is NULL"))
    }

    pub(crate) fn invalid(message: impl Into<String>) -> Self {
        Self::new(MRISPH_ERROR_INVALID_ARGUMENT, message)
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        let status = match &e {
            Error::InvalidArgument(_) | Error::InvalidParticle { .. } => {
                MRISPH_ERROR_INVALID_ARGUMENT
            }
            Error::LengthMismatch { .. } => MRISPH_ERROR_BUFFER_SIZE,
            Error::PpeNotConverged { .. } => MRISPH_ERROR_SOLVER,
            Error::PpeDiverged { .. } => MRISPH_ERROR_PPE_DIVERGED,
            Error::TimeStepTooLarge { .. } => MRISPH_ERROR_TIME_STEP,
            Error::DeficientStencils { .. } => MRISPH_ERROR_DEFICIENT_STENCILS,
            Error::NonFinite { .. } => MRISPH_ERROR_NON_FINITE,
            Error::Io { .. } => MRISPH_ERROR_IO,
            Error::Checkpoint { .. } => MRISPH_ERROR_CHECKPOINT,
            Error::Unsupported(_) => MRISPH_ERROR_UNSUPPORTED,
            Error::LeftDomain { .. } => MRISPH_ERROR_LEFT_DOMAIN,
        };
        Self::new(status, e.to_string())
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(c"no error".to_owned());
}

fn set_last_error(message: &str) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Runs `f`, turning its failure or panic into a status code and the thread's last error.
pub(crate) fn guard<F: FnOnce() -> Result<(), Failure>>(function: &str, f: F) -> c_int {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => MRISPH_OK,
        Ok(Err(failure)) => {
            set_last_error(&format!("{function}: {}", failure.message));
            failure.status
        }
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            set_last_error(&format!(
                "{function}: internal error (please report): {what}"
            ));
            MRISPH_ERROR_INTERNAL
        }
    }
}

/// Borrows `len` values from a C buffer; NULL is accepted only when `len` is 0.
///
/// Safety: a non-NULL `ptr` must point to `len` readable values that stay valid and unmodified for `'a`.
pub(crate) unsafe fn input_slice<'a, T>(
    ptr: *const T,
    len: usize,
    what: &str,
) -> Result<&'a [T], Failure> {
    check_buffer(ptr, len, what)?;
    if len == 0 {
        return Ok(&[]);
    }
    // SAFETY: non-null, aligned, length bounded (checked above); validity is the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// Borrows `len` writable values from a C buffer; NULL is accepted only when `len` is 0.
///
/// Safety: a non-NULL `ptr` must point to `len` writable values not aliased elsewhere for `'a`.
pub(crate) unsafe fn output_slice<'a, T>(
    ptr: *mut T,
    len: usize,
    what: &str,
) -> Result<&'a mut [T], Failure> {
    check_buffer(ptr, len, what)?;
    if len == 0 {
        return Ok(&mut []);
    }
    // SAFETY: as for `input_slice`, and the caller guarantees exclusive access.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

fn check_buffer<T>(ptr: *const T, len: usize, what: &str) -> Result<(), Failure> {
    if ptr.is_null() {
        return if len == 0 {
            Ok(())
        } else {
            Err(Failure::null(what))
        };
    }
    if !ptr.is_aligned() {
        return Err(Failure::invalid(format!(
            "{what} is not aligned for its type"
        )));
    }
    if len > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(Failure::new(
            MRISPH_ERROR_BUFFER_SIZE,
            format!("{what}: length {len} is larger than any buffer can be"),
        ));
    }
    Ok(())
}

/// Checks that a caller's buffer length equals what the call needs.
pub(crate) fn expect_len(what: &str, given: usize, needed: usize) -> Result<(), Failure> {
    if given != needed {
        return Err(Failure::new(
            MRISPH_ERROR_BUFFER_SIZE,
            format!("{what} has length {given}; this call needs exactly {needed}"),
        ));
    }
    Ok(())
}

/// Checks the `size` member of a growable struct `what` (its first member, set by the caller to
/// `sizeof` the struct it was compiled with) against the layouts this library knows (`known`,
/// in bytes; the current one last). Any other value is refused with `MRISPH_ERROR_BUFFER_SIZE`
/// and a message saying what to set.
pub(crate) fn check_struct_size(what: &str, given: usize, known: &[usize]) -> Result<(), Failure> {
    if known.contains(&given) {
        return Ok(());
    }
    let current = known.last().copied().unwrap_or(0);
    Err(Failure::new(
        MRISPH_ERROR_BUFFER_SIZE,
        format!(
            "{what}.size is {given}, a layout this library (ABI version {MRISPH_ABI_VERSION}) does not know: \
             set it to sizeof({what}) ({current} bytes here) before the call, and compile against this library's mrisph.h"
        ),
    ))
}

/// Reads the `size` member of a caller's growable struct `what` through a pointer to it and
/// checks it with [`check_struct_size`]; returns the size.
///
/// Safety: `size_member` must point to a readable `size_t` (the struct's first member; the
/// struct pointer was checked for NULL).
pub(crate) unsafe fn caller_struct_size(
    size_member: *const usize,
    what: &str,
    known: &[usize],
) -> Result<usize, Failure> {
    // SAFETY: by contract; read unaligned, as a C caller's struct need not be aligned for us.
    let size = unsafe { size_member.read_unaligned() };
    check_struct_size(what, size, known)?;
    Ok(size)
}

/// Writes through an out-parameter after checking it for NULL.
///
/// Safety: a non-NULL `ptr` must be valid for a write of `T`.
pub(crate) unsafe fn write_out<T>(ptr: *mut T, value: T, what: &str) -> Result<(), Failure> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    // SAFETY: non-null; validity is the caller's contract.
    unsafe { ptr.write(value) };
    Ok(())
}

/// Gives the library version at run time (compare with the `MRISPH_VERSION_*` macros).
/// Any of the pointers may be NULL, in which case that part is not written.
///
/// Safety: non-NULL pointers must be valid for writing an `int`.
#[no_mangle]
pub unsafe extern "C" fn mrisph_version(major: *mut c_int, minor: *mut c_int, patch: *mut c_int) {
    for (ptr, value) in [
        (major, MRISPH_VERSION_MAJOR),
        (minor, MRISPH_VERSION_MINOR),
        (patch, MRISPH_VERSION_PATCH),
    ] {
        if !ptr.is_null() {
            // SAFETY: non-null and, by contract, writable.
            unsafe { ptr.write(value) };
        }
    }
}

/// The ABI version of the library loaded at run time (`MRISPH_ABI_VERSION` of the header it was
/// built with). Never fails. (Not named mrisph_abi_version: Fortran names are case-blind, and
/// the Fortran module has the constant MRISPH_ABI_VERSION.)
#[no_mangle]
pub extern "C" fn mrisph_library_abi_version() -> c_int {
    MRISPH_ABI_VERSION
}

/// Checks that the library loaded at run time has the ABI the program was compiled against:
/// call it as `mrisph_check_abi(MRISPH_ABI_VERSION)` before anything else. A mismatch means the
/// program would call functions or read structs of another layout; rebuild it against the
/// loaded library's header (or load the library it was built for).
///
/// Errors: MRISPH_ERROR_ABI_MISMATCH (`header_abi_version` is not this library's ABI version;
/// the message names both).
#[no_mangle]
pub extern "C" fn mrisph_check_abi(header_abi_version: c_int) -> c_int {
    guard("mrisph_check_abi", || {
        if header_abi_version != MRISPH_ABI_VERSION {
            return Err(Failure::new(
                MRISPH_ERROR_ABI_MISMATCH,
                format!(
                    "the program was compiled against ABI version {header_abi_version}, but the loaded \
                     library is mrisph {MRISPH_VERSION_MAJOR}.{MRISPH_VERSION_MINOR}.{MRISPH_VERSION_PATCH} \
                     with ABI version {MRISPH_ABI_VERSION}: rebuild the program against this library's mrisph.h"
                ),
            ));
        }
        Ok(())
    })
}

/// The calling thread's last failure in words (a NUL-terminated UTF-8 string owned by mrisph,
/// valid until the next failing call on the same thread; "no error" before any failure).
/// Successful calls leave it unchanged. Never returns NULL.
#[no_mangle]
pub extern "C" fn mrisph_last_error_message() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// A static, NUL-terminated name of a status code ("MRISPH_OK", "MRISPH_ERROR_NULL_POINTER", ...;
/// "unknown status" for a value that is not one). Never returns NULL.
#[no_mangle]
pub extern "C" fn mrisph_status_name(status: c_int) -> *const c_char {
    let name: &'static CStr = match status {
        MRISPH_OK => c"MRISPH_OK",
        MRISPH_ERROR_NULL_POINTER => c"MRISPH_ERROR_NULL_POINTER",
        MRISPH_ERROR_INVALID_ARGUMENT => c"MRISPH_ERROR_INVALID_ARGUMENT",
        MRISPH_ERROR_BUFFER_SIZE => c"MRISPH_ERROR_BUFFER_SIZE",
        MRISPH_ERROR_INTERNAL => c"MRISPH_ERROR_INTERNAL",
        MRISPH_ERROR_SOLVER => c"MRISPH_ERROR_SOLVER",
        MRISPH_ERROR_NON_FINITE => c"MRISPH_ERROR_NON_FINITE",
        MRISPH_ERROR_IO => c"MRISPH_ERROR_IO",
        MRISPH_ERROR_INVALID_HANDLE => c"MRISPH_ERROR_INVALID_HANDLE",
        MRISPH_ERROR_TIME_STEP => c"MRISPH_ERROR_TIME_STEP",
        MRISPH_ERROR_DEFICIENT_STENCILS => c"MRISPH_ERROR_DEFICIENT_STENCILS",
        MRISPH_ERROR_PPE_DIVERGED => c"MRISPH_ERROR_PPE_DIVERGED",
        MRISPH_ERROR_CHECKPOINT => c"MRISPH_ERROR_CHECKPOINT",
        MRISPH_ERROR_UNSUPPORTED => c"MRISPH_ERROR_UNSUPPORTED",
        MRISPH_ERROR_LEFT_DOMAIN => c"MRISPH_ERROR_LEFT_DOMAIN",
        MRISPH_ERROR_ABI_MISMATCH => c"MRISPH_ERROR_ABI_MISMATCH",
        _ => c"unknown status",
    };
    name.as_ptr()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_macros_match_the_crate_version() {
        assert_eq!(
            MRISPH_VERSION_MAJOR.to_string(),
            env!("CARGO_PKG_VERSION_MAJOR")
        );
        assert_eq!(
            MRISPH_VERSION_MINOR.to_string(),
            env!("CARGO_PKG_VERSION_MINOR")
        );
        assert_eq!(
            MRISPH_VERSION_PATCH.to_string(),
            env!("CARGO_PKG_VERSION_PATCH")
        );
    }

    /// The ABI rule: for 0.x the minor version, from 1.0 on 1000 times the major version (the
    /// numbers never repeat across the switch); build.rs names the soname after the same
    /// version part.
    #[test]
    fn abi_version_follows_the_rule() {
        let expected = if MRISPH_VERSION_MAJOR == 0 {
            MRISPH_VERSION_MINOR
        } else {
            1000 * MRISPH_VERSION_MAJOR
        };
        assert_eq!(MRISPH_ABI_VERSION, expected);
        assert_eq!(mrisph_library_abi_version(), expected);
        assert_eq!(mrisph_check_abi(MRISPH_ABI_VERSION), MRISPH_OK);
        assert_eq!(
            mrisph_check_abi(MRISPH_ABI_VERSION - 1),
            MRISPH_ERROR_ABI_MISMATCH
        );
        // SAFETY: the returned pointer is a valid C string owned by the thread-local.
        let msg = unsafe { CStr::from_ptr(mrisph_last_error_message()) };
        let msg = msg.to_str().unwrap();
        assert!(
            msg.contains(&format!("ABI version {}", MRISPH_ABI_VERSION - 1))
                && msg.contains(&format!("ABI version {MRISPH_ABI_VERSION}")),
            "{msg}"
        );
    }

    #[test]
    fn unknown_struct_sizes_are_refused() {
        assert!(check_struct_size("MrisphStats", 48, &[48]).is_ok());
        let failure = check_struct_size("MrisphStats", 40, &[48]).unwrap_err();
        assert_eq!(failure.status, MRISPH_ERROR_BUFFER_SIZE);
        assert!(failure
            .message
            .contains("sizeof(MrisphStats) (48 bytes here)"));
    }

    #[test]
    fn a_panic_becomes_a_status() {
        let status = guard("test", || panic!("boom"));
        assert_eq!(status, MRISPH_ERROR_INTERNAL);
        // SAFETY: the returned pointer is a valid C string owned by the thread-local.
        let msg = unsafe { CStr::from_ptr(mrisph_last_error_message()) };
        assert!(msg.to_str().unwrap().contains("boom"));
    }
}
