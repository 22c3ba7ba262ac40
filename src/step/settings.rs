//! The settings of a solver, and the one table that describes each of them.
//!
//! [`PARAMETERS`] lists every setting once: its name, its stable numeric code (the C ABI's
//! `MRISPH_PARAM_*` and the checkpoint's key), the values it accepts, its default and a line of
//! documentation, with the accessors that read and write it in a [`SolverSettings`]. Validation,
//! the defaults, the C functions that set and read parameters, the checkpoint and the generated
//! C constants (`src/ffi/parameter_codes.rs`, then the header and the Fortran module) all work
//! from this table, so a new setting is one new entry.
//!
//! The constants of the free-surface and wall rules that are not settings (`UMBRELLA`,
//! `SPARSE_DIVERGENCE`, `MIN_INTERIOR_NEIGHBOURS`, `FACING_DEPTH`) are listed with what set
//! each of them in docs/method.md, "Fixed constants".

use crate::error::{Error, Result};
use crate::mr::SmoothingRule;
use crate::operators::{OperatorSettings, TaylorWeight};
use crate::ppe::PpeSolverKind;
use crate::space::Space;

/// How the PPE source (the density rate of the predicted velocity) is discretised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SourceForm {
    /// Drho/Dt = -rho0 <div u*> with the high-order divergence (HS source; default).
    HighOrder,
    /// The classical kernel-gradient form sum_j m_j (u_i - u_j) . grad_i W_ij (zeroth order,
    /// for comparison: docs/method.md shows it is too inaccurate).
    KernelGradient,
}

/// Whether free-surface particles are detected (and given p = 0 in the PPE).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum FreeSurface {
    /// Detected when the domain has an axis that is not periodic (default): a set periodic in
    /// both directions has no free surface.
    #[default]
    Auto,
    /// Always detected.
    On,
    /// Never: every fluid row is a Laplacian row (a closed or periodic domain).
    Off,
}

/// Settings of particle shifting (docs/method.md, "Particle shifting").
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ShiftingSettings {
    /// A in D_i = A h_i |u_i| dt of the Fickian term (default 2, Skillen et al. 2013); 0 turns
    /// the Fickian term off (the close-pair separation still acts where it applies).
    pub coefficient: f64,
    /// Smoothing rule of the Fickian term; `None` takes the MR mode's table.
    pub rule: Option<SmoothingRule>,
    /// A_own of a Fickian own-scale term -A_own h_i |u_i| dt grad C_i on the pair mean
    /// (h_i + h_j)/2, added where the main term runs on h_large while the derivatives use the
    /// pair mean (the hybrid mode). Default 0 (see docs/method.md, deviations).
    pub own_scale_coefficient: f64,
    /// Largest shift as a fraction of h_i (default 0.1).
    pub max_fraction: f64,
    /// Anti-clumping weight R of the concentration gradient (default 0.2).
    pub anti_clumping_weight: f64,
    /// Anti-clumping exponent n of the concentration gradient (default 4).
    pub anti_clumping_exponent: i32,
    /// gamma of the close-pair separation on the particles' own scale: a pair closer than
    /// beta (d_i + d_j)/2 is pushed apart by gamma times the shortfall, shared in proportion to
    /// the partner's volume (default 0.5, every MR mode).
    pub separation_coefficient: f64,
    /// beta of the close-pair separation (default 0.9).
    pub separation_threshold: f64,
    /// The order of the Taylor expansion that corrects the carried velocity of a shifted
    /// particle: 0 none, 1 u' = u + grad u . dr (default), 2 with + dr . H(u) . dr / 2 (the
    /// Hessian of the derivative stencils).
    pub velocity_correction_order: u8,
    /// The speed in D_i = A h_i |u| dt: the particle's own (false, default) or the largest
    /// speed of the set (true), which keeps shifting active at stagnation points.
    pub global_speed: bool,
}

