//! The ISPH time stepper: one projection step in the three MR modes (docs/method.md, "One time
//! step").
//!
//! A [`Solver`] owns a copy of a particle set with its velocity and pressure, the settings, the
//! statistics, a thread pool of its own and every buffer a step needs (reused from step to
//! step). A step runs its phases in order, each in its own module with its own slice of the
//! workspace:
//!
//! | phase | module | reads | writes |
//! | --- | --- | --- | --- |
//! | prediction | `predict.rs` | r^n, u^n | u*, r* |
//! | CFL guard | `guards.rs` | u*, d | - |
//! | projection | `project.rs` | r*, u*, p^n | stencils at r*, p^{n+1}, u^{n+1}, r^{n+1} |
//! | shifting | `shift.rs` | r^{n+1}, u^{n+1}, stencils at r* | r^{n+1}, u^{n+1} (shifted, corrected) |
//! | finiteness guard | `guards.rs` | p, u, r | - |
//!
//! The phases write into an in-flight state (`InFlight`); a step is atomic: it commits the
//! in-flight state only when every phase succeeded, otherwise it returns an error and the
//! solver's state is bitwise as before.

pub mod advance;
mod guards;
mod predict;
mod project;
pub mod settings;
mod shift;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::free_surface::{flag_surface, position_divergence};
use crate::kernel_sums::kernel_density;
use crate::mr::{MrMode, Operation, Smoothing, SmoothingRule};
use crate::neighbours::{grid_pairs, CellGrid};
use crate::parallel::{resolve_threads, thread_pool};
use crate::particles::ParticleSet;
use crate::ppe::PressureHistory;
use crate::space::{Space, D2};
use crate::walls::WallGeometry;

pub use advance::{Advance, AdvanceError, AdvancePolicy, AdvanceReport, Progress, StopReason};
pub use settings::{
    parameter, Choice, FreeSurface, Parameter, ParameterKind, ShiftingSettings, SolverSettings,
    SourceForm, PARAMETERS,
};
pub use shift::{shifting_terms, ShiftingTerms};

/// Accumulated wall time per phase of the step, in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct PhaseTimes {
    /// Prediction: viscous term at r^n, body force, predicted positions.
    pub prediction: f64,
    /// Correction, part 1: stencils at r*, source, matrix assembly.
    pub ppe_build: f64,
    /// Correction, part 2: the PPE solve.
    pub ppe_solve: f64,
    /// Correction, part 3: pressure gradient, velocity filter, velocity and position update.
    pub pressure_gradient: f64,
    /// Particle shifting with the Taylor correction of velocity, and the wall clearance (the
    /// density is computed when read).
    pub shifting: f64,
    /// Output (files written from the solver through the library: VTK and checkpoints).
    pub output: f64,
}

impl PhaseTimes {
    /// The correction phase: PPE build + solve + pressure gradient and update.
    pub fn correction(&self) -> f64 {
        self.ppe_build + self.ppe_solve + self.pressure_gradient
    }

    /// Every phase.
    pub fn total(&self) -> f64 {
        self.prediction + self.correction() + self.shifting + self.output
    }
}

/// Changes of the fluid's kinetic energy E = sum_i rho0 V_i |u_i|^2 / 2 (V_i = d_i^2, joules per
/// metre of depth) caused by each part of the step, summed over successful steps: the budget of
/// docs/method.md ("One time step"). The four parts add up to E(u^{n+1}) - E(u^n) of each step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct EnergyBudget {
    /// Prediction: the viscous term and the body force (u^n -> u*).
    pub prediction: f64,
    /// Projection: the pressure gradient (u* -> u^{n+1} before the filter), with the walls'
    /// no-approach guard.
    pub projection: f64,
    /// The velocity filter (0 where it does not run: the fixed mode by default).
    pub filter: f64,
    /// Shifting: the Taylor correction of the carried velocity (u' = u + grad u . dr at the
    /// default first order), with the wall clearance's removal of approach speeds.
    pub shifting: f64,
}

impl EnergyBudget {
    /// The sum of the four parts: the change of kinetic energy.
    pub fn total(&self) -> f64 {
        self.prediction + self.projection + self.filter + self.shifting
    }

    fn add(&mut self, other: &EnergyBudget) {
        self.prediction += other.prediction;
        self.projection += other.projection;
        self.filter += other.filter;
        self.shifting += other.shifting;
    }
}

