//! The error type of the core library.
//!
//! Errors are values carrying their cause and, where one particle is to blame, its index; the C ABI
//! maps each variant onto a status code (see `ffi`).

use std::fmt;

/// Everything that can go wrong in the core library.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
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
        /// The particle with the largest residual.
        worst: usize,
    },
    /// The pressure Poisson solve diverged (breakdown, non-finite or growing residual).
    PpeDiverged {
        /// Iterations used.
        iterations: usize,
        /// Relative residual at the end.
        residual: f64,
        /// The particle with the largest residual.
        worst: usize,
    },
    /// The time step moves some particle further than the CFL limit allows.
    TimeStepTooLarge {
        /// The largest CFL number dt |u*| / d found.
        cfl: f64,
        /// The limit.
        limit: f64,
        /// The particle where it was found.
        index: usize,
    },
    /// Too many particles have singular or ill-conditioned moment matrices (too disordered).
    DeficientStencils {
        /// Particles on a lower-order fallback.
        count: usize,
        /// Particles in all.
        total: usize,
        /// The largest accepted fraction.
        limit: f64,
        /// The particle with the worst moment matrix.
        worst: usize,
        /// Its condition number (infinite when singular).
        condition: f64,
    },
    /// A file could not be written or read.
    Io {
        /// The file.
        path: String,
        /// What failed, with the system's reason.
        reason: String,
    },
    /// A checkpoint file is not usable: truncated, corrupted, another format version.
    Checkpoint {
        /// The file.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A fluid particle left the domain the walls enclose (the step was rolled back).
    LeftDomain {
        /// The first particle outside, in insertion order.
        index: usize,
        /// Where it would be (D coordinates).
        position: Vec<f64>,
        /// The accepted box: lower and upper corners (D coordinates each).
        bounds: [Vec<f64>; 2],
    },
    /// The library was built without a feature the call needs.
    Unsupported(String),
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
                worst,
            } => write!(
                f,
                "the pressure Poisson equation did not converge: relative residual {residual:.3e} \
                 after {iterations} iterations (tolerance {tolerance:.3e}), largest residual at \
                 particle {worst}; the step was not taken (raise the iteration limit, loosen the \
                 tolerance or reduce dt)"
            ),
            Error::PpeDiverged {
                iterations,
                residual,
                worst,
            } => write!(
                f,
                "the pressure Poisson solve diverged: relative residual {residual:.3e} after \
                 {iterations} iterations, largest residual at particle {worst}; the step was not \
                 taken (the particle set is likely disconnected into separate clusters, whose \
                 pressure levels are undetermined, or otherwise degenerate)"
            ),
            Error::TimeStepTooLarge { cfl, limit, index } => write!(
                f,
                "time step too large: particle {index} would move {cfl:.3} of its spacing in one \
                 step (CFL limit {limit}); the step was not taken (reduce dt)"
            ),
            Error::DeficientStencils {
                count,
                total,
                limit,
                worst,
                condition,
            } => write!(
                f,
                "{count} of {total} particles have deficient stencils (more than the fraction \
                 {limit} allowed); worst is particle {worst} with moment-matrix condition number \
                 {condition:.3e}: the particles are too disordered or isolated; the step was not \
                 taken"
            ),
            Error::Io { path, reason } => write!(f, "{path}: {reason}"),
            Error::Unsupported(what) => write!(f, "not supported by this build: {what}"),
            Error::LeftDomain {
                index,
                position,
                bounds,
            } => {
                let at: Vec<String> = position.iter().map(|c| c.to_string()).collect();
                let ranges: Vec<String> = bounds[0]
                    .iter()
                    .zip(&bounds[1])
                    .map(|(lo, hi)| format!("{lo}..{hi}"))
                    .collect();
                write!(
                    f,
                    "fluid particle {index} would be at ({}), outside the domain the walls \
                     enclose ({}, with the margin MRISPH_PARAM_DOMAIN_MARGIN); the step was \
                     not taken (the fluid escaped the walls: check the wall layout, or widen \
                     the margin)",
                    at.join(", "),
                    ranges.join(" x ")
                )
            }
            Error::Checkpoint { path, reason } => {
                write!(f, "{path}: unusable checkpoint: {reason}")
            }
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