/// Every setting of a solver. [`SolverSettings::default`] gives the documented defaults of
/// [`PARAMETERS`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SolverSettings {
    /// Reference density rho0 in kg/m^3.
    pub density: f64,
    /// Kinematic viscosity nu in m^2/s.
    pub viscosity: f64,
    /// Body force per unit mass (g_x, g_y, g_z) in m/s^2 (g_z must be 0 for a 2-D set).
    pub gravity: [f64; 3],
    /// Relative residual the PPE solve must reach.
    pub ppe_tolerance: f64,
    /// Iteration limit of the iterative PPE solver.
    pub ppe_max_iterations: usize,
    /// Solves that share one multigrid hierarchy (AMG solver): 1 rebuilds it for every solve.
    pub ppe_multigrid_reuse: usize,
    /// Degree of the polynomial in time through the last pressures that gives the PPE's
    /// initial guess (0: the last pressure).
    pub ppe_warm_start_order: usize,
    /// The PPE solver.
    pub ppe_solver: PpeSolverKind,
    /// Discretisation of the PPE source.
    pub source_form: SourceForm,
    /// Smoothing rule of the PPE source; `None` takes the MR mode's table.
    pub source_rule: Option<SmoothingRule>,
    /// Particle shifting.
    pub shifting: ShiftingSettings,
    /// epsilon of the scale-selective velocity filter in the hybrid mode (docs/method.md,
    /// deviation 3; 0: off).
    pub hyperviscosity: f64,
    /// epsilon of the velocity filter in the variable mode (default 0.03).
    pub hyperviscosity_variable: f64,
    /// epsilon of the velocity filter in the fixed mode (default 0: off).
    pub hyperviscosity_fixed: f64,
    /// The differential operators (smoothing ratio, weight, condition limit).
    pub operators: OperatorSettings,
    /// Largest CFL number dt |u*| / d a step may have.
    pub max_cfl: f64,
    /// Largest fraction of particles whose stencils may fall back to a lower order before a
    /// step is refused as too disordered.
    pub max_fallback_fraction: f64,
    /// Free-surface detection.
    pub free_surface: FreeSurface,
    /// The divergence of position below which a fluid particle is a free-surface candidate.
    pub free_surface_threshold: f64,
    /// How far beyond the walls' bounding box, as a fraction of its size, a fluid particle may
    /// go before a step is refused with `Error::LeftDomain` (sets with walls only).
    pub domain_margin: f64,
    /// With a free surface, a wall particle is wet when a fluid particle within its
    /// extrapolation support lies at most `dry_wall_height` d_w below it (against gravity);
    /// otherwise it is dry: p = 0, outside the fluid's operators.
    pub dry_wall_height: f64,
    /// The wall gap: no fluid particle ends a step nearer a wall surface than `wall_gap` d_i
    /// (its approach over the step is limited, and after shifting one left nearer, or inside
    /// the wall up to 1.25 spacings deep, is put back at the gap; 0: off).
    pub wall_gap: f64,
    /// With a free surface, negative pressures from the PPE are set to 0 before the correction.
    pub clamp_negative_pressure: bool,
    /// Wall particles enter the derivatives of the velocity (PPE source, filter, shifting
    /// correction) with the fluid's tangential velocity (slip) rather than their own.
    pub slip_walls: bool,
    /// Fluid particles within this many h_i of a flagged free-surface particle use first-order
    /// derivative stencils where their second-order Laplacian is too far from an M-matrix row
    /// (0: nowhere).
    pub surface_first_order_radius: f64,
    /// The negativity (negative weights over net weight) above which such a row drops to first
    /// order.
    pub surface_negativity: f64,
    /// theta: the PPE, its stencils and the correction's gradient live at the positions
    /// r^n + theta dt u* (1: the study's r*; 1/2: the midpoint of the step), with the source
    /// scaled by 1/theta; the step ends at r^{n+1} = r^n + dt u^{n+1} either way. Used in the
    /// fixed and hybrid modes where free-surface detection is off (default 1, the study's;
    /// docs/method.md, deviation 11).
    pub ppe_position_fraction: f64,
    /// theta elsewhere: where free-surface detection is on, and in the variable mode (default
    /// 1, the study's).
    pub ppe_position_fraction_other: f64,
    /// Below theta = 1, subtract (1/theta - 1) times the divergence of u^n at r^n from the
    /// PPE source, so that a divergence carried from earlier steps is removed as with
    /// theta = 1 (docs/method.md, deviation 11).
    pub ppe_carried_divergence: bool,
}

/// One value of an enumerated parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// Its code.
    pub code: i32,
    /// Its name (the C constant is `MRISPH_` + name).
    pub name: &'static str,
    /// What it means.
    pub doc: &'static str,
}

/// The values a parameter accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParameterKind {
    /// A finite real number between `min` and `max` (each bound open or closed). An open lower
    /// bound of 0 also excludes subnormal numbers.
    Real {
        /// Lower bound.
        min: f64,
        /// Whether the lower bound itself is excluded.
        min_open: bool,
        /// Upper bound (infinity: none).
        max: f64,
        /// Whether the upper bound itself is excluded.
        max_open: bool,
    },
    /// A whole number in [min, max].
    Integer {
        /// Smallest value.
        min: i64,
        /// Largest value.
        max: i64,
    },
    /// One of a set of codes.
    Choice(&'static [Choice]),
    /// 0 (off) or 1 (on).
    Flag,
}

/// One setting of a solver: the row of [`PARAMETERS`] that describes it.
#[derive(Debug, Clone, Copy)]
pub struct Parameter {
    /// Its name (the C constant is `MRISPH_PARAM_` + name).
    pub name: &'static str,
    /// Its stable code.
    pub code: i32,
    /// The values it accepts.
    pub kind: ParameterKind,
    /// Its default value (an enumerated parameter's default code).
    pub default: f64,
    /// One line on what it is.
    pub doc: &'static str,
    /// Reads it from settings (enumerated parameters as their code, flags as 0 or 1).
    pub get: fn(&SolverSettings) -> f64,
    /// Writes an accepted value into settings.
    pub set: fn(&mut SolverSettings, f64),
}

impl Parameter {
    /// True when the value takes only whole numbers (integers, choices, flags).
    pub fn is_integral(&self) -> bool {
        !matches!(self.kind, ParameterKind::Real { .. })
    }

    /// Checks a value against the parameter's kind and range.
    pub fn check(&self, value: f64) -> Result<()> {
        let fail = |why: String| {
            Err(Error::InvalidArgument(format!(
                "parameter MRISPH_PARAM_{} ({}): {why}",
                self.name, self.doc
            )))
        };
        match self.kind {
            ParameterKind::Real {
                min,
                min_open,
                max,
                max_open,
            } => {
                let above = if min_open {
                    value > min && (min != 0.0 || value.is_normal())
                } else {
                    value >= min
                };
                let below = if max_open { value < max } else { value <= max };
                if !(value.is_finite() && above && below) {
                    return fail(format!("{value} is not in {}", self.range_text()));
                }
            }
            ParameterKind::Integer { min, max } => {
                if !(value.fract() == 0.0 && value >= min as f64 && value <= max as f64) {
                    return fail(format!(
                        "{value} is not a whole number in {}",
                        self.range_text()
                    ));
                }
            }
            ParameterKind::Choice(choices) => {
                if !choices.iter().any(|c| f64::from(c.code) == value) {
                    return fail(format!(
                        "{value} is not one of the codes {}",
                        self.range_text()
                    ));
                }
            }
            ParameterKind::Flag => {
                if value != 0.0 && value != 1.0 {
                    return fail(format!("{value} is not 0 (off) or 1 (on)"));
                }
            }
        }
        Ok(())
    }