/// Statistics a solver keeps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct SolverStats {
    /// Successful steps.
    pub steps: u64,
    /// Steps that failed and were rolled back.
    pub failed_steps: u64,
    /// Wall time per phase, summed over successful and failed steps.
    pub times: PhaseTimes,
    /// PPE iterations of the last step (successful or not).
    pub last_ppe_iterations: usize,
    /// Final relative PPE residual of the last step.
    pub last_ppe_residual: f64,
    /// PPE iterations summed over all successful steps.
    pub total_ppe_iterations: u64,
    /// Largest final relative PPE residual over all successful steps.
    pub max_ppe_residual: f64,
    /// Off-diagonal non-zeros of the last PPE matrix.
    pub last_ppe_nonzeros: usize,
    /// Particles whose stencils fell back to a lower order in the last step (largest over the
    /// stencil families of the step: viscous term, derivatives, source).
    pub last_fallbacks: usize,
    /// Fallbacks summed over all successful steps.
    pub total_fallbacks: u64,
    /// The smoothing rule of the structure (stencils or cell grid) each operation actually
    /// used in the last step, indexed by [`Operation::index`] (None for an operation the step
    /// skipped). The density's is that of its last computation (it is computed when read).
    pub last_rules: [Option<SmoothingRule>; 6],
    /// The kinetic-energy changes of the last step (zero for a step refused before its
    /// shifting phase).
    pub last_energy: EnergyBudget,
    /// The kinetic-energy changes summed over all successful steps.
    pub energy: EnergyBudget,
}

/// The smoothing rule of each operation in one step (the mode's table with the overrides of
/// the settings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rules {
    /// PPE Laplacian and pressure gradient (the derivative stencils at r*).
    pub derivative: SmoothingRule,
    /// Viscous Laplacian at r^n.
    pub viscous: SmoothingRule,
    /// PPE source.
    pub source: SmoothingRule,
    /// Fickian shifting.
    pub shifting: SmoothingRule,
}

#[cfg(test)]
impl Rules {
    /// The hybrid mode's rules without overrides (the phases' unit tests).
    pub(crate) const HYBRID: Rules = Rules {
        derivative: SmoothingRule::PairMean,
        viscous: SmoothingRule::PairMean,
        source: SmoothingRule::Large,
        shifting: SmoothingRule::Large,
    };
}

/// What every phase of one step reads.
pub(crate) struct StepInput<'a, S: Space = D2> {
    /// The particles at r^n.
    pub particles: &'a ParticleSet<S>,
    /// Their smoothing lengths.
    pub smoothing: &'a Smoothing,
    /// The settings.
    pub settings: &'a SolverSettings,
    /// The smoothing rule of each operation.
    pub rules: Rules,
    /// The time step.
    pub dt: f64,
    /// The walls' geometry.
    pub walls: &'a WallGeometry<S>,
    /// Which particles are fluid particles: empty when every particle is (no wall).
    pub fluid: &'a [bool],
    /// Each wall particle's acceleration (u_w - u_w,previous) / dt: empty without walls.
    pub wall_acceleration: &'a [S::Vector],
    /// Whether free-surface particles are detected.
    pub free_surface: bool,
    /// theta: the PPE lives at r^n + theta dt u* (the setting that applies to this set).
    pub ppe_position_fraction: f64,
    /// epsilon of the velocity filter in this mode (0: off).
    pub filter_epsilon: f64,
}

#[cfg(test)]
impl<'a> StepInput<'a, D2> {
    /// The input of the phases' unit tests: no walls, no free surface, the study's PPE
    /// positions, the hybrid mode's velocity filter where the derivatives use the pair mean.
    pub(crate) fn without_walls(
        particles: &'a ParticleSet,
        smoothing: &'a Smoothing,
        settings: &'a SolverSettings,
        rules: Rules,
        dt: f64,
    ) -> Self {
        static NO_WALLS: WallGeometry = WallGeometry::NONE;
        StepInput {
            particles,
            smoothing,
            settings,
            rules,
            dt,
            walls: &NO_WALLS,
            fluid: &[],
            wall_acceleration: &[],
            free_surface: false,
            ppe_position_fraction: 1.0,
            // The hybrid mode's filter wherever the derivatives use the pair mean.
            filter_epsilon: if rules.derivative == SmoothingRule::PairMean {
                settings.hyperviscosity
            } else {
                0.0
            },
        }
    }
}

impl<S: Space> StepInput<'_, S> {
    /// Whether particle i is a fluid particle.
    #[inline]
    pub fn is_fluid(&self, i: usize) -> bool {
        self.fluid.is_empty() || self.fluid[i]
    }

    /// Whether the PPE source takes back (1/theta - 1) div u^n at r^n (theta below 1 with
    /// `ppe_carried_divergence` and the high-order source; docs/method.md, deviation 11).
    pub(crate) fn removes_carried_divergence(&self) -> bool {
        let s = self.settings;
        self.ppe_position_fraction < 1.0
            && s.ppe_carried_divergence
            && s.source_form == SourceForm::HighOrder
    }
}

