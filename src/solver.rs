//! The ISPH time stepper: one projection step in the three MR modes (method.md §4).
//!
//! A [`Solver`] owns a copy of a particle set with its velocity, pressure and density, the
//! settings, the accumulated statistics and every buffer a step needs (reused from step to step).
//! A step is atomic: it computes into work buffers and commits only when the PPE converged and
//! every value is finite; otherwise it returns an error and the state is bitwise as before.

use std::sync::OnceLock;
use std::time::Instant;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mr::{MrMode, Operation, Smoothing, SmoothingRule};
use crate::neighbours::{CellGrid, GridPairs};
use crate::operators::{
    fused_derivatives, FallbackReport, OperatorOrder, OperatorSettings, StencilLevel, Stencils,
};
use crate::particles::ParticleSet;
use crate::ppe::{PpeMatrix, PpeSolverKind, PpeWork};
use crate::shifting::{
    kernel_density, shifting_terms, ShiftingSettings, ShiftingTerms, SHIFTING_TERMS_WIDTH,
};

/// How the PPE source (the density rate of the predicted velocity) is discretised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SourceForm {
    /// Drho/Dt = -rho0 <div u*> with the high-order divergence (HS source; default).
    HighOrder,
    /// The classical kernel-gradient form sum_j m_j (u_i - u_j) . grad_i W_ij (zeroth order,
    /// for comparison: method.md §7 shows it is too inaccurate).
    KernelGradient,
}

/// Every setting of a solver, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Reference density rho0 in kg/m^3 (default 1000).
    pub density: f64,
    /// Kinematic viscosity nu in m^2/s (default 1e-6).
    pub viscosity: f64,
    /// Body force per unit mass (g_x, g_y) in m/s^2 (default 0, 0).
    pub gravity: [f64; 2],
    /// Relative residual the PPE solve must reach (default 1e-8).
    pub ppe_tolerance: f64,
    /// Iteration limit of the iterative PPE solver (default 2000).
    pub ppe_max_iterations: usize,
    /// The PPE solver (default BiCGSTAB with the AMG preconditioner).
    pub ppe_solver: PpeSolverKind,
    /// Discretisation of the PPE source (default high order).
    pub source_form: SourceForm,
    /// Smoothing rule of the PPE source; `None` takes the MR mode's table.
    pub source_rule: Option<SmoothingRule>,
    /// Particle shifting.
    pub shifting: ShiftingSettings,
    /// epsilon of a scale-selective velocity filter applied after the correction in modes whose
    /// derivatives use the pair mean (variable, hybrid): u <- u - epsilon L(L u) / A_ii^2 with L
    /// the derivative family's Laplacian. It damps particle-scale modes by about epsilon per
    /// step and smooth fields by a factor (k h)^4 less. With pair-mean operators the discrete
    /// projection amplifies some particle-scale modes by about 0.4 % per step; the filter
    /// outweighs that (default 0.01; 0: off).
    pub hyperviscosity: f64,
    /// The differential operators (smoothing ratio, weight, condition limit).
    pub operators: OperatorSettings,
    /// Largest CFL number dt |u*| / d a step may have (default 1: no particle may move more than
    /// its spacing in one step; the CFL rule of method.md §4 uses 0.15).
    pub max_cfl: f64,
    /// Largest fraction of particles whose stencils may fall back to a lower order before a
    /// step is refused as too disordered (default 0.1; 1 never refuses).
    pub max_fallback_fraction: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            density: 1000.0,
            viscosity: 1e-6,
            gravity: [0.0, 0.0],
            ppe_tolerance: 1e-8,
            ppe_max_iterations: 2000,
            ppe_solver: PpeSolverKind::BiCgStabAmg,
            source_form: SourceForm::HighOrder,
            source_rule: None,
            shifting: ShiftingSettings::default(),
            hyperviscosity: 0.01,
            operators: OperatorSettings::default(),
            max_cfl: 1.0,
            max_fallback_fraction: 0.1,
        }
    }
}