    /// The accepted values in words, for messages and documentation.
    pub fn range_text(&self) -> String {
        let bound = |v: f64| {
            if v.is_infinite() {
                if v > 0.0 { "inf" } else { "-inf" }.to_string()
            } else {
                format!("{v}")
            }
        };
        match self.kind {
            ParameterKind::Real {
                min,
                min_open,
                max,
                max_open,
            } => format!(
                "{}{}, {}{}",
                if min_open || min.is_infinite() {
                    "("
                } else {
                    "["
                },
                bound(min),
                bound(max),
                if max_open || max.is_infinite() {
                    ")"
                } else {
                    "]"
                }
            ),
            ParameterKind::Integer { min, max } => format!("[{min}, {max}]"),
            ParameterKind::Choice(choices) => choices
                .iter()
                .map(|c| format!("MRISPH_{} {}", c.name, c.code))
                .collect::<Vec<_>>()
                .join(", "),
            ParameterKind::Flag => "0 or 1".to_string(),
        }
    }
}

/// The parameter with a code, if any.
pub fn parameter(code: i32) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.code == code)
}

/// Choices of the smoothing-rule parameters.
pub static SMOOTHING_CHOICES: [Choice; 3] = [
    Choice {
        code: 0,
        name: "SMOOTHING_MODE",
        doc: "Smoothing-length choice: as the MR mode's table says.",
    },
    Choice {
        code: 1,
        name: "SMOOTHING_LARGE",
        doc: "Smoothing-length choice: h_large for every pair.",
    },
    Choice {
        code: 2,
        name: "SMOOTHING_PAIR_MEAN",
        doc: "Smoothing-length choice: the pair mean (h_i + h_j) / 2.",
    },
];

fn smoothing_code(rule: Option<SmoothingRule>) -> f64 {
    match rule {
        None => 0.0,
        Some(SmoothingRule::Large) => 1.0,
        Some(SmoothingRule::PairMean) => 2.0,
    }
}

fn smoothing_of(code: f64) -> Option<SmoothingRule> {
    match code as i32 {
        1 => Some(SmoothingRule::Large),
        2 => Some(SmoothingRule::PairMean),
        _ => None,
    }
}

/// Choices of free-surface detection.
pub static FREE_SURFACE_CHOICES: [Choice; 3] = [
    Choice {
        code: 0,
        name: "FREE_SURFACE_AUTO",
        doc: "Free surface: detected when the domain has an axis that is not periodic (default).",
    },
    Choice {
        code: 1,
        name: "FREE_SURFACE_ON",
        doc: "Free surface: always detected.",
    },
    Choice {
        code: 2,
        name: "FREE_SURFACE_OFF",
        doc: "Free surface: never detected (a closed or periodic domain).",
    },
];

impl FreeSurface {
    fn code(self) -> f64 {
        match self {
            FreeSurface::Auto => 0.0,
            FreeSurface::On => 1.0,
            FreeSurface::Off => 2.0,
        }
    }

    fn of(code: f64) -> Self {
        match code as i32 {
            1 => FreeSurface::On,
            2 => FreeSurface::Off,
            _ => FreeSurface::Auto,
        }
    }
}

/// Choices of the PPE source form.
pub static SOURCE_CHOICES: [Choice; 2] = [
    Choice {
        code: 0,
        name: "SOURCE_HIGH_ORDER",
        doc: "PPE source: the high-order divergence of the predicted velocity (HS source).",
    },
    Choice {
        code: 1,
        name: "SOURCE_KERNEL_GRADIENT",
        doc: "PPE source: the classical kernel-gradient density rate (zeroth order; for \
              comparison).",
    },
];

/// Choices of the PPE solver.
pub static PPE_CHOICES: [Choice; 3] = [
    Choice {
        code: 0,
        name: "PPE_BICGSTAB_JACOBI",
        doc: "PPE solver: BiCGSTAB with a Jacobi preconditioner, warm-started.",
    },
    Choice {
        code: 1,
        name: "PPE_SPARSE_LU",
        doc: "PPE solver: sparse LU (direct; small sets only).",
    },
    Choice {
        code: 2,
        name: "PPE_BICGSTAB_AMG",
        doc: "PPE solver: BiCGSTAB preconditioned by a smoothed-aggregation algebraic multigrid \
              V-cycle, warm-started (the default).",
    },
];

impl PpeSolverKind {
    /// The solver's code (`MRISPH_PPE_*`).
    pub fn code(self) -> i32 {
        match self {
            PpeSolverKind::BiCgStabJacobi => 0,
            PpeSolverKind::SparseLu => 1,
            PpeSolverKind::BiCgStabAmg => 2,
        }
    }

    /// The solver of a code.
    pub fn from_code(code: i32) -> Option<Self> {
        PpeSolverKind::all().into_iter().find(|k| k.code() == code)
    }
}

/// Choices of the least-squares weight (also taken by `mrisph_particles_set_taylor_weight`).
pub static WEIGHT_CHOICES: [Choice; 2] = [
    Choice {
        code: 0,
        name: "WEIGHT_PAPER",
        doc: "Least-squares weight V_j |dW/dr| of the source paper (default).",
    },
    Choice {
        code: 1,
        name: "WEIGHT_OVER_R",
        doc: "Least-squares weight V_j |dW/dr| / r (Bonet-Lok-like, about 15 % more accurate).",
    },
];