/// The state a step builds before it is committed: positions, velocities and pressure.
#[derive(Debug, Default)]
pub(crate) struct InFlight<S: Space = D2> {
    /// Positions: r* after the prediction, r^{n+1} after the correction and shifting.
    pub star: ParticleSet<S>,
    /// Predicted velocity u*, one column per axis.
    pub u_star: S::Columns,
    /// New velocity u^{n+1}, one column per axis.
    pub u_new: S::Columns,
    /// New pressure p^{n+1} (holds the warm start p^n before the solve).
    pub pressure: Vec<f64>,
    /// Free-surface flags at r* (empty when detection is off).
    pub surface: Vec<bool>,
    /// The particles that serve as neighbours of the fluid: every fluid particle and the wet
    /// wall particles (empty when every particle does: no wall).
    pub usable: Vec<bool>,
    /// The dry wall particles (p = 0; empty without walls).
    pub dry: Vec<bool>,
    /// The divergence of u^n at r^n on the source rule, where the source removes it
    /// ([`StepInput::removes_carried_divergence`]).
    pub carried: Vec<f64>,
    /// Whether the prediction's viscous fit filled `carried` this step (the two fits share
    /// their rule and pairs).
    pub carried_fitted: bool,
}

/// The buffers of one step, one slice per phase, reused between steps.
#[derive(Debug, Default)]
struct Workspace<S: Space> {
    flight: InFlight<S>,
    /// The cell grid of the list-free passes (viscous term, source, shifting), shared by the
    /// phases, which use it one after the other: one set of buffers (about 64 bytes per
    /// particle) instead of three.
    grid: CellGrid<S>,
    predict: predict::PredictWork,
    project: project::ProjectWork<S>,
    shift: shift::ShiftWork<S>,
}

/// Zeroed velocity columns for n particles.
fn columns<S: Space>(n: usize) -> S::Columns {
    let mut c = S::Columns::default();
    for column in c.as_mut() {
        column.resize(n, 0.0);
    }
    c
}

/// The kernel-sum density of a state with the rule it was computed on.
#[derive(Debug, Clone)]
struct Density {
    values: Vec<f64>,
    rule: SmoothingRule,
}

/// An ISPH solver over one particle set, in 2-D (`Solver`, `Solver<D2>`) or 3-D
/// (`Solver<D3>`).
#[derive(Debug)]
pub struct Solver<S: Space = D2> {
    particles: ParticleSet<S>,
    smoothing: Smoothing,
    /// Velocity, one column per axis.
    u: S::Columns,
    pressure: Vec<f64>,
    /// The pressures of earlier steps, for the PPE's extrapolated warm start.
    pressure_history: PressureHistory,
    /// The kernel-sum density at the current positions, computed when first read (it feeds
    /// nothing in the step).
    density: OnceLock<Density>,
    /// The free-surface flags at the current positions, computed when first read.
    surface: OnceLock<Vec<bool>>,
    /// The walls' geometry (fixed: walls translate rigidly).
    walls: WallGeometry<S>,
    /// Which particles are fluid (empty without walls).
    fluid: Vec<bool>,
    /// The wall particles' velocity at the last step (for their acceleration).
    wall_velocity: Vec<S::Vector>,
    wall_acceleration: Vec<S::Vector>,
    time: f64,
    mode: MrMode,
    settings: SolverSettings,
    stats: SolverStats,
    /// Seconds spent writing output through functions that only read the solver (f64 bits).
    output_seconds: AtomicU64,
    /// Set when the next step must build a new multigrid hierarchy and start from the last
    /// pressure alone (a checkpoint was written: a run restarted from it has neither a
    /// hierarchy to reuse nor earlier pressures).
    multigrid_stale: AtomicBool,
    pool: Arc<rayon::ThreadPool>,
    threads: usize,
    work: Workspace<S>,
}

impl<S: Space> Solver<S> {
    /// A solver over a copy of `particles`, at rest, zero pressure, time 0, hybrid mode,
    /// default settings and one thread. A set with walls is checked first
    /// ([`WallGeometry::validate`]: fluid present, no fluid inside a wall, walls deep enough,
    /// no wall across a periodic axis); on failure the error names the place.
    pub fn new(particles: &ParticleSet<S>) -> Result<Self> {
        if particles.is_empty() {
            return Err(Error::InvalidArgument("the particle set is empty".into()));
        }
        let settings = SolverSettings::for_space::<S>();
        let n = particles.len();
        let smoothing = Smoothing::new(particles.spacing(), settings.operators.smoothing_ratio)?;
        let walls = WallGeometry::new(particles, &smoothing)?;
        walls.validate(particles, &smoothing)?;
        let fluid = if particles.wall_count() > 0 {
            (0..n).map(|i| particles.is_fluid(i)).collect()
        } else {
            Vec::new()
        };
        Ok(Self {
            particles: particles.clone(),
            smoothing,
            u: columns::<S>(n),
            pressure: vec![0.0; n],
            pressure_history: PressureHistory::default(),
            density: OnceLock::new(),
            surface: OnceLock::new(),
            walls,
            fluid,
            wall_velocity: Vec::new(),
            wall_acceleration: Vec::new(),
            time: 0.0,
            mode: MrMode::Hybrid,
            settings,
            stats: SolverStats::default(),
            output_seconds: AtomicU64::new(0),
            multigrid_stale: AtomicBool::new(false),
            pool: Arc::new(thread_pool(1)?),
            threads: 1,
            work: Workspace::default(),
        })
    }