impl SolverSettings {
    /// Checks every setting against its documented range.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_normal() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::InvalidArgument(format!(
                    "{name} = {v} must be finite and positive"
                )))
            }
        };
        let non_negative = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::InvalidArgument(format!(
                    "{name} = {v} must be finite and non-negative"
                )))
            }
        };
        positive("density", self.density)?;
        non_negative("viscosity", self.viscosity)?;
        for g in self.gravity {
            if !g.is_finite() {
                return Err(Error::InvalidArgument(format!("gravity {g} is not finite")));
            }
        }
        if !(self.ppe_tolerance.is_normal() && self.ppe_tolerance > 0.0 && self.ppe_tolerance < 1.0)
        {
            return Err(Error::InvalidArgument(format!(
                "PPE tolerance {} must lie in (0, 1)",
                self.ppe_tolerance
            )));
        }
        if self.ppe_max_iterations == 0 {
            return Err(Error::InvalidArgument(
                "PPE iteration limit must be at least 1".into(),
            ));
        }
        non_negative("shifting coefficient", self.shifting.coefficient)?;
        non_negative(
            "own-scale shifting coefficient",
            self.shifting.own_scale_coefficient,
        )?;
        positive("shifting limit", self.shifting.max_fraction)?;
        non_negative("anti-clumping weight", self.shifting.anti_clumping_weight)?;
        if !(self.shifting.separation_coefficient.is_finite()
            && (0.0..=1.0).contains(&self.shifting.separation_coefficient))
        {
            return Err(Error::InvalidArgument(format!(
                "separation coefficient {} must lie in [0, 1]",
                self.shifting.separation_coefficient
            )));
        }
        if !(self.shifting.separation_threshold.is_finite()
            && (0.0..=1.0).contains(&self.shifting.separation_threshold))
        {
            return Err(Error::InvalidArgument(format!(
                "separation threshold {} must lie in [0, 1]",
                self.shifting.separation_threshold
            )));
        }
        positive("CFL limit", self.max_cfl)?;
        if !(self.hyperviscosity.is_finite() && (0.0..=0.5).contains(&self.hyperviscosity)) {
            return Err(Error::InvalidArgument(format!(
                "hyperviscosity {} must lie in [0, 0.5]",
                self.hyperviscosity
            )));
        }
        if !(self.max_fallback_fraction.is_finite()
            && (0.0..=1.0).contains(&self.max_fallback_fraction))
        {
            return Err(Error::InvalidArgument(format!(
                "fallback fraction {} must lie in [0, 1]",
                self.max_fallback_fraction
            )));
        }
        self.operators.validate()
    }
}

/// Accumulated wall time per phase of the step, in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhaseTimes {
    /// Prediction: viscous stencils at r^n, viscous term, gravity, predicted positions.
    pub prediction: f64,
    /// Correction, part 1: neighbour lists and stencils at r*, source, matrix assembly.
    pub ppe_build: f64,
    /// Correction, part 2: the PPE solve.
    pub ppe_solve: f64,
    /// Correction, part 3: pressure gradient, velocity and position update.
    pub pressure_gradient: f64,
    /// Particle shifting with the Taylor correction of velocity (the density is computed when
    /// read).
    pub shifting: f64,
    /// Output (files written through the library).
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

/// Statistics a solver keeps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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
    /// stencil families of the step).
    pub last_fallbacks: usize,
    /// Fallbacks summed over all successful steps.
    pub total_fallbacks: u64,
    /// The smoothing rule of the pair lists each operation actually used in the last step,
    /// indexed by [`Operation::index`] (None for an operation the step skipped).
    pub last_rules: [Option<SmoothingRule>; 6],
}

/// The state of one step's work, reused between steps.
#[derive(Debug, Default)]
struct Workspace {
    star: ParticleSet,
    derivative: Stencils,
    /// Zeroth-order source stencils (the kernel-gradient source option only).
    source: Stencils,
    /// The cell grid of the list-free passes (viscous term, source, kernel sums).
    grid: CellGrid,
    fused_rows: Vec<(StencilLevel, f64)>,
    lap_uv: Vec<f64>,
    ppe: PpeMatrix,
    volumes: Vec<f64>,
    lap_u: Vec<f64>,
    lap_v: Vec<f64>,
    u_star: Vec<f64>,
    v_star: Vec<f64>,
    divergence: Vec<f64>,
    rhs: Vec<f64>,
    pressure: Vec<f64>,
    grad_p: Vec<f64>,
    u_new: Vec<f64>,
    v_new: Vec<f64>,
    shift_terms: Vec<f64>,
    grad_u: Vec<f64>,
    grad_v: Vec<f64>,
    ppe_work: PpeWork,
}