impl TaylorWeight {
    /// The weight's code (`MRISPH_WEIGHT_*`).
    pub fn code(self) -> i32 {
        match self {
            TaylorWeight::Paper => 0,
            TaylorWeight::OverR => 1,
        }
    }

    /// The weight of a code.
    pub fn from_code(code: i32) -> Option<Self> {
        [TaylorWeight::Paper, TaylorWeight::OverR]
            .into_iter()
            .find(|w| w.code() == code)
    }
}

const POSITIVE: ParameterKind = ParameterKind::Real {
    min: 0.0,
    min_open: true,
    max: f64::INFINITY,
    max_open: false,
};
const NON_NEGATIVE: ParameterKind = ParameterKind::Real {
    min: 0.0,
    min_open: false,
    max: f64::INFINITY,
    max_open: false,
};
const ANY_REAL: ParameterKind = ParameterKind::Real {
    min: f64::NEG_INFINITY,
    min_open: false,
    max: f64::INFINITY,
    max_open: false,
};
const fn closed(min: f64, max: f64) -> ParameterKind {
    ParameterKind::Real {
        min,
        min_open: false,
        max,
        max_open: false,
    }
}
fn flag(on: bool) -> f64 {
    if on {
        1.0
    } else {
        0.0
    }
}

/// Every setting of a solver, in code order. Codes are stable: new settings get new codes.
pub static PARAMETERS: [Parameter; 42] = [
    Parameter {
        name: "DENSITY",
        code: 0,
        kind: POSITIVE,
        default: 1000.0,
        doc: "reference density rho0 in kg/m^3",
        get: |s| s.density,
        set: |s, v| s.density = v,
    },
    Parameter {
        name: "VISCOSITY",
        code: 1,
        kind: NON_NEGATIVE,
        default: 1e-6,
        doc: "kinematic viscosity nu in m^2/s",
        get: |s| s.viscosity,
        set: |s, v| s.viscosity = v,
    },
    Parameter {
        name: "GRAVITY_X",
        code: 2,
        kind: ANY_REAL,
        default: 0.0,
        doc: "body force per unit mass, x component, in m/s^2",
        get: |s| s.gravity[0],
        set: |s, v| s.gravity[0] = v,
    },
    Parameter {
        name: "GRAVITY_Y",
        code: 3,
        kind: ANY_REAL,
        default: 0.0,
        doc: "body force per unit mass, y component, in m/s^2",
        get: |s| s.gravity[1],
        set: |s, v| s.gravity[1] = v,
    },
    Parameter {
        name: "PPE_TOLERANCE",
        code: 4,
        kind: ParameterKind::Real {
            min: 0.0,
            min_open: true,
            max: 1.0,
            max_open: true,
        },
        default: 1e-8,
        doc: "relative residual the PPE solve must reach",
        get: |s| s.ppe_tolerance,
        set: |s, v| s.ppe_tolerance = v,
    },
    Parameter {
        name: "PPE_MAX_ITERATIONS",
        code: 5,
        kind: ParameterKind::Integer {
            min: 1,
            max: 1_000_000_000,
        },
        default: 2000.0,
        doc: "iteration limit of the iterative PPE solvers",
        get: |s| s.ppe_max_iterations as f64,
        set: |s, v| s.ppe_max_iterations = v as usize,
    },
    Parameter {
        name: "SHIFTING_COEFFICIENT",
        code: 6,
        kind: NON_NEGATIVE,
        default: 2.0,
        doc: "coefficient A of the Fickian shifting term, D = A h |u| dt (0 turns the Fickian \
              term off; the close-pair separation is a parameter of its own)",
        get: |s| s.shifting.coefficient,
        set: |s, v| s.shifting.coefficient = v,
    },
    Parameter {
        name: "SMOOTHING_RATIO",
        code: 7,
        kind: closed(1.0, 2.0),
        default: crate::kernel::DEFAULT_SMOOTHING_RATIO,
        doc: "smoothing ratio k = h / d",
        get: |s| s.operators.smoothing_ratio,
        set: |s, v| s.operators.smoothing_ratio = v,
    },
    Parameter {
        name: "SHIFTING_OWN_SCALE",
        code: 8,
        kind: NON_NEGATIVE,
        default: 0.0,
        doc: "coefficient A_own of a Fickian own-scale shifting term on (h_i + h_j)/2, added in \
              the hybrid mode where the main term runs on h_large; it keeps fine particles \
              from clumping but also pushes interface particles (the close-pair separation is \
              the default remedy instead)",
        get: |s| s.shifting.own_scale_coefficient,
        set: |s, v| s.shifting.own_scale_coefficient = v,
    },
    Parameter {
        name: "SHIFTING_SMOOTHING",
        code: 9,
        kind: ParameterKind::Choice(&SMOOTHING_CHOICES),
        default: 0.0,
        doc: "smoothing length of the Fickian shifting term, an MRISPH_SMOOTHING_* code",
        get: |s| smoothing_code(s.shifting.rule),
        set: |s, v| s.shifting.rule = smoothing_of(v),
    },
    Parameter {
        name: "SOURCE_SMOOTHING",
        code: 10,
        kind: ParameterKind::Choice(&SMOOTHING_CHOICES),
        default: 0.0,
        doc: "smoothing length of the PPE source, an MRISPH_SMOOTHING_* code",
        get: |s| smoothing_code(s.source_rule),
        set: |s, v| s.source_rule = smoothing_of(v),
    },
    Parameter {
        name: "SOURCE_FORM",
        code: 11,
        kind: ParameterKind::Choice(&SOURCE_CHOICES),
        default: 0.0,
        doc: "PPE source form, an MRISPH_SOURCE_* code",
        get: |s| match s.source_form {
            SourceForm::HighOrder => 0.0,
            SourceForm::KernelGradient => 1.0,
        },
        set: |s, v| {
            s.source_form = if v == 1.0 {
                SourceForm::KernelGradient
            } else {
                SourceForm::HighOrder
            }
        },
    },
    Parameter {
        name: "PPE_SOLVER",
        code: 12,
        kind: ParameterKind::Choice(&PPE_CHOICES),
        default: 2.0,
        doc: "PPE solver, an MRISPH_PPE_* code",
        get: |s| f64::from(s.ppe_solver.code()),
        set: |s, v| s.ppe_solver = PpeSolverKind::from_code(v as i32).unwrap_or(s.ppe_solver),
    },
    Parameter {
        name: "TAYLOR_WEIGHT",
        code: 13,
        kind: ParameterKind::Choice(&WEIGHT_CHOICES),
        default: 0.0,
        doc: "least-squares weight of the high-order operators, an MRISPH_WEIGHT_* code",
        get: |s| f64::from(s.operators.weight.code()),
        set: |s, v| {
            s.operators.weight = TaylorWeight::from_code(v as i32).unwrap_or(s.operators.weight)
        },
    },
    Parameter {
        name: "MAX_CONDITION",
        code: 14,
        kind: closed(1.0, f64::INFINITY),
        default: 1e6,
        doc: "largest accepted 1-norm condition number of a particle's scaled moment matrix \
              before its stencil falls back to a lower order",
        get: |s| s.operators.max_condition,
        set: |s, v| s.operators.max_condition = v,
    },
    Parameter {
        name: "SHIFTING_LIMIT",
        code: 15,
        kind: POSITIVE,
        default: 0.1,
        doc: "largest shift per step as a fraction of h_i",
        get: |s| s.shifting.max_fraction,
        set: |s, v| s.shifting.max_fraction = v,
    },
    Parameter {
        name: "MAX_CFL",
        code: 16,
        kind: POSITIVE,
        default: 1.0,
        doc: "largest CFL number dt |u*| / d a step may have before it is refused with \
              MRISPH_ERROR_TIME_STEP",
        get: |s| s.max_cfl,
        set: |s, v| s.max_cfl = v,
    },
    Parameter {
        name: "MAX_FALLBACK_FRACTION",
        code: 17,
        kind: closed(0.0, 1.0),
        default: 0.1,
        doc: "largest fraction of particles on lower-order stencil fallbacks before a step is \
              refused with MRISPH_ERROR_DEFICIENT_STENCILS (1 never refuses)",
        get: |s| s.max_fallback_fraction,
        set: |s, v| s.max_fallback_fraction = v,
    },
    Parameter {
        name: "SEPARATION_COEFFICIENT",
        code: 18,
        kind: closed(0.0, 1.0),
        default: 0.5,
        doc: "gamma of the close-pair separation on the particles' own scale, every MR mode \
              (pairs closer than beta (d_i + d_j)/2 pushed apart by gamma times the shortfall; \
              0 turns it off)",
        get: |s| s.shifting.separation_coefficient,
        set: |s, v| s.shifting.separation_coefficient = v,
    },
    Parameter {
        name: "SEPARATION_THRESHOLD",
        code: 19,
        kind: closed(0.0, 1.0),
        default: 0.9,
        doc: "beta of the close-pair separation",
        get: |s| s.shifting.separation_threshold,
        set: |s, v| s.shifting.separation_threshold = v,
    },
    Parameter {
        name: "HYPERVISCOSITY",
        code: 20,
        kind: closed(0.0, 0.5),
        default: 0.01,
        doc: "epsilon of the scale-selective velocity filter in the hybrid mode, \
              u <- u - epsilon L(L u) / L_ii^2 after each correction, clipped to the velocity's \
              range over the stencil (0 turns it off; the variable and fixed modes have their \
              own: MRISPH_PARAM_HYPERVISCOSITY_VARIABLE, MRISPH_PARAM_HYPERVISCOSITY_FIXED)",
        get: |s| s.hyperviscosity,
        set: |s, v| s.hyperviscosity = v,
    },
    Parameter {
        name: "ANTI_CLUMPING_WEIGHT",
        code: 21,
        kind: NON_NEGATIVE,
        default: 0.2,
        doc: "anti-clumping weight R of the shifting concentration gradient",
        get: |s| s.shifting.anti_clumping_weight,
        set: |s, v| s.shifting.anti_clumping_weight = v,
    },
    Parameter {
        name: "ANTI_CLUMPING_EXPONENT",
        code: 22,
        kind: ParameterKind::Integer { min: 1, max: 16 },
        default: 4.0,
        doc: "anti-clumping exponent n of the shifting concentration gradient",
        get: |s| f64::from(s.shifting.anti_clumping_exponent),
        set: |s, v| s.shifting.anti_clumping_exponent = v as i32,
    },
    Parameter {
        name: "SHIFTING_GLOBAL_SPEED",
        code: 23,
        kind: ParameterKind::Flag,
        default: 0.0,
        doc: "1: the speed in D = A h |u| dt is the largest of the set (shifting stays active at \
              stagnation points); 0: each particle's own speed",
        get: |s| flag(s.shifting.global_speed),
        set: |s, v| s.shifting.global_speed = v == 1.0,
    },
    Parameter {
        name: "SHIFTING_VELOCITY_CORRECTION",
        code: 24,
        kind: ParameterKind::Integer { min: 0, max: 2 },
        default: 1.0,
        doc: "order of the Taylor expansion that corrects the velocity carried by a shifted \
              particle: 1 u' = u + grad u . dr, 2 adding dr . H(u) . dr / 2 (the Hessian of the \
              derivative stencils), 0 not corrected",
        get: |s| f64::from(s.shifting.velocity_correction_order),
        set: |s, v| s.shifting.velocity_correction_order = v as u8,
    },
    Parameter {
        name: "FREE_SURFACE",
        code: 25,
        kind: ParameterKind::Choice(&FREE_SURFACE_CHOICES),
        default: 0.0,
        doc: "free-surface detection (free-surface particles get p = 0 in the PPE), an \
              MRISPH_FREE_SURFACE_* code",
        get: |s| s.free_surface.code(),
        set: |s, v| s.free_surface = FreeSurface::of(v),
    },
    Parameter {
        name: "FREE_SURFACE_THRESHOLD",
        code: 26,
        kind: ParameterKind::Real {
            min: 0.0,
            min_open: true,
            max: 3.0,
            max_open: true,
        },
        default: 1.75,
        doc: "the divergence of position below which a fluid particle is a free-surface \
              candidate (D in the fluid's interior, about D - 1 on a flat surface; a candidate \
              is on the surface when nothing lies one smoothing length out along its normal); \
              the default is 1.75 for a 2-D solver and 2.75 for a 3-D one, and a 2-D solver \
              refuses values of 2 or more",
        get: |s| s.free_surface_threshold,
        set: |s, v| s.free_surface_threshold = v,
    },
    Parameter {
        name: "DOMAIN_MARGIN",
        code: 27,
        kind: NON_NEGATIVE,
        default: 0.5,
        doc: "how far beyond the walls' bounding box, as a fraction of its size, a fluid particle \
              may go before a step is refused with MRISPH_ERROR_LEFT_DOMAIN (sets with walls)",
        get: |s| s.domain_margin,
        set: |s, v| s.domain_margin = v,
    },
    Parameter {
        name: "DRY_WALL_HEIGHT",
        code: 28,
        kind: closed(0.0, 10.0),
        default: 1.0,
        doc: "with a free surface, a wall particle is wet when a fluid particle within its \
              extrapolation support lies at most this many of its spacings below it (against \
              gravity); a dry one (above the fluid) gets p = 0 and is left out of the fluid's \
              operators",
        get: |s| s.dry_wall_height,
        set: |s, v| s.dry_wall_height = v,
    },
    Parameter {
        name: "WALL_GAP",
        code: 29,
        kind: ParameterKind::Real {
            min: 0.0,
            min_open: false,
            max: 1.0,
            max_open: true,
        },
        default: 0.25,
        doc: "the wall gap: no fluid particle ends a step nearer a wall surface than this times \
              its spacing (its approach is limited, and one left nearer after shifting is put \
              back at the gap; 0: off)",
        get: |s| s.wall_gap,
        set: |s, v| s.wall_gap = v,
    },
    Parameter {
        name: "CLAMP_NEGATIVE_PRESSURE",
        code: 30,
        kind: ParameterKind::Flag,
        default: 1.0,
        doc: "1: with a free surface, negative pressures from the PPE are set to 0 (the ambient \
              pressure) before the velocity correction; 0: kept",
        get: |s| flag(s.clamp_negative_pressure),
        set: |s, v| s.clamp_negative_pressure = v == 1.0,
    },
    Parameter {
        name: "SLIP_WALLS",
        code: 31,
        kind: ParameterKind::Flag,
        default: 1.0,
        doc: "1: wall particles enter the velocity's derivatives (PPE source, velocity filter, \
              shifting correction) with the fluid's tangential velocity; 0: with their own \
              (the viscous term always sees no-slip)",
        get: |s| flag(s.slip_walls),
        set: |s, v| s.slip_walls = v == 1.0,
    },
    Parameter {
        name: "SURFACE_FIRST_ORDER_RADIUS",
        code: 32,
        kind: closed(0.0, 2.0),
        default: 2.0,
        doc: "fluid particles within this many smoothing lengths h_i of a free-surface particle \
              (and those particles), where the surface cuts the kernel support, use first-order \
              derivative stencils when their second-order Laplacian's negativity exceeds \
              MRISPH_PARAM_SURFACE_NEGATIVITY; 0: second order everywhere",
        get: |s| s.surface_first_order_radius,
        set: |s, v| s.surface_first_order_radius = v,
    },
    Parameter {
        name: "SURFACE_NEGATIVITY",
        code: 33,
        kind: closed(0.0, 100.0),
        default: 0.5,
        doc: "near a free surface, a second-order stencil whose Laplacian weights have negative \
              parts summing to more than this times the net weight drops to first order (0: \
              every row with a negative weight)",
        get: |s| s.surface_negativity,
        set: |s, v| s.surface_negativity = v,
    },
    Parameter {
        name: "PPE_POSITION_FRACTION",
        code: 34,
        kind: closed(0.5, 1.0),
        default: 1.0,
        doc: "theta in the fixed and hybrid modes where free-surface detection is off: the PPE \
              and the pressure gradient are evaluated at r^n + theta dt u* with the source \
              (rho0 / (theta dt)) div u*, less the carried divergence \
              (MRISPH_PARAM_PPE_CARRIED_DIVERGENCE) (1, default: the study's predicted \
              positions r*; below 1 the projection keeps the fraction 2 theta - 1 of its \
              first-order energy loss: with 0.6 a full-resolution hybrid run ends with half \
              the pressure error of 1, but one with 0.01 % longer steps ended t = 1 s with \
              larger errors than 1; with 0.75 both beat 1 in every figure, but the fixed \
              mode, which has no velocity filter, ends with a larger interface error); the \
              step ends at r^n + dt u^{n+1}",
        get: |s| s.ppe_position_fraction,
        set: |s, v| s.ppe_position_fraction = v,
    },
    Parameter {
        name: "PPE_POSITION_FRACTION_OTHER",
        code: 35,
        kind: closed(0.5, 1.0),
        default: 1.0,
        doc: "theta where free-surface detection is on (MRISPH_PARAM_FREE_SURFACE) and in the \
              variable mode; default 1, the study's: with 0.6 (the carried divergence removed) \
              the standing wave and the variable-mode Taylor-Green vortex gain accuracy, but \
              the dam break blew up or was refused in every layout (with 0.75: in the uniform \
              and MR fixed layouts)",
        get: |s| s.ppe_position_fraction_other,
        set: |s, v| s.ppe_position_fraction_other = v,
    },
    Parameter {
        name: "HYPERVISCOSITY_VARIABLE",
        code: 36,
        kind: closed(0.0, 0.5),
        default: 0.03,
        doc: "epsilon of the velocity filter (MRISPH_PARAM_HYPERVISCOSITY) in the variable mode: \
              its pair-mean source amplifies particle-scale modes at resolution interfaces \
              faster than 0.01 damps them (with 0.01 the still tank's velocity grew 0.9 % per \
              step; 0.03 also keeps the full-resolution Taylor-Green interface error at the \
              hybrid mode's); 0.01 is the study's comparison with the hybrid mode",
        get: |s| s.hyperviscosity_variable,
        set: |s, v| s.hyperviscosity_variable = v,
    },
    Parameter {
        name: "HYPERVISCOSITY_FIXED",
        code: 37,
        kind: closed(0.0, 0.5),
        default: 0.0,
        doc: "epsilon of the velocity filter (MRISPH_PARAM_HYPERVISCOSITY) in the fixed mode, \
              whose projection on h_large does not amplify on a periodic lattice (0: no filter); \
              0.005 carries the multi-resolution dam break to T = 8 (front 5.6 % from the uniform \
              run's) with the multi-resolution channel's steady error at 5.4e-3 (3.8e-4 \
              without), but the standing wave still loses its period; 0.05 keeps it oscillating \
              (period 2.3 % long) but raises the channel's error to 4.5e-2",
        get: |s| s.hyperviscosity_fixed,
        set: |s, v| s.hyperviscosity_fixed = v,
    },
    Parameter {
        name: "GRAVITY_Z",
        code: 38,
        kind: ANY_REAL,
        default: 0.0,
        doc: "body force per unit mass, z component, in m/s^2 (3-D sets only: a 2-D solver \
              refuses a non-zero value)",
        get: |s| s.gravity[2],
        set: |s, v| s.gravity[2] = v,
    },
    Parameter {
        name: "PPE_MULTIGRID_REUSE",
        code: 39,
        kind: ParameterKind::Integer { min: 1, max: 1000 },
        default: 4.0,
        doc: "solves that share one multigrid hierarchy of the AMG PPE solver (1: rebuilt for \
              every solve); the hierarchy preconditions only, so each solve still reaches the \
              PPE tolerance on its own matrix; it is rebuilt early when the boundary rows \
              change, when a solve with it fails, and after a checkpoint is written (so a run \
              restarted from the checkpoint repeats the uninterrupted one bitwise)",
        get: |s| s.ppe_multigrid_reuse as f64,
        set: |s, v| s.ppe_multigrid_reuse = v as usize,
    },
    Parameter {
        name: "PPE_CARRIED_DIVERGENCE",
        code: 40,
        kind: ParameterKind::Flag,
        default: 1.0,
        doc: "1: where theta (MRISPH_PARAM_PPE_POSITION_FRACTION, ..._OTHER) is below 1, the \
              PPE source subtracts (rho0 / dt) (1/theta - 1) div u^n at r^n (high-order, on \
              the source rule), so that a divergence carried from earlier steps is removed as \
              with theta = 1 while the 1/theta scaling still serves the step's own growth \
              (one more fit per step); 0: the plain (rho0 / (theta dt)) div u*, which \
              multiplies a carried divergence by 1 - 1/theta per step; no effect at theta = 1",
        get: |s| flag(s.ppe_carried_divergence),
        set: |s, v| s.ppe_carried_divergence = v == 1.0,
    },
    Parameter {
        name: "PPE_WARM_START_ORDER",
        code: 41,
        kind: ParameterKind::Integer { min: 0, max: 2 },
        default: 2.0,
        doc: "degree of the polynomial in time through the last pressures whose value at the \
              new time is the PPE solve's initial guess: 0 the last pressure p^n, 1 the line \
              through p^(n-1) and p^n, 2 the parabola through p^(n-2), p^(n-1), p^n (fewer \
              iterations; the solve still reaches the PPE tolerance on its own matrix, and the \
              last pressure is taken instead where it leaves the smaller starting residual); \
              lower while fewer pressures are held: after the pressure, positions or mode are \
              set and after a checkpoint is written (so a run restarted from the checkpoint \
              repeats the uninterrupted one bitwise); not used by the direct solver",
        get: |s| s.ppe_warm_start_order as f64,
        set: |s, v| s.ppe_warm_start_order = v as usize,
    },
];