    /// A solver from saved parts (a checkpoint): the velocity (one column per axis) and the
    /// pressure.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_parts(
        particles: ParticleSet<S>,
        velocity: S::Columns,
        pressure: Vec<f64>,
        time: f64,
        mode: MrMode,
        settings: SolverSettings,
        stats: SolverStats,
        threads: usize,
    ) -> Result<Self> {
        let mut solver = Solver::new(&particles)?;
        solver.set_settings(settings)?;
        solver.set_threads(threads.max(1))?;
        let n = particles.len();
        if velocity.as_ref().iter().any(|f| f.len() != n)
            || pressure.len() != n
            || !time.is_finite()
        {
            return Err(Error::InvalidArgument("inconsistent saved state".into()));
        }
        solver.u = velocity;
        solver.pressure = pressure;
        solver.time = time;
        solver.mode = mode;
        solver.output_seconds = AtomicU64::new(stats.times.output.to_bits());
        solver.stats = SolverStats {
            times: PhaseTimes {
                output: 0.0,
                ..stats.times
            },
            ..stats
        };
        Ok(solver)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Always false: a solver holds at least one particle.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// The particles at the current positions (in a periodic set, positions are not wrapped:
    /// use [`ParticleSet::wrapped`] for positions in the box).
    pub fn particles(&self) -> &ParticleSet<S> {
        &self.particles
    }

    /// Velocity, one column per axis (u, v[, w]).
    pub fn velocity(&self) -> &[Vec<f64>] {
        self.u.as_ref()
    }

    /// Pressure (zero volume-weighted mean).
    pub fn pressure(&self) -> &[f64] {
        &self.pressure
    }

    /// Density by kernel summation at the current positions, rho_i = sum_j m_j W_ij + m_i W(0)
    /// on the MR mode's density rule. Computed when first read after a change, on the solver's
    /// threads (nothing in a step needs it).
    pub fn density(&self) -> &[f64] {
        &self.density_state().values
    }

    fn density_state(&self) -> &Density {
        self.density.get_or_init(|| {
            let rule = self.mode.rule(Operation::Density);
            let mut grid = CellGrid::empty();
            let mut values = vec![0.0; self.len()];
            // Every step built grids for the same positions and smoothing lengths, and a
            // mode, settings or position change recomputes the density first, so this cannot
            // fail; NaN would show it did.
            self.pool.install(|| {
                match grid_pairs(rule, &mut grid, &self.particles, &self.smoothing) {
                    Ok(pairs) => kernel_density(
                        &self.particles,
                        &self.smoothing,
                        rule,
                        &pairs,
                        self.settings.density,
                        &mut values,
                    ),
                    Err(_) => values.fill(f64::NAN),
                }
            });
            Density {
                values,
                rule: grid.rule().unwrap_or(rule),
            }
        })
    }

    /// Whether free-surface particles are detected in the current settings.
    pub fn detects_free_surface(&self) -> bool {
        match self.settings.free_surface {
            FreeSurface::On => true,
            FreeSurface::Off => false,
            FreeSurface::Auto => !self
                .particles
                .periodic()
                .is_some_and(|b| b.axes.as_ref().iter().all(|&a| a)),
        }
    }

    /// The free-surface flags at the current positions (all false when detection is off; wall
    /// particles are never flagged). Computed when first read after a change, on the solver's
    /// threads.
    pub fn free_surface(&self) -> &[bool] {
        self.surface.get_or_init(|| {
            let n = self.len();
            if !self.detects_free_surface() {
                return vec![false; n];
            }
            let mut grid = CellGrid::empty();
            let mut div = vec![0.0; n];
            let mut flags = vec![false; n];
            let threshold = self.settings.free_surface_threshold;
            self.pool.install(|| {
                // The grid was built for these positions by the step (or the set is new and
                // was checked), so this cannot fail; no flag would show it did.
                if let Ok(pairs) = grid_pairs(
                    SmoothingRule::Large,
                    &mut grid,
                    &self.particles,
                    &self.smoothing,
                ) {
                    position_divergence(&self.particles, &self.smoothing, &pairs, &mut div);
                    flag_surface(
                        &self.particles,
                        &self.smoothing,
                        &pairs,
                        &div,
                        threshold,
                        &mut Vec::new(),
                        &mut flags,
                    );
                }
            });
            flags
        })
    }

    /// The walls' geometry.
    pub fn walls(&self) -> &WallGeometry<S> {
        &self.walls
    }

    /// A time step that keeps the step stable: the smallest of the CFL limit
    /// `cfl` d_i / |u_i| over the particles (wall particles included where they move), the
    /// viscous limit 0.125 d_min^2 / nu and the body-force limit cfl sqrt(d_min / |g|) (a
    /// particle starting from rest falls cfl^2 d_min / 2 in it).
    /// Fails when nothing limits the step (fluid at rest, no body force, no viscosity) or
    /// `cfl` is not in (0, 1].
    pub fn suggest_dt(&self, cfl: f64) -> Result<f64> {
        if !(cfl > 0.0 && cfl <= 1.0) {
            return Err(Error::InvalidArgument(format!(
                "CFL number {cfl} must lie in (0, 1]"
            )));
        }
        let d = self.particles.spacing();
        let d_min = d.iter().copied().fold(f64::INFINITY, f64::min);
        let u = self.u.as_ref();
        let advective = (0..self.len())
            .map(|i| {
                let speed = S::length(&S::vector(|a| u[a][i]));
                if speed > 0.0 {
                    cfl * d[i] / speed
                } else {
                    f64::INFINITY
                }
            })
            .fold(f64::INFINITY, f64::min);
        let nu = self.settings.viscosity;
        let viscous = if nu > 0.0 {
            0.125 * d_min * d_min / nu
        } else {
            f64::INFINITY
        };
        let g = S::length(&self.settings.gravity_in::<S>());
        let body = if g > 0.0 {
            cfl * (d_min / g).sqrt()
        } else {
            f64::INFINITY
        };
        let dt = advective.min(viscous).min(body);
        if !dt.is_finite() {
            return Err(Error::InvalidArgument(
                "nothing limits the time step (fluid at rest, no body force, no viscosity): \
                 choose dt from the flow you expect"
                    .into(),
            ));
        }
        Ok(dt)
    }

    /// Simulated time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The MR mode.
    pub fn mode(&self) -> MrMode {
        self.mode
    }

    /// Sets the MR mode.
    pub fn set_mode(&mut self, mode: MrMode) {
        if mode != self.mode {
            self.density = OnceLock::new();
        }
        self.surface = OnceLock::new();
        self.mode = mode;
        self.work.project.invalidate_multigrid();
        self.pressure_history.clear();
    }

    /// The settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// Replaces the settings after validating them; on error nothing changes.
    pub fn set_settings(&mut self, settings: SolverSettings) -> Result<()> {
        settings.validate()?;
        if S::D == 2 && settings.gravity[2] != 0.0 {
            return Err(Error::InvalidArgument(format!(
                "gravity z component {} set for a 2-D solver (only a 3-D solver has a z axis)",
                settings.gravity[2]
            )));
        }
        if settings.free_surface_threshold >= S::D as f64 {
            return Err(Error::InvalidArgument(format!(
                "free-surface threshold {} must lie below {} for a {} solver (the divergence \
                 of position in a full support)",
                settings.free_surface_threshold,
                S::D,
                S::NAME
            )));
        }
        if S::D == 3 && settings.free_surface_threshold <= 2.0 {
            // A flat 3-D surface has div r of about 2: below it no surface particle would be a
            // candidate (the 2-D default 1.75 carried into a 3-D solver would do that).
            return Err(Error::InvalidArgument(format!(
                "free-surface threshold {} is at or below 2, the divergence of position on a \
                 flat 3-D surface, so no surface particle would be found: use 2.75 (the 3-D \
                 default, SolverSettings::for_space::<D3>())",
                settings.free_surface_threshold
            )));
        }
        let smoothing =
            Smoothing::new(self.particles.spacing(), settings.operators.smoothing_ratio)?;
        if settings.operators.smoothing_ratio != self.settings.operators.smoothing_ratio
            && self.particles.wall_count() > 0
        {
            // The walls' depth is checked against the widest support, which k sets.
            let walls = WallGeometry::new(&self.particles, &smoothing)?;
            walls.validate(&self.particles, &smoothing)?;
            self.walls = walls;
        }
        if settings.density != self.settings.density
            || settings.operators.smoothing_ratio != self.settings.operators.smoothing_ratio
        {
            self.density = OnceLock::new();
        }
        if settings.operators != self.settings.operators {
            // Other stencils make another matrix: its own hierarchy.
            self.work.project.invalidate_multigrid();
        }
        self.surface = OnceLock::new();
        self.settings = settings;
        self.smoothing = smoothing;
        Ok(())
    }

    /// Sets one parameter of [`PARAMETERS`] by its code; on error nothing changes.
    pub fn set_parameter(&mut self, code: i32, value: f64) -> Result<()> {
        let settings = self.settings.with(code, value)?;
        self.set_settings(settings)
    }

    /// Reads one parameter of [`PARAMETERS`] by its code.
    pub fn parameter(&self, code: i32) -> Result<f64> {
        parameter(code)
            .map(|p| (p.get)(&self.settings))
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "unknown parameter {code} (see the MRISPH_PARAM_* constants)"
                ))
            })
    }

    /// The number of worker threads of the solver's own pool.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Sets the number of worker threads of the solver's own pool (default 1; 0 means every
    /// core the process may use). Results are bitwise identical whatever the count.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        let n = resolve_threads(threads)?;
        if n != self.threads {
            self.pool = Arc::new(thread_pool(n)?);
            self.threads = n;
        }
        Ok(())
    }

    /// Runs `f` on the solver's thread pool.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }

    /// The statistics (with the output time recorded so far).
    pub fn stats(&self) -> SolverStats {
        let mut stats = self.stats;
        stats.times.output = f64::from_bits(self.output_seconds.load(Ordering::Relaxed));
        stats.last_rules[Operation::Density.index()] = self.density.get().map(|d| d.rule);
        stats
    }

    /// Adds the time spent writing output for this solver (the library's writers call it).
    pub fn record_output_time(&self, seconds: f64) {
        let _ = self
            .output_seconds
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |bits| {
                Some((f64::from_bits(bits) + seconds).to_bits())
            });
    }

    /// Makes the next step start its PPE as a run restarted from a checkpoint does: with a new
    /// multigrid hierarchy instead of the last one (`SolverSettings::ppe_multigrid_reuse`) and
    /// from the last pressure alone instead of the extrapolation through earlier ones
    /// (`SolverSettings::ppe_warm_start_order`; a checkpoint saves only the last pressure).
    /// Writing a checkpoint calls it, so that the run goes on as one restarted from the
    /// checkpoint does. (A failed step leaves the hierarchy and the earlier pressures as it
    /// found them; setting the mode, the positions or other operator settings renews the
    /// hierarchy; setting the pressure, the positions or the mode forgets the earlier
    /// pressures, setting the velocity or the settings does not.)
    pub fn renew_multigrid(&self) {
        self.multigrid_stale.store(true, Ordering::Relaxed);
    }

    /// Sets the velocity (interleaved u0, v0, u1, v1, ...); every value must be finite.
    pub fn set_velocity(&mut self, interleaved: &[f64]) -> Result<()> {
        self.check_field("velocity", interleaved, S::D)?;
        let u = self.u.as_mut();
        for (k, c) in interleaved.chunks_exact(S::D).enumerate() {
            for a in 0..S::D {
                u[a][k] = c[a];
            }
        }
        Ok(())
    }

    /// Sets the positions (interleaved); every value must be finite. In a set with walls the
    /// wall geometry is rebuilt and checked as by [`Solver::new`]; on error nothing changes.
    pub fn set_positions(&mut self, interleaved: &[f64]) -> Result<()> {
        self.check_field("positions", interleaved, S::D)?;
        let mut particles = self.particles.clone();
        let x = particles.coords_mut();
        for (k, c) in interleaved.chunks_exact(S::D).enumerate() {
            for a in 0..S::D {
                x[a][k] = c[a];
            }
        }
        if particles.wall_count() > 0 {
            let walls = WallGeometry::new(&particles, &self.smoothing)?;
            walls.validate(&particles, &self.smoothing)?;
            self.walls = walls;
        }
        self.particles = particles;
        self.density = OnceLock::new();
        self.surface = OnceLock::new();
        self.work.project.invalidate_multigrid();
        self.pressure_history.clear();
        Ok(())
    }

    /// Sets the pressure (the warm start of the next PPE solve); every value must be finite.
    pub fn set_pressure(&mut self, values: &[f64]) -> Result<()> {
        self.check_field("pressure", values, 1)?;
        self.pressure.copy_from_slice(values);
        self.pressure_history.clear();
        Ok(())
    }

    fn check_field(&self, what: &'static str, values: &[f64], width: usize) -> Result<()> {
        let n = self.len();
        if values.len() != width * n {
            return Err(Error::LengthMismatch {
                what,
                expected: width * n,
                actual: values.len(),
            });
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidParticle {
                index: k / width,
                reason: format!("{what} value {} is not finite", values[k]),
            });
        }
        Ok(())
    }

    /// The smoothing rule the solver uses for an operation in the current mode and settings.
    pub fn rule(&self, op: Operation) -> SmoothingRule {
        match op {
            Operation::PpeSource => self.settings.source_rule.unwrap_or(self.mode.rule(op)),
            Operation::Shifting => self.settings.shifting.rule.unwrap_or(self.mode.rule(op)),
            _ => self.mode.rule(op),
        }
    }

    fn rules(&self) -> Rules {
        let derivative = self.rule(Operation::PpeLaplacian);
        debug_assert_eq!(derivative, self.rule(Operation::PressureGradient));
        Rules {
            derivative,
            viscous: self.rule(Operation::Viscosity),
            source: self.rule(Operation::PpeSource),
            shifting: self.rule(Operation::Shifting),
        }
    }

    /// Advances the flow by `dt` (one projection step) on the solver's threads. On error the
    /// state is unchanged.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "time step {dt} must be finite and positive"
            )));
        }
        let pool = Arc::clone(&self.pool);
        match pool.install(|| self.try_step(dt)) {
            Ok(()) => {
                self.commit(dt);
                Ok(())
            }
            Err(e) => {
                // The next attempt sees the multigrid hierarchy as this one found it.
                self.work.project.discard_multigrid();
                self.stats.failed_steps += 1;
                Err(e)
            }
        }
    }

    /// Runs the phases of a step into the workspace; commits nothing.
    fn try_step(&mut self, dt: f64) -> Result<()> {
        // The wall particles' acceleration since the last step (their velocity is prescribed).
        // Before the first committed step there is no previous velocity: no acceleration
        // (wall_velocity is written by commit only, so a failed step leaves it as it was).
        self.wall_acceleration.clear();
        if !self.fluid.is_empty() {
            let n = self.len();
            let previous = &self.wall_velocity;
            let u = self.u.as_ref();
            self.wall_acceleration
                .extend((0..n).map(|i| match previous.get(i) {
                    Some(u0) if previous.len() == n => S::vector(|a| (u[a][i] - u0[a]) / dt),
                    _ => S::Vector::default(),
                }));
        }
        let input = StepInput {
            particles: &self.particles,
            smoothing: &self.smoothing,
            settings: &self.settings,
            rules: self.rules(),
            dt,
            walls: &self.walls,
            fluid: &self.fluid,
            wall_acceleration: &self.wall_acceleration,
            free_surface: self.detects_free_surface(),
            ppe_position_fraction: if self.detects_free_surface() || self.mode == MrMode::Variable {
                self.settings.ppe_position_fraction_other
            } else {
                self.settings.ppe_position_fraction
            },
            filter_epsilon: match self.mode {
                MrMode::Fixed => self.settings.hyperviscosity_fixed,
                MrMode::Variable => self.settings.hyperviscosity_variable,
                MrMode::Hybrid => self.settings.hyperviscosity,
            },
        };
        let w = &mut self.work;
        if self.multigrid_stale.swap(false, Ordering::Relaxed) {
            w.project.invalidate_multigrid();
            self.pressure_history.clear();
        }
        let stats = &mut self.stats;
        // A step refused before the shifting phase leaves a zero budget, not the last one.
        stats.last_energy = EnergyBudget::default();
        let mut clock = Clock::start();
        let energy_start = kinetic_energy(&input, self.u.as_ref());

        let viscous = predict::predict(
            &input,
            self.u.as_ref(),
            &mut w.predict,
            &mut w.grid,
            &mut w.flight,
        )?;
        stats.last_rules[Operation::Viscosity.index()] = viscous.rule;
        let energy_predicted = kinetic_energy(&input, w.flight.u_star.as_ref());
        stats.times.prediction += clock.lap();
        guards::check_cfl(&input, &w.flight)?;

        let built = project::build(
            &input,
            self.u.as_ref(),
            &mut w.flight,
            &mut w.project,
            &mut w.grid,
        );
        stats.times.ppe_build += clock.lap();
        let built = built?;
        stats.last_rules[Operation::PpeSource.index()] = built.source_rule;
        stats.last_rules[Operation::PpeLaplacian.index()] = built.derivative_rule;
        let reports = [viscous.fallbacks, built.derivative, built.source];
        stats.last_fallbacks = reports.iter().map(|r| r.total()).max().unwrap_or(0);
        guards::check_fallbacks(&input, &reports)?;
        project::assemble(&input, &w.flight, &mut w.project);
        stats.times.ppe_build += clock.lap();

        let extrapolated = self.pressure_history.warm_start(
            self.settings.ppe_warm_start_order,
            self.time,
            &self.pressure,
            self.time + dt,
            &mut w.flight.pressure,
        );
        let last = extrapolated.then_some(&self.pressure[..]);
        let solved = project::solve(&input, &mut w.flight, &mut w.project, last);
        stats.times.ppe_solve += clock.lap();
        stats.last_ppe_iterations = solved.iterations;
        stats.last_ppe_residual = solved.relative_residual;
        stats.last_ppe_nonzeros = solved.nonzeros;
        guards::check_ppe(&input, &solved)?;

        let corrected = project::correct(
            &input,
            self.u.as_ref(),
            &mut w.flight,
            &mut w.project,
            &mut w.grid,
        )?;
        stats.last_rules[Operation::PressureGradient.index()] = corrected.rule;
        let energy_corrected = kinetic_energy(&input, w.flight.u_new.as_ref());
        stats.times.pressure_gradient += clock.lap();
        guards::check_corrected(&input, &w.flight)?;

        let shifting = shift::shift(
            &input,
            w.project.derivative(),
            &mut w.flight,
            &mut w.shift,
            &mut w.grid,
        );
        let shifting = shifting.and_then(|rule| {
            shift::keep_clear_of_walls(
                &input,
                self.u.as_ref(),
                &mut w.flight,
                &mut w.shift,
                &mut w.grid,
            )
            .map(|_| rule)
        });
        stats.times.shifting += clock.lap();
        stats.last_rules[Operation::Shifting.index()] = shifting?;
        stats.last_energy = EnergyBudget {
            prediction: energy_predicted - energy_start,
            projection: corrected.energy_before_filter - energy_predicted,
            filter: energy_corrected - corrected.energy_before_filter,
            shifting: kinetic_energy(&input, w.flight.u_new.as_ref()) - energy_corrected,
        };

        // The walls' extended velocities served the operators; they keep their own.
        let (u_new, u) = (w.flight.u_new.as_mut(), self.u.as_ref());
        for i in (0..self.fluid.len()).filter(|&i| !self.fluid[i]) {
            for a in 0..S::D {
                u_new[a][i] = u[a][i];
            }
        }
        guards::check_finite(&w.flight)?;
        guards::check_domain(&input, &w.flight)
    }

    /// Makes the in-flight state the new state.
    fn commit(&mut self, dt: f64) {
        self.work.project.commit_multigrid();
        let f = &mut self.work.flight;
        std::mem::swap(&mut self.u, &mut f.u_new);
        std::mem::swap(&mut self.pressure, &mut f.pressure);
        // p^n joins the history; the buffer of the oldest pressure goes back to the flight.
        self.pressure_history.push(self.time, &mut f.pressure);
        std::mem::swap(&mut self.particles, &mut f.star);
        self.density = OnceLock::new();
        self.surface = OnceLock::new();
        if !self.fluid.is_empty() {
            self.wall_velocity.clear();
            let u = self.u.as_ref();
            self.wall_velocity
                .extend((0..self.len()).map(|i| S::vector(|a| u[a][i])));
        }
        self.time += dt;
        let st = &mut self.stats;
        st.steps += 1;
        st.total_ppe_iterations += st.last_ppe_iterations as u64;
        st.max_ppe_residual = st.max_ppe_residual.max(st.last_ppe_residual);
        st.total_fallbacks += st.last_fallbacks as u64;
        let last = st.last_energy;
        st.energy.add(&last);
    }
}

