//! Timing of solver configurations: warm-up steps, repeats of timed steps, per-phase seconds per
//! step from the solver's statistics, summarised by median and spread.

use std::time::Instant;

use mrisph::ppe::PpeSolverKind;
use mrisph::step::PhaseTimes;
use mrisph::taylor_green::TaylorGreen;
use mrisph::{layout, MrMode, ParticleSet, Solver};
use serde::Serialize;

/// How many untimed and timed steps a measurement takes.
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    /// Timed steps per repeat.
    pub steps: usize,
    /// Untimed steps before the first repeat.
    pub warmup: usize,
    /// Repeats.
    pub repeat: usize,
}

/// The median, minimum and maximum of a sample.
pub fn median_min_max(v: &[f64]) -> (f64, f64, f64) {
    let mut v = v.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (median, v[0], v[n - 1])
}

/// A phase's name and how to read it from accumulated times.
pub type Phase = (&'static str, fn(&PhaseTimes) -> f64);

/// The phases reported, in table order (the total is the steps' wall time).
pub const PHASES: [Phase; 7] = [
    ("prediction", |t| t.prediction),
    ("ppe_build", |t| t.ppe_build),
    ("ppe_solve", |t| t.ppe_solve),
    ("pressure_gradient", |t| t.pressure_gradient),
    ("shifting", |t| t.shifting),
    ("correction", |t| t.correction()),
    ("total", |t| t.total()),
];

/// Median, minimum and maximum of a quantity, as written to JSON.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Median over repeats.
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    fn of(v: &[f64]) -> Self {
        let (median, min, max) = median_min_max(v);
        Spread { median, min, max }
    }
}

/// One configuration's measurement.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// MR mode.
    pub mode: MrMode,
    /// Particles.
    pub particles: usize,
    /// Worker threads.
    pub threads: usize,
    /// PPE solver.
    pub ppe: PpeSolverKind,
    /// Seconds per step, indexed `[repeat][phase]`.
    pub per_step: Vec<[f64; PHASES.len()]>,
    /// PPE iterations per step, per repeat.
    pub iterations: Vec<f64>,
    /// Off-diagonal non-zeros of the last PPE matrix.
    pub nonzeros: usize,
    /// Figures of the case after the run (name, value), e.g. E_k ratio and pressure error.
    pub figures: Vec<(&'static str, f64)>,
}

impl Measurement {
    /// Median, min and max of phase k (seconds per step).
    pub fn phase(&self, k: usize) -> (f64, f64, f64) {
        let v: Vec<f64> = self.per_step.iter().map(|p| p[k]).collect();
        median_min_max(&v)
    }

    /// Median seconds per step.
    pub fn total(&self) -> f64 {
        self.phase(PHASES.len() - 1).0
    }

    /// Median seconds per step of the correction phase.
    pub fn correction(&self) -> f64 {
        self.phase(PHASES.len() - 2).0
    }

    /// The measurement as JSON.
    pub fn json(&self) -> serde_json::Value {
        let phases: serde_json::Map<String, serde_json::Value> = PHASES
            .iter()
            .enumerate()
            .map(|(k, (name, _))| {
                let v: Vec<f64> = self.per_step.iter().map(|p| p[k]).collect();
                (name.to_string(), serde_json::json!(Spread::of(&v)))
            })
            .collect();
        let figures: serde_json::Map<String, serde_json::Value> = self
            .figures
            .iter()
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect();
        serde_json::json!({
            "mode": self.mode.name(),
            "particles": self.particles,
            "threads": self.threads,
            "ppe": self.ppe.name(),
            "nonzeros": self.nonzeros,
            "ppe_iterations": Spread::of(&self.iterations),
            "seconds_per_step": phases,
            "microseconds_per_particle_step": self.total() * 1e6 / self.particles as f64,
            "figures": figures,
        })
    }
}

/// A labelled configuration and its outcome (a failed configuration keeps its error).
#[derive(Debug, Clone)]
pub struct Run {
    /// What was measured.
    pub label: String,
    /// The measurement, or why it failed.
    pub outcome: Result<Measurement, String>,
}

impl Run {
    /// The measurement, if it succeeded.
    pub fn ok(&self) -> Option<&Measurement> {
        self.outcome.as_ref().ok()
    }

    /// The run as JSON: the measurement, or the label with the error.
    pub fn json(&self) -> serde_json::Value {
        let mut v = match &self.outcome {
            Ok(m) => m.json(),
            Err(e) => serde_json::json!({ "error": e }),
        };
        v["label"] = serde_json::json!(self.label);
        v
    }
}

