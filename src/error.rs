//! The error type of the core library.
//!
//! Errors are values carrying their cause and, where one particle is to blame, its index; the C ABI
//! maps each variant onto a status code (see `ffi`).

use std::fmt;

/// Everything that can go wrong in the core library.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// An argument is out of its documented range (the message says which and why).
    InvalidArgument(String),
    /// A particle's input is unusable: non-finite position, non-positive spacing, ...
    InvalidParticle {
        /// Index of the offending particle, in the order particles were added.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// Two buffers that must agree in length do not.
    LengthMismatch {
        /// What the buffer holds.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// The pressure Poisson equation did not reach its tolerance within the iteration limit.
    PpeNotConverged {
        /// Iterations used.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
        /// Relative residual required.
        tolerance: f64,
    },
    /// A file could not be written or read.
    Io {
        /// The file.
        path: String,
        /// What failed, with the system's reason.
        reason: String,
    },
    /// A step produced a non-finite value (the step was rolled back).
    NonFinite {
        /// The field in which it appeared.
        field: &'static str,
        /// The first particle where it appeared, in insertion order.
        index: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidArgument(msg) => write!(f, "invalid argument: {msg}"),
            Error::InvalidParticle { index, reason } => {
                write!(f, "invalid particle {index}: {reason}")
            }
            Error::LengthMismatch {
                what,
                expected,
                actual,
            } => write!(
                f,
                "{what}: length {actual} given where {expected} is required"
            ),
            Error::PpeNotConverged {
                iterations,
                residual,
                tolerance,
            } => write!(
                f,
                "the pressure Poisson equation did not converge: relative residual {residual:.3e} \
                 after {iterations} iterations (tolerance {tolerance:.3e}); the step was not taken \
                 (raise the iteration limit, loosen the tolerance or reduce dt)"
            ),
            Error::Io { path, reason } => write!(f, "{path}: {reason}"),
            Error::NonFinite { field, index } => write!(
                f,
                "the step produced a non-finite {field} at particle {index}; the step was not \
                 taken (reduce dt)"
            ),
        }
    }
}

impl std::error::Error for Error {}

/// Shorthand for results of the core library.
pub type Result<T> = std::result::Result<T, Error>;