/// The pairs for `rule` at the current positions of `particles`, from `grid` rebuilt for them
/// (for kernel sums and list-free fits: a grid scan costs less than re-reading stored lists with
/// recomputed separations).
fn grid_pairs<'a>(
    rule: SmoothingRule,
    grid: &'a mut CellGrid,
    particles: &'a ParticleSet,
    smoothing: &'a Smoothing,
) -> Result<GridPairs<'a>> {
    grid.rebuild(particles, smoothing, rule)?;
    Ok(GridPairs {
        grid,
        particles,
        smoothing,
        rule,
    })
}

/// An ISPH solver over one particle set.
#[derive(Debug)]
pub struct Solver {
    particles: ParticleSet,
    smoothing: Smoothing,
    u: Vec<f64>,
    v: Vec<f64>,
    pressure: Vec<f64>,
    /// The kernel-sum density at the current positions: computed when first read after a step
    /// (it feeds nothing in the step), or the values set.
    density: OnceLock<Vec<f64>>,
    time: f64,
    mode: MrMode,
    settings: SolverSettings,
    stats: SolverStats,
    work: Workspace,
}

impl Solver {
    /// A solver over a copy of `particles`, at rest, zero pressure, density rho0, time 0,
    /// hybrid mode and default settings.
    pub fn new(particles: &ParticleSet) -> Result<Self> {
        if particles.is_empty() {
            return Err(Error::InvalidArgument("the particle set is empty".into()));
        }
        let settings = SolverSettings::default();
        let n = particles.len();
        let smoothing = Smoothing::new(particles.spacing(), settings.operators.smoothing_ratio)?;
        Ok(Self {
            particles: particles.clone(),
            smoothing,
            u: vec![0.0; n],
            v: vec![0.0; n],
            pressure: vec![0.0; n],
            density: OnceLock::from(vec![settings.density; n]),
            time: 0.0,
            mode: MrMode::Hybrid,
            settings,
            stats: SolverStats::default(),
            work: Workspace::default(),
        })
    }

    /// A solver from saved parts (a checkpoint): fields are [u, v, pressure, density].
    pub(crate) fn from_parts(
        particles: ParticleSet,
        fields: [Vec<f64>; 4],
        time: f64,
        mode: MrMode,
        settings: SolverSettings,
        stats: SolverStats,
    ) -> Result<Self> {
        let mut solver = Solver::new(&particles)?;
        solver.set_settings(settings)?;
        let [u, v, pressure, density] = fields;
        let n = particles.len();
        if [&u, &v, &pressure, &density].iter().any(|f| f.len() != n) || !time.is_finite() {
            return Err(Error::InvalidArgument("inconsistent saved state".into()));
        }
        solver.u = u;
        solver.v = v;
        solver.pressure = pressure;
        solver.density = OnceLock::from(density);
        solver.time = time;
        solver.mode = mode;
        solver.stats = stats;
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

    /// The particles at the current positions.
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }

    /// Velocity components (u, v).
    pub fn velocity(&self) -> (&[f64], &[f64]) {
        (&self.u, &self.v)
    }

    /// Pressure (zero volume-weighted mean).
    pub fn pressure(&self) -> &[f64] {
        &self.pressure
    }

    /// Density by kernel summation at the current positions, rho_i = sum_j m_j W_ij + m_i W(0)
    /// on the MR mode's density rule (rho0 until the first step; the values set by
    /// [`Solver::set_density`] until the next step). Computed when first read after a step, on
    /// the rayon pool of the caller (nothing in a step needs it).
    pub fn density(&self) -> &[f64] {
        self.density.get_or_init(|| self.kernel_sum_density())
    }

