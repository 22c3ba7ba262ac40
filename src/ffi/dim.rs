//! The dimension behind a handle: an enum over the 2-D and the 3-D instance of a generic type,
//! and the macros that dispatch on it once at the ABI, so that no function body is written
//! twice (the body is written once and compiled for each dimension).

use std::ffi::c_int;

use super::{Failure, MRISPH_ERROR_UNSUPPORTED};

/// A value of one of two dimensions: `Two` holds the 2-D instance, `Three` the 3-D one.
#[derive(Debug, Clone)]
pub(crate) enum Dims<A, B> {
    /// The plane (`D2`).
    Two(A),
    /// Space (`D3`).
    Three(B),
}

impl<A, B> Dims<A, B> {
    /// The dimension: 2 or 3.
    pub(crate) fn dim(&self) -> c_int {
        match self {
            Dims::Two(_) => 2,
            Dims::Three(_) => 3,
        }
    }
}

/// Runs `$body` with `$x` bound to the inner value of a [`Dims`] (by value, reference or mutable
/// reference, as `$value` is), compiled once per dimension.
macro_rules! dims {
    ($value:expr, $x:ident => $body:expr) => {
        match $value {
            $crate::ffi::dim::Dims::Two($x) => $body,
            $crate::ffi::dim::Dims::Three($x) => $body,
        }
    };
}

/// As [`dims!`], wrapping the body's value into the same dimension's variant.
macro_rules! dims_map {
    ($value:expr, $x:ident => $body:expr) => {
        match $value {
            $crate::ffi::dim::Dims::Two($x) => $crate::ffi::dim::Dims::Two($body),
            $crate::ffi::dim::Dims::Three($x) => $crate::ffi::dim::Dims::Three($body),
        }
    };
}

pub(crate) use dims;
pub(crate) use dims_map;

/// Checks a dimension argument of the C ABI (`what` names it): 2 or 3.
pub(crate) fn check_dim(dim: c_int, what: &str) -> Result<c_int, Failure> {
    match dim {
        2 | 3 => Ok(dim),
        other => Err(Failure::invalid(format!(
            "{what} = {other}: the dimension must be 2 (the plane) or 3 (space)"
        ))),
    }
}

/// The refusal of a function whose arguments are of one dimension on a handle of the other:
/// `function` takes `expected`-D arguments, `instead` is the function for the handle's.
pub(crate) fn wrong_dim(function: &str, expected: c_int, actual: c_int, instead: &str) -> Failure {
    Failure::new(
        MRISPH_ERROR_UNSUPPORTED,
        format!(
            "{function} takes {expected}-D arguments, but the particle set is {actual}-D: \
             use {instead}"
        ),
    )
}