impl Default for SolverSettings {
    /// The defaults of [`PARAMETERS`].
    fn default() -> Self {
        let mut s = SolverSettings {
            density: 0.0,
            viscosity: 0.0,
            gravity: [0.0; 3],
            ppe_tolerance: 0.0,
            ppe_max_iterations: 0,
            ppe_multigrid_reuse: 0,
            ppe_warm_start_order: 0,
            ppe_solver: PpeSolverKind::BiCgStabAmg,
            source_form: SourceForm::HighOrder,
            source_rule: None,
            shifting: ShiftingSettings {
                coefficient: 0.0,
                rule: None,
                own_scale_coefficient: 0.0,
                max_fraction: 0.0,
                anti_clumping_weight: 0.0,
                anti_clumping_exponent: 0,
                separation_coefficient: 0.0,
                separation_threshold: 0.0,
                velocity_correction_order: 0,
                global_speed: false,
            },
            hyperviscosity: 0.0,
            hyperviscosity_variable: 0.0,
            hyperviscosity_fixed: 0.0,
            operators: OperatorSettings::default(),
            max_cfl: 0.0,
            max_fallback_fraction: 0.0,
            free_surface: FreeSurface::Auto,
            free_surface_threshold: 0.0,
            domain_margin: 0.0,
            dry_wall_height: 0.0,
            wall_gap: 0.0,
            clamp_negative_pressure: false,
            slip_walls: false,
            surface_first_order_radius: 0.0,
            surface_negativity: 0.0,
            ppe_position_fraction: 0.0,
            ppe_position_fraction_other: 0.0,
            ppe_carried_divergence: false,
        };
        for p in &PARAMETERS {
            (p.set)(&mut s, p.default);
        }
        s
    }
}