    /// The kernel-sum density of the current state.
    fn kernel_sum_density(&self) -> Vec<f64> {
        let rule = self.mode.rule(Operation::Density);
        let mut grid = CellGrid::new();
        let mut rho = vec![0.0; self.len()];
        // The step that made this state built grids for the same positions and smoothing
        // lengths (settings and mode changes settle the density first), so this cannot fail.
        match grid_pairs(rule, &mut grid, &self.particles, &self.smoothing) {
            Ok(pairs) => kernel_density(
                &self.particles,
                &self.smoothing,
                rule,
                &pairs,
                self.settings.density,
                &mut rho,
            ),
            Err(_) => rho.fill(f64::NAN),
        }
        rho
    }

    /// Computes a stale density before what it depends on changes.
    fn settle_density(&mut self) {
        let _ = self.density();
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
        self.settle_density();
        self.mode = mode;
    }

    /// The settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// Replaces the settings after validating them; on error nothing changes.
    pub fn set_settings(&mut self, settings: SolverSettings) -> Result<()> {
        settings.validate()?;
        let smoothing =
            Smoothing::new(self.particles.spacing(), settings.operators.smoothing_ratio)?;
        self.settle_density();
        self.settings = settings;
        self.smoothing = smoothing;
        Ok(())
    }

    /// The statistics.
    pub fn stats(&self) -> &SolverStats {
        &self.stats
    }

    /// Adds output time (for output written through the library).
    pub fn record_output_time(&mut self, seconds: f64) {
        self.stats.times.output += seconds;
    }

    /// Sets the velocity (interleaved u0, v0, u1, v1, ...); every value must be finite.
    pub fn set_velocity(&mut self, interleaved: &[f64]) -> Result<()> {
        self.check_field("velocity", interleaved, 2)?;
        for (k, c) in interleaved.chunks_exact(2).enumerate() {
            self.u[k] = c[0];
            self.v[k] = c[1];
        }
        Ok(())
    }

    /// Sets the positions (interleaved); every value must be finite.
    pub fn set_positions(&mut self, interleaved: &[f64]) -> Result<()> {
        self.check_field("positions", interleaved, 2)?;
        self.settle_density();
        let (x, y) = self.particles.positions_mut();
        for (k, c) in interleaved.chunks_exact(2).enumerate() {
            x[k] = c[0];
            y[k] = c[1];
        }
        Ok(())
    }

    /// Sets the pressure (the warm start of the next PPE solve); every value must be finite.
    pub fn set_pressure(&mut self, values: &[f64]) -> Result<()> {
        self.check_field("pressure", values, 1)?;
        self.pressure.copy_from_slice(values);
        Ok(())
    }

