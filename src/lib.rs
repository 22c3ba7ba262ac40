//! # mrisph
//!
//! Multi-resolution incompressible SPH (ISPH) with high-order, Taylor-series-consistent
//! differential operators, after Tsujimoto, Shimizu, Khayyer and Gotoh. Particles of several
//! sizes coexist; the multi-resolution (MR) mode chooses the smoothing length of each pair and
//! each operation (fixed, variable, or the hybrid the method proposes: see [`mr`]).
//!
//! The crate is a Rust library and, through [`ffi`], a C ABI (header `include/mrisph.h`).
//!
//! **Scope:** incompressible flows in two and three dimensions, periodic along any axis or
//! unbounded, bounded by fixed or moving walls (wall particles, [`walls`]) and free surfaces
//! ([`free_surface`]), on Unix-like systems.
//!
//! **Dimensions.** Every container, operator and solver is generic over a [`Space`]: [`D2`]
//! (the default type parameter, so `ParticleSet` and `Solver` are 2-D) or [`D3`]
//! (`ParticleSet::<D3>::empty()`, `Solver::<D3>::new`). The code is monomorphised per
//! dimension: no pair loop branches on it. Positions and vectors are passed interleaved, D
//! values per particle; velocities are read back one column per axis ([`Solver::velocity`]). `docs/method.md` of the repository gives every
//! formula the code computes and the module that computes it; the time step is
//! [`step::Solver`] and its phases.
//!
//! **Modules.** The types most programs need are re-exported here (the particle set, the MR
//! policy, the operators, the solver and its settings and statistics, the error). The public
//! modules are the rest of the API: [`step`] (the solver, its parameter table and phase
//! times), [`operators`] and [`neighbours`] (stencils, pair visitors and the cell grid, for
//! programs that evaluate operators or time the pieces), [`ppe`] (the pressure Poisson
//! equation and its solvers), [`mr`] (smoothing lengths per pair and operation),
//! [`free_surface`], [`kernel_sums`] and [`walls`] (surface flags, kernel-sum density, wall
//! geometry: what [`Solver::walls`] returns), [`layout`] and [`cases`] (the benchmark
//! layouts and the wall-bounded cases with their reference solutions), [`taylor_green`],
//! [`io`] (VTK, PNG, checkpoints), [`parallel`] (the thread pool) and [`ffi`] (the C ABI,
//! the module with unsafe code; elsewhere one unsafe call, in `operators::taylor`: the
//! second-order fit's sums built for AVX2, called after a run-time check of the CPU). The kernel, the error type's module and the particle
//! set's module are private; their items are re-exported here.
//!
//! Features: `png` (default) enables the PNG maps of [`io::png`] and `mrisph_write_png`;
//! without it the core builds with no plotting dependency.
//!
//! ```
//! use mrisph::{evaluate, Derivative, MrMode, OperatorOrder, OperatorSettings, ParticleSet};
//!
//! // A 20 x 20 lattice of spacing 0.05 carrying phi = x^2 + y^2, whose Laplacian is 4.
//! let mut particles = ParticleSet::new();
//! let (mut pos, mut spacing) = (Vec::new(), Vec::new());
//! for j in 0..20 {
//!     for i in 0..20 {
//!         pos.extend([(i as f64 + 0.5) * 0.05, (j as f64 + 0.5) * 0.05]);
//!         spacing.push(0.05);
//!     }
//! }
//! particles.add(&pos, &spacing).unwrap();
//! let phi: Vec<f64> = pos.chunks(2).map(|p| p[0] * p[0] + p[1] * p[1]).collect();
//! let mut lap = vec![0.0; phi.len()];
//! evaluate(&particles, &OperatorSettings::default(), MrMode::Variable, OperatorOrder::Second,
//!          Derivative::Laplacian, &phi, &mut lap).unwrap();
//! assert!((lap[210] - 4.0).abs() < 1e-9);
//! ```
//!
//! The same in 3-D: a 12^3 lattice carrying phi = x^2 + y^2 + z^2, whose Laplacian is 6.
//!
//! ```
//! use mrisph::{evaluate, Derivative, MrMode, OperatorOrder, OperatorSettings, ParticleSet, D3};
//!
//! let mut particles = ParticleSet::<D3>::empty();
//! let (mut pos, mut spacing) = (Vec::new(), Vec::new());
//! for k in 0..12 {
//!     for j in 0..12 {
//!         for i in 0..12 {
//!             pos.extend([i, j, k].map(|c| (c as f64 + 0.5) * 0.05));
//!             spacing.push(0.05);
//!         }
//!     }
//! }
//! particles.add(&pos, &spacing).unwrap();
//! let phi: Vec<f64> = pos.chunks(3).map(|p| p.iter().map(|c| c * c).sum()).collect();
//! let mut lap = vec![0.0; phi.len()];
//! evaluate(&particles, &OperatorSettings::default(), MrMode::Variable, OperatorOrder::Second,
//!          Derivative::Laplacian, &phi, &mut lap).unwrap();
//! let centre = 6 * 144 + 6 * 12 + 6;
//! assert!((lap[centre] - 6.0).abs() < 1e-9);
//! ```

#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod cases;
mod error;
pub mod free_surface;
#[allow(unsafe_code)]
pub mod ffi;
pub mod io;
mod kernel;
pub mod kernel_sums;
pub mod layout;
pub mod mr;
pub mod neighbours;
pub mod operators;
pub mod parallel;
mod particles;
pub mod ppe;
pub mod space;
pub mod step;

pub mod walls;

pub use cases::taylor_green;
pub use error::{Error, Result};
pub use mr::{MrMode, Operation, Smoothing, SmoothingRule};
pub use neighbours::{Neighbour, NeighbourList};
pub use operators::{
    evaluate, Derivative, FallbackReport, OperatorOrder, OperatorSettings, Stencils, TaylorWeight,
};
pub use particles::{ParticleKind, ParticleSet, PeriodicBox, MAX_COORDINATE, SPACING_RANGE};
pub use space::{Space, D2, D3};
pub use step::{EnergyBudget, Solver, SolverSettings, SolverStats};