/// Figures of a case after a run: (name, value) pairs.
pub type Figures = Box<dyn Fn(&Solver) -> Vec<(&'static str, f64)>>;

/// A solver ready to be stepped, with its time step and how to report its figures.
pub struct Case {
    /// The solver (mode, threads and PPE solver set).
    pub solver: Solver,
    /// Its time step.
    pub dt: f64,
    /// The figures of the case after a run.
    pub figures: Figures,
}

/// A Taylor-Green particle set: band layout at resolution `scale`, or a uniform lattice of
/// spacing `1 / side` when `side` > 0. Returns the set and its smallest spacing.
pub fn taylor_green_particles(scale: f64, side: usize) -> (ParticleSet, f64) {
    let (pos, spacing) = if side > 0 {
        layout::uniform_layout(1.0 / side as f64)
    } else {
        layout::band_layout(0.01 / scale, 0.005 / scale, 0.0)
    };
    let d_min = spacing.iter().copied().fold(f64::INFINITY, f64::min);
    let mut set = ParticleSet::new();
    set.add(&pos, &spacing).expect("valid layout");
    (set, d_min)
}

/// The Taylor-Green case at Re = 1e6 on `set`, dt = 0.15 d_min / U.
pub fn taylor_green_case(
    set: &ParticleSet,
    d_min: f64,
    mode: MrMode,
    threads: usize,
    ppe: Option<PpeSolverKind>,
) -> Result<Case, String> {
    let tg = TaylorGreen::RE_1E6;
    let mut solver = tg.solver(set).map_err(|e| e.to_string())?;
    configure(&mut solver, mode, threads, ppe)?;
    Ok(Case {
        solver,
        dt: 0.15 * d_min / tg.speed,
        figures: Box::new(move |s| {
            let f = tg.figures(s, 0.02);
            vec![
                ("energy_ratio", f.energy_ratio),
                ("pressure_error", f.pressure_error),
            ]
        }),
    })
}

/// Parameters (code, value) of `--set`, applied by [`configure`] to every solver it sets up.
pub static PARAMETER_OVERRIDES: std::sync::OnceLock<Vec<(i32, f64)>> = std::sync::OnceLock::new();

/// Parses NAME=VALUE into a parameter code and value (NAME as in [`mrisph::step::PARAMETERS`]).
pub fn parse_parameter(text: &str) -> Result<(i32, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("'{text}' is not NAME=VALUE"))?;
    let parameter = mrisph::step::PARAMETERS
        .iter()
        .find(|p| p.name.eq_ignore_ascii_case(name.trim()))
        .ok_or_else(|| format!("no parameter named {name}"))?;
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|e| format!("value of {name}: {e}"))?;
    Ok((parameter.code, value))
}

/// Sets mode, threads, (optionally) the PPE solver and the `--set` parameters.
pub fn configure(
    solver: &mut Solver,
    mode: MrMode,
    threads: usize,
    ppe: Option<PpeSolverKind>,
) -> Result<(), String> {
    solver.set_mode(mode);
    solver.set_threads(threads).map_err(|e| e.to_string())?;
    for &(code, value) in PARAMETER_OVERRIDES.get().map_or(&[][..], |v| &v[..]) {
        solver
            .set_parameter(code, value)
            .map_err(|e| e.to_string())?;
    }
    if let Some(k) = ppe {
        let mut settings = *solver.settings();
        settings.ppe_solver = k;
        solver.set_settings(settings).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Times a case: `plan.warmup` untimed steps, then `plan.repeat` runs of `plan.steps` steps.
pub fn measure(plan: Plan, mut case: Case) -> Result<Measurement, String> {
    let dt = case.dt;
    let solver = &mut case.solver;
    let step = |solver: &mut Solver| -> Result<(), String> {
        solver
            .step(dt)
            .map_err(|e| format!("step {} failed: {e}", solver.stats().steps + 1))
    };
    for _ in 0..plan.warmup {
        step(solver)?;
    }
    let mut per_step = Vec::new();
    let mut iterations = Vec::new();
    for _ in 0..plan.repeat {
        let before = solver.stats();
        let wall = Instant::now();
        for _ in 0..plan.steps {
            step(solver)?;
        }
        let wall = wall.elapsed().as_secs_f64();
        let after = solver.stats();
        let (a, b) = (after.times, before.times);
        // The measured steps write no output: its time stays 0.
        let mut delta = PhaseTimes::default();
        delta.prediction = a.prediction - b.prediction;
        delta.ppe_build = a.ppe_build - b.ppe_build;
        delta.ppe_solve = a.ppe_solve - b.ppe_solve;
        delta.pressure_gradient = a.pressure_gradient - b.pressure_gradient;
        delta.shifting = a.shifting - b.shifting;
        let mut row = [0.0; PHASES.len()];
        for (k, (_, f)) in PHASES.iter().enumerate() {
            row[k] = f(&delta) / plan.steps as f64;
        }
        // The total is the wall time of the steps (phases plus the checks between them).
        row[PHASES.len() - 1] = wall / plan.steps as f64;
        per_step.push(row);
        let its = after.total_ppe_iterations - before.total_ppe_iterations;
        iterations.push(its as f64 / plan.steps as f64);
    }
    Ok(Measurement {
        mode: solver.mode(),
        particles: solver.len(),
        threads: solver.threads(),
        ppe: solver.settings().ppe_solver,
        per_step,
        iterations,
        nonzeros: solver.stats().last_ppe_nonzeros,
        figures: (case.figures)(solver),
    })
}