    /// Sets the density; every value must be finite and positive.
    pub fn set_density(&mut self, values: &[f64]) -> Result<()> {
        self.check_field("density", values, 1)?;
        if let Some(index) = values.iter().position(|&v| v <= 0.0) {
            return Err(Error::InvalidParticle {
                index,
                reason: format!("density {} is not positive", values[index]),
            });
        }
        self.density = OnceLock::from(values.to_vec());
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

    /// Advances the flow by `dt` (one projection step). On error the state is unchanged.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "time step {dt} must be finite and positive"
            )));
        }
        let result = self.try_step(dt);
        match result {
            Ok(()) => {
                self.commit(dt);
                Ok(())
            }
            Err(e) => {
                self.stats.failed_steps += 1;
                Err(e)
            }
        }
    }

    /// Computes a step into the workspace; commits nothing.
    fn try_step(&mut self, dt: f64) -> Result<()> {
        let n = self.len();
        let s = self.settings;
        let rho0 = s.density;
        let mode = self.mode;
        let derivative_rule = mode.rule(Operation::PpeLaplacian);
        debug_assert_eq!(derivative_rule, mode.rule(Operation::PressureGradient));
        let viscous_rule = mode.rule(Operation::Viscosity);
        let source_rule = self.rule(Operation::PpeSource);
        let shifting_rule = self.rule(Operation::Shifting);
        let density_rule = mode.rule(Operation::Density);
        let w = &mut self.work;
        let smoothing = &self.smoothing;
        for buffer in [
            &mut w.lap_u,
            &mut w.lap_v,
            &mut w.u_star,
            &mut w.v_star,
            &mut w.divergence,
            &mut w.rhs,
            &mut w.u_new,
            &mut w.v_new,
        ] {
            buffer.resize(n, 0.0);
        }
        for buffer in [&mut w.grad_p, &mut w.lap_uv, &mut w.grad_u, &mut w.grad_v] {
            buffer.resize(2 * n, 0.0);
        }
        w.shift_terms.resize(SHIFTING_TERMS_WIDTH * n, 0.0);
        w.volumes.clear();
        w.volumes
            .extend(self.particles.spacing().iter().map(|d| d * d));

        // 1. Prediction at r^n.
        let t0 = Instant::now();
        if s.viscosity > 0.0 {
            // The viscous Laplacians are used once: fitted list-free on a grid at r^n.
            let pairs = grid_pairs(viscous_rule, &mut w.grid, &self.particles, smoothing)?;
            fused_derivatives(
                &self.particles,
                smoothing,
                viscous_rule,
                &s.operators,
                &pairs,
                [&self.u, &self.v],
                |d| [d[0][2] + d[0][4], d[1][2] + d[1][4]],
                &mut w.lap_uv,
                &mut w.fused_rows,
            );
            self.stats.last_rules[Operation::Viscosity.index()] = Some(viscous_rule);
        } else {
            w.lap_uv.fill(0.0);
            self.stats.last_rules[Operation::Viscosity.index()] = None;
        }
        let (nu, [gx, gy]) = (s.viscosity, s.gravity);
        w.u_star
            .par_iter_mut()
            .zip(w.v_star.par_iter_mut())
            .enumerate()
            .for_each(|(i, (us, vs))| {
                *us = self.u[i] + dt * (nu * w.lap_uv[2 * i] + gx);
                *vs = self.v[i] + dt * (nu * w.lap_uv[2 * i + 1] + gy);
            });
        if w.star.len() != n {
            w.star = self.particles.clone();
        }
        {
            let (x, y) = w.star.positions_mut();
            let (x0, y0) = (self.particles.x(), self.particles.y());
            for i in 0..n {
                x[i] = x0[i] + dt * w.u_star[i];
                y[i] = y0[i] + dt * w.v_star[i];
            }
        }
        let t1 = Instant::now();
        self.stats.times.prediction += (t1 - t0).as_secs_f64();
        // The largest CFL number; a NaN velocity counts as infinitely fast.
        let (mut cfl, mut fastest) = (0.0, 0);
        let velocities = w.u_star.iter().zip(&w.v_star);
        for (i, ((us, vs), d)) in velocities.zip(self.particles.spacing()).enumerate() {
            let c = dt * (us * us + vs * vs).sqrt() / d;
            let c = if c.is_nan() { f64::INFINITY } else { c };
            if c > cfl {
                (cfl, fastest) = (c, i);
            }
        }
        if cfl > s.max_cfl {
            return Err(Error::TimeStepTooLarge {
                cfl,
                limit: s.max_cfl,
                index: fastest,
            });
        }

        // 2.-3. Neighbour lists, stencils and the PPE at r*.
        w.derivative.build(
            &w.star,
            smoothing,
            derivative_rule,
            OperatorOrder::High,
            &s.operators,
        )?;
        let derivative_report = w.derivative.fallbacks();
        let mut source_report = FallbackReport::default();
        if source_rule == derivative_rule && s.source_form == SourceForm::HighOrder {
            w.derivative
                .divergence(&w.u_star, &w.v_star, &mut w.divergence);
        } else if s.source_form == SourceForm::HighOrder {
            // The source's divergence is used once: fitted list-free on a grid at r*.
            let pairs = grid_pairs(source_rule, &mut w.grid, &w.star, smoothing)?;
            source_report = fused_derivatives(
                &w.star,
                smoothing,
                source_rule,
                &s.operators,
                &pairs,
                [&w.u_star, &w.v_star],
                |d| [d[0][0] + d[1][1]],
                &mut w.divergence,
                &mut w.fused_rows,
            );
        } else {
            w.source.build(
                &w.star,
                smoothing,
                source_rule,
                OperatorOrder::Zeroth,
                &s.operators,
            )?;
            w.source.divergence(&w.u_star, &w.v_star, &mut w.divergence);
        }
        self.stats.last_rules[Operation::PpeSource.index()] = Some(source_rule);
        let fallbacks = derivative_report.total().max(source_report.total());
        let sh = s.shifting;
        // The own-scale term serves modes whose derivatives use the pair mean while shifting runs
        // on h_large (the hybrid mode); elsewhere the main term already works on that scale or
        // the derivatives do not need it.
        let own_scale_modes =
            shifting_rule == SmoothingRule::Large && derivative_rule == SmoothingRule::PairMean;
        let own_scale = sh.own_scale_coefficient > 0.0 && own_scale_modes;
        let separation = sh.separation_coefficient > 0.0 && own_scale_modes;
        // lap p = (rho0 / dt) div u*  (Drho/Dt = -rho0 div u*).
        let scale = rho0 / dt;
        for (r, d) in w.rhs.iter_mut().zip(&w.divergence) {
            *r = scale * d;
        }
        // Too many deficient stencils: the particles are too disordered for the operators.
        for report in [derivative_report, source_report] {
            if report.total() as f64 > s.max_fallback_fraction * n as f64 {
                let (worst, condition) = report.worst.unwrap_or((0, f64::INFINITY));
                return Err(Error::DeficientStencils {
                    count: report.total(),
                    total: n,
                    limit: s.max_fallback_fraction,
                    worst,
                    condition,
                });
            }
        }
        w.ppe.assemble(&w.derivative, &w.volumes);
        self.stats.last_rules[Operation::PpeLaplacian.index()] = w.derivative.rule();
        let t2 = Instant::now();
        self.stats.times.ppe_build += (t2 - t1).as_secs_f64();

        w.pressure.clear();
        w.pressure.extend_from_slice(&self.pressure);
        let report = w.ppe.solve(
            s.ppe_solver,
            &w.rhs,
            &mut w.pressure,
            s.ppe_tolerance,
            s.ppe_max_iterations,
            &mut w.ppe_work,
        );
        let t3 = Instant::now();
        self.stats.times.ppe_solve += (t3 - t2).as_secs_f64();
        self.stats.last_ppe_iterations = report.iterations;
        self.stats.last_ppe_residual = report.relative_residual;
        self.stats.last_ppe_nonzeros = report.nonzeros;
        self.stats.last_fallbacks = fallbacks;
        if report.diverged {
            return Err(Error::PpeDiverged {
                iterations: report.iterations,
                residual: report.relative_residual,
                worst: report.worst,
            });
        }
        if !report.converged {
            return Err(Error::PpeNotConverged {
                iterations: report.iterations,
                residual: report.relative_residual,
                tolerance: s.ppe_tolerance,
                worst: report.worst,
            });
        }

        // 4. Correction: u^{n+1} = u* - dt/rho0 grad p, r^{n+1} = r* + dt (u^{n+1} - u*).
        w.derivative.gradient(&w.pressure, &mut w.grad_p);
        self.stats.last_rules[Operation::PressureGradient.index()] = w.derivative.rule();
        let c = dt / rho0;
        for i in 0..n {
            w.u_new[i] = w.u_star[i] - c * w.grad_p[2 * i];
            w.v_new[i] = w.v_star[i] - c * w.grad_p[2 * i + 1];
        }
        if s.hyperviscosity > 0.0 && derivative_rule == SmoothingRule::PairMean {
            // The prediction's Laplacian buffers are free again here.
            let eps = s.hyperviscosity;
            for velocity in [&mut w.u_new, &mut w.v_new] {
                w.derivative.laplacian(velocity, &mut w.lap_u);
                w.derivative.laplacian(&w.lap_u, &mut w.lap_v);
                for ((v, l2), d) in velocity.iter_mut().zip(&w.lap_v).zip(w.ppe.diagonal()) {
                    if *d != 0.0 {
                        *v -= eps * l2 / (d * d);
                    }
                }
            }
        }
        {
            let (x, y) = w.star.positions_mut();
            for i in 0..n {
                x[i] += dt * (w.u_new[i] - w.u_star[i]);
                y[i] += dt * (w.v_new[i] - w.v_star[i]);
            }
        }
        let t4 = Instant::now();
        self.stats.times.pressure_gradient += (t4 - t3).as_secs_f64();

        // 5. Shifting at r^{n+1}, with the Taylor correction of velocity u' = u + (grad u) . dr
        // (gradients from the derivative stencils at r*). Pairs of the derivative rule come from
        // its lists found at r*, others from a grid built at r^{n+1}.
        self.stats.last_rules[Operation::Shifting.index()] = None;
        if sh.coefficient > 0.0 || own_scale || separation {
            let shift_pairs = grid_pairs(shifting_rule, &mut w.grid, &w.star, smoothing)?;
            self.stats.last_rules[Operation::Shifting.index()] = shift_pairs.grid.rule();
            // The own-scale and separation terms ride along on the same pairs.
            shifting_terms(
                &w.star,
                smoothing,
                shifting_rule,
                &shift_pairs,
                &sh,
                ShiftingTerms {
                    own_scale,
                    separation,
                },
                &mut w.shift_terms,
            );
            w.derivative.gradient(&w.u_new, &mut w.grad_u);
            w.derivative.gradient(&w.v_new, &mut w.grad_v);
            let h = smoothing.h();
            let (a, a_own) = (
                sh.coefficient,
                if own_scale {
                    sh.own_scale_coefficient
                } else {
                    0.0
                },
            );
            let max_speed = if sh.global_speed {
                w.u_new
                    .iter()
                    .zip(&w.v_new)
                    .map(|(u, v)| (u * u + v * v).sqrt())
                    .fold(0.0, f64::max)
            } else {
                0.0
            };
            let (x, y) = w.star.positions_mut();
            for i in 0..n {
                let speed = if sh.global_speed {
                    max_speed
                } else {
                    (w.u_new[i] * w.u_new[i] + w.v_new[i] * w.v_new[i]).sqrt()
                };
                let d = h[i] * speed * dt;
                let t = &w.shift_terms[SHIFTING_TERMS_WIDTH * i..SHIFTING_TERMS_WIDTH * (i + 1)];
                let mut dx = -d * (a * t[0] + a_own * t[2]) + t[4];
                let mut dy = -d * (a * t[1] + a_own * t[3]) + t[5];
                let len = (dx * dx + dy * dy).sqrt();
                let limit = sh.max_fraction * h[i];
                if len > limit {
                    dx *= limit / len;
                    dy *= limit / len;
                }
                x[i] += dx;
                y[i] += dy;
                if sh.correct_velocity {
                    w.u_new[i] += w.grad_u[2 * i] * dx + w.grad_u[2 * i + 1] * dy;
                    w.v_new[i] += w.grad_v[2 * i] * dx + w.grad_v[2 * i + 1] * dy;
                }
            }
        }
        // The density is computed when read (see `Solver::density`).
        self.stats.last_rules[Operation::Density.index()] = Some(density_rule);
        let t5 = Instant::now();
        self.stats.times.shifting += (t5 - t4).as_secs_f64();

        // Everything finite, or the step is refused.
        let check = |field: &'static str, values: &[f64]| -> Result<()> {
            match values.iter().position(|v| !v.is_finite()) {
                Some(index) => Err(Error::NonFinite { field, index }),
                None => Ok(()),
            }
        };
        check("pressure", &w.pressure)?;
        check("velocity", &w.u_new)?;
        check("velocity", &w.v_new)?;
        check("position", w.star.x())?;
        check("position", w.star.y())?;
        Ok(())
    }

    /// Makes the workspace's results the new state.
    fn commit(&mut self, dt: f64) {
        let w = &mut self.work;
        std::mem::swap(&mut self.u, &mut w.u_new);
        std::mem::swap(&mut self.v, &mut w.v_new);
        std::mem::swap(&mut self.pressure, &mut w.pressure);
        self.density = OnceLock::new();
        std::mem::swap(&mut self.particles, &mut w.star);
        self.time += dt;
        self.stats.steps += 1;
        self.stats.total_ppe_iterations += self.stats.last_ppe_iterations as u64;
        self.stats.max_ppe_residual = self
            .stats
            .max_ppe_residual
            .max(self.stats.last_ppe_residual);
        self.stats.total_fallbacks += self.stats.last_fallbacks as u64;
    }
}