/// The fluid's kinetic energy sum_i rho0 V_i |u_i|^2 / 2 for the velocity (u, v) (V_i = d_i^2 at
/// r^n; the volumes do not change in a step).
pub(crate) fn kinetic_energy<S: Space>(input: &StepInput<'_, S>, u: &[Vec<f64>]) -> f64 {
    let spacing = input.particles.spacing();
    // Serial, so that the figure does not depend on the threads (an O(n) pass, small next to
    // the step).
    let sum: f64 = (0..u[0].len())
        .filter(|&i| input.is_fluid(i))
        .map(|i| S::volume(spacing[i]) * S::norm2(&S::vector(|a| u[a][i])))
        .sum();
    0.5 * input.settings.density * sum
}

/// Measures the wall time of consecutive phases.
struct Clock(Instant);

impl Clock {
    fn start() -> Self {
        Clock(Instant::now())
    }

    /// Seconds since the start or the last lap.
    fn lap(&mut self) -> f64 {
        let now = Instant::now();
        let seconds = (now - self.0).as_secs_f64();
        self.0 = now;
        seconds
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::PeriodicBox;
    use crate::space::D3;

    /// A 3-D solver starts with the 3-D free-surface threshold and refuses the 2-D default
    /// (with which no flat 3-D surface would be found), its settings left as they were.
    #[test]
    fn a_3d_solver_refuses_the_2d_surface_threshold() {
        let d = 0.1;
        let (mut pos, mut spacing) = (Vec::new(), Vec::new());
        for k in 0..6 {
            for j in 0..6 {
                for i in 0..6 {
                    pos.extend([i, j, k].map(|c| (c as f64 + 0.5) * d));
                    spacing.push(d);
                }
            }
        }
        let mut p = ParticleSet::<D3>::empty();
        p.add(&pos, &spacing).unwrap();
        p.set_periodic(Some(PeriodicBox::new([0.0; 3], [0.6; 3]).unwrap()));
        let mut s = Solver::new(&p).unwrap();
        assert_eq!(s.settings().free_surface_threshold, 2.75);
        let err = s.set_settings(SolverSettings::default()).unwrap_err();
        assert!(err.to_string().contains("flat 3-D surface"), "{err}");
        assert_eq!(s.settings().free_surface_threshold, 2.75);
        assert!(s.set_parameter(26, 2.5).is_ok());
    }
}