impl Default for ShiftingSettings {
    /// The defaults of [`PARAMETERS`].
    fn default() -> Self {
        SolverSettings::default().shifting
    }
}

impl SolverSettings {
    /// The defaults for a set in S's dimension: those of [`PARAMETERS`] with the free-surface
    /// threshold of the dimension ([`Space::SURFACE_THRESHOLD`]: 1.75 in 2-D, 2.75 in 3-D).
    pub fn for_space<S: Space>() -> Self {
        Self {
            free_surface_threshold: S::SURFACE_THRESHOLD,
            ..Self::default()
        }
    }

    /// The body force in S's dimension (its first D components).
    pub fn gravity_in<S: Space>(&self) -> S::Vector {
        S::vector(|d| self.gravity[d])
    }

    /// Checks every setting against its entry of [`PARAMETERS`].
    pub fn validate(&self) -> Result<()> {
        for p in &PARAMETERS {
            p.check((p.get)(self))?;
        }
        self.operators.validate()
    }

    /// A copy with one parameter changed, checked against its entry (the copy is not
    /// validated as a whole; [`SolverSettings::validate`] does that).
    pub fn with(&self, code: i32, value: f64) -> Result<SolverSettings> {
        let p = parameter(code).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "unknown parameter {code} (see the MRISPH_PARAM_* constants)"
            ))
        })?;
        p.check(value)?;
        let mut s = *self;
        (p.set)(&mut s, value);
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_in_order_and_defaults_valid() {
        for (k, p) in PARAMETERS.iter().enumerate() {
            assert_eq!(p.code, k as i32, "{}", p.name);
            p.check(p.default).unwrap();
        }
        let d = SolverSettings::default();
        d.validate().unwrap();
        for p in &PARAMETERS {
            assert_eq!((p.get)(&d), p.default, "{}", p.name);
        }
        assert_eq!(d.operators, OperatorSettings::default());
    }

    /// Each parameter writes its own setting and nothing else: setting every parameter to a
    /// valid non-default value in turn changes exactly that parameter's reading.
    #[test]
    fn each_parameter_owns_its_setting() {
        let base = SolverSettings::default();
        for p in &PARAMETERS {
            let other = match p.kind {
                ParameterKind::Real { .. } => {
                    let v = if p.default == 0.0 {
                        0.25
                    } else {
                        p.default * 0.5
                    };
                    if p.check(v).is_ok() {
                        v
                    } else {
                        p.default * 1.5
                    }
                }
                ParameterKind::Integer { min, .. } => (min + 2) as f64,
                ParameterKind::Choice(c) => f64::from(
                    c.iter()
                        .find(|c| f64::from(c.code) != p.default)
                        .unwrap()
                        .code,
                ),
                ParameterKind::Flag => 1.0 - p.default,
            };
            let changed = base.with(p.code, other).unwrap();
            for q in &PARAMETERS {
                let expected = if q.code == p.code { other } else { q.default };
                assert_eq!((q.get)(&changed), expected, "{} changed {}", p.name, q.name);
            }
        }
    }

    #[test]
    fn out_of_range_values_are_refused_with_the_range() {
        let s = SolverSettings::default();
        let cases = [
            (0, 0.0),
            (0, 1e-310),
            (1, -1.0),
            (2, f64::INFINITY),
            (4, 1.0),
            (5, 2.5),
            (5, 0.0),
            (7, 2.5),
            (9, 3.0),
            (12, 0.5),
            (20, 0.6),
            (23, 0.5),
            (0, f64::NAN),
        ];
        for (code, v) in cases {
            let err = s.with(code, v).unwrap_err().to_string();
            assert!(
                err.contains(PARAMETERS[code as usize].name),
                "{code} {v}: {err}"
            );
        }
        assert!(s.with(99, 0.0).unwrap_err().to_string().contains("unknown"));
    }
}
