//! mrisph-bench: release-mode timings of mrisph, side by side in one run
//! (`cargo run --release -p mrisph-bench -- <command> [options]`; `bash scripts/bench.sh` runs
//! the standard set).
//!
//! - `taylor-green`: the Taylor-Green case (band layout, 25,000 particles at scale 1,
//!   dt = 0.15 d_min / U) in several MR modes: after W warm-up steps, R repeats of N steps per
//!   mode; per-phase seconds per step (median and spread), PPE iterations, non-zeros, and the
//!   hybrid/fixed and variable/fixed ratios of the same run.
//! - `threads`, `solvers`, `scaling`: the same case at several thread counts, PPE solvers, or
//!   sizes and layouts.
//! - `walls`: the dam break and the still tank (mrisph::cases), the uniform layout at the fine
//!   spacing against the multi-resolution layout in each MR mode, from t = 0 at the fine
//!   spacing's body-force time step; per-phase times, PPE iterations and the MR/uniform ratio.
//! - `dam-run`: the dam break from rest to T (default 3, the end of the front comparison) with
//!   the suggested time step, uniform fine against the MR layout in each mode: the wall time of
//!   the whole run, steps, PPE iterations, the front against the uniform run and the
//!   experiments, and the MR/uniform wall-time ratios; `--graded-walls` adds the MR layout with
//!   walls of two spacings in each mode.
//! - `operators`: stencil build + gradient + Laplacian; `floor`: memory bandwidth and the PPE
//!   product and stencil build against it.
//! - `memory-order`: the Taylor-Green case after a number of steps, stepped in the run's order
//!   of the particles against the same state sorted by cells, in turns.
//!
//! `--json FILE` writes every number; a configuration that fails is reported (in the table and
//! in the JSON, with its error) and the program exits with status 1 after the others ran.

mod dam_run;
mod kernels;
mod measure;
mod memory_order;
mod operators_3d;
mod periodic_3d;
mod report;
mod walls_3d;
mod work_precision;
mod spheric;

use clap::{Args, Parser, Subcommand, ValueEnum};
use mrisph::ppe::PpeSolverKind;
use mrisph::MrMode;

use measure::{measure, taylor_green_case, taylor_green_particles, Plan, Run};
use report::{finish, print_table};

#[derive(Parser)]
#[command(name = "mrisph-bench", about = "Release-mode timings of mrisph")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// An MR mode on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Mode {
    Fixed,
    Variable,
    Hybrid,
}

impl From<Mode> for MrMode {
    fn from(m: Mode) -> Self {
        match m {
            Mode::Fixed => MrMode::Fixed,
            Mode::Variable => MrMode::Variable,
            Mode::Hybrid => MrMode::Hybrid,
        }
    }
}

/// A PPE solver on the command line.
#[derive(Clone, Copy, ValueEnum)]
enum Ppe {
    Amg,
    Jacobi,
    Lu,
}

impl From<Ppe> for PpeSolverKind {
    fn from(p: Ppe) -> Self {
        match p {
            Ppe::Amg => PpeSolverKind::BiCgStabAmg,
            Ppe::Jacobi => PpeSolverKind::BiCgStabJacobi,
            Ppe::Lu => PpeSolverKind::SparseLu,
        }
    }
}

/// A layout of the scaling runs.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum Layout {
    Band,
    Uniform,
}

/// A wall-bounded case of the `walls` command.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum WallCase {
    Dam,
    Tank,
}

/// Options shared by the stepping commands.
#[derive(Args, Clone)]
struct Common {
    /// MR modes.
    #[arg(long, value_delimiter = ',', default_values = ["fixed", "variable", "hybrid"])]
    modes: Vec<Mode>,
    /// Resolution scale (1: 25,000 band particles).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Timed steps per repeat.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Untimed steps first.
    #[arg(long, default_value_t = 3)]
    warmup: u64,
    /// Repeats.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    repeat: u64,
    /// Worker threads of the solver.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    threads: u64,
    /// PPE solver (default: the library's).
    #[arg(long, value_enum)]
    ppe: Option<Ppe>,
    /// Multiplies each case's time step (a study option; large values make steps fail).
    #[arg(long, default_value_t = 1.0)]
    dt_scale: f64,
    /// Also write the numbers as JSON.
    #[arg(long)]
    json: Option<String>,
    /// Solver parameters NAME=VALUE (the names of MRISPH_PARAM_* without the prefix, e.g.
    /// PPE_MULTIGRID_REUSE=1), set on every Taylor-Green solver of the run.
    #[arg(long = "set", value_parser = measure::parse_parameter)]
    set: Vec<(i32, f64)>,
}

impl Common {
    fn plan(&self) -> Plan {
        Plan {
            steps: self.steps as usize,
            warmup: self.warmup as usize,
            repeat: self.repeat as usize,
        }
    }

    fn modes(&self) -> Vec<MrMode> {
        self.modes.iter().map(|&m| m.into()).collect()
    }
}

#[derive(Subcommand)]
enum Command {
    /// The Taylor-Green case in each mode, side by side.
    TaylorGreen(Common),
    /// The Taylor-Green case at several thread counts.
    Threads {
        #[command(flatten)]
        common: Common,
        /// Thread counts.
        #[arg(long, value_delimiter = ',', default_values_t = [1u64, 2])]
        threads_list: Vec<u64>,
    },
    /// The PPE solvers side by side.
    Solvers {
        #[command(flatten)]
        common: Common,
        /// PPE solvers.
        #[arg(long, value_delimiter = ',', default_values = ["amg", "jacobi", "lu"])]
        ppe_list: Vec<Ppe>,
    },
    /// Per-particle-step cost over sizes and layouts.
    Scaling {
        #[command(flatten)]
        common: Common,
        /// Layouts.
        #[arg(long, value_delimiter = ',', default_values = ["band", "uniform"])]
        layouts: Vec<Layout>,
        /// Particle counts, about (25k, 1.6M, ...).
        #[arg(long, value_delimiter = ',', default_values = ["25k", "100k", "400k", "1.6M"], value_parser = size)]
        sizes: Vec<usize>,
    },
    /// The dam break and the still tank: uniform fine against multi-resolution.
    Walls {
        #[command(flatten)]
        common: Common,
        /// Cases.
        #[arg(long, value_delimiter = ',', default_values = ["dam", "tank"])]
        cases: Vec<WallCase>,
        /// Coarse spacings per column width (dam) or depth (tank); the fine spacing is half.
        #[arg(long, default_value_t = 20)]
        n: usize,
    },
    /// The dam break from rest to T with the suggested step: uniform fine against MR, whole runs.
    DamRun {
        /// MR modes.
        #[arg(long, value_delimiter = ',', default_values = ["fixed", "variable", "hybrid"])]
        modes: Vec<Mode>,
        /// Coarse spacings per column width; the fine spacing is half.
        #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(4..=400))]
        n: u64,
        /// End of each run in T = t sqrt(2 g / a).
        #[arg(long, default_value_t = 3.0)]
        t_end: f64,
        /// CFL number of the suggested time step.
        #[arg(long, default_value_t = 0.2)]
        cfl: f64,
        /// Worker threads of the solver.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
        threads: u64,
        /// Also run the MR layout with walls of two spacings (a fine skin, coarse behind).
        #[arg(long)]
        graded_walls: bool,
        /// Run only the uniform layout (a reference front for the runs of other processes).
        #[arg(long)]
        uniform_only: bool,
        /// Also write the numbers as JSON.
        #[arg(long)]
        json: Option<String>,
    },
    /// The 3-D wall cases at full size: still tank, square duct, cost, constants.
    #[command(name = "walls-3d")]
    Walls3d(walls_3d::Walls3d),
    /// SPHERIC benchmark 2 (dam break onto a box, 3-D) from rest: probes against the record.
    Spheric(spheric::SphericArgs),
    /// Stencil build + gradient + Laplacian.
    Operators {
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// The discretisation benchmark in the unit cube (docs/operators_3d.md).
    #[command(name = "operators-3d")]
    Operators3d {
        /// Coarse cells per unit length (multiples of 4), one table each; orders between them.
        #[arg(long, value_delimiter = ',', default_values_t = [24usize, 32, 40, 48])]
        n: Vec<usize>,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// The most stencil rows built at a time (bounds the memory).
        #[arg(long, default_value_t = 40_000)]
        chunk: usize,
        /// Also write the output to this file.
        #[arg(long)]
        out: Option<String>,
        /// Write the slice y = 0.5 of the last resolution as CSV.
        #[arg(long)]
        csv: Option<String>,
    },
    /// Taylor-Green error against computer time over resolutions (band MR modes, uniform).
    WorkPrecision(work_precision::WorkPrecision),
    /// The periodic 3-D cases (extruded Taylor-Green vortex, ABC flow) and their cost.
    #[command(name = "periodic-3d")]
    Periodic3d(periodic_3d::Periodic3d),
    /// The particles' order in memory: a mixed state against the same state in cell order.
    #[command(name = "memory-order")]
    MemoryOrder(memory_order::MemoryOrder),
    /// Memory bandwidth and the PPE product and stencil build against it.
    Floor {
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        #[arg(long)]
        json: Option<String>,
    },
}

/// A particle count such as 25k or 1.6M.
fn size(s: &str) -> Result<usize, String> {
    let (num, mult) = match s.chars().last() {
        Some('k' | 'K') => (&s[..s.len() - 1], 1e3),
        Some('M' | 'm') => (&s[..s.len() - 1], 1e6),
        _ => (s, 1.0),
    };
    let v: f64 = num.parse().map_err(|e| format!("size {s}: {e}"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("size {s} must be positive"));
    }
    Ok((v * mult).round() as usize)
}

/// Measures the Taylor-Green case for each (label, mode, threads, PPE solver).
fn taylor_green_runs(
    c: &Common,
    configurations: impl IntoIterator<Item = (String, MrMode, usize, Option<PpeSolverKind>)>,
    (set, d_min): (&mrisph::ParticleSet, f64),
) -> Vec<Run> {
    configurations
        .into_iter()
        .map(|(label, mode, threads, ppe)| Run {
            outcome: taylor_green_case(set, d_min, mode, threads, ppe).and_then(|mut case| {
                case.dt *= c.dt_scale;
                measure(c.plan(), case)
            }),
            label,
        })
        .collect()
}

fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Periodic3d(c) => periodic_3d::run(c),
        Command::WorkPrecision(c) => work_precision::run(c),
        Command::MemoryOrder(c) => memory_order::run(c),
        Command::TaylorGreen(c) => {
            let (set, d_min) = taylor_green_particles(c.scale, 0);
            let t = c.threads as usize;
            let ppe = c.ppe.map(Into::into);
            let configs = c
                .modes()
                .into_iter()
                .map(|m| (format!("{} {t} thr", m.name()), m, t, ppe));
            let runs = taylor_green_runs(&c, configs, (&set, d_min));
            print_table(
                &format!(
                    "Taylor-Green band case: {} particles, {t} thread(s), {} steps x {} repeats after {} warm-up",
                    set.len(),
                    c.steps,
                    c.repeat,
                    c.warmup
                ),
                &runs,
            );
            finish("taylor-green", c.plan(), &runs, c.json.as_deref())
        }
        Command::Threads {
            common: c,
            threads_list,
        } => {
            let (set, d_min) = taylor_green_particles(c.scale, 0);
            let ppe = c.ppe.map(Into::into);
            let mut configs = Vec::new();
            for m in c.modes() {
                for &t in &threads_list {
                    configs.push((format!("{} {t} thr", m.name()), m, t as usize, ppe));
                }
            }
            let runs = taylor_green_runs(&c, configs, (&set, d_min));
            print_table(
                &format!("Thread scaling, {} band particles", set.len()),
                &runs,
            );
            for m in c.modes() {
                let of = |t: usize| {
                    runs.iter()
                        .filter_map(Run::ok)
                        .find(|r| r.mode == m && r.threads == t)
                        .map(|r| r.total())
                };
                if let Some(one) = of(1) {
                    for &t in threads_list.iter().filter(|&&t| t != 1) {
                        if let Some(tt) = of(t as usize) {
                            println!("{}: {t} threads {:.2}x faster than 1", m.name(), one / tt);
                        }
                    }
                }
            }
            finish("threads", c.plan(), &runs, c.json.as_deref())
        }
        Command::Solvers {
            common: c,
            ppe_list,
        } => {
            let (set, d_min) = taylor_green_particles(c.scale, 0);
            let t = c.threads as usize;
            let mut configs = Vec::new();
            for m in c.modes() {
                for &k in &ppe_list {
                    let k: PpeSolverKind = k.into();
                    configs.push((format!("{} {}", m.name(), k.name()), m, t, Some(k)));
                }
            }
            let runs = taylor_green_runs(&c, configs, (&set, d_min));
            print_table(
                &format!("PPE solvers, {} band particles, {t} thread(s)", set.len()),
                &runs,
            );
            finish("solvers", c.plan(), &runs, c.json.as_deref())
        }
        Command::Scaling {
            common: c,
            layouts,
            sizes,
        } => scaling(&c, &layouts, &sizes),
        Command::Walls {
            common: c,
            cases,
            n,
        } => walls(&c, &cases, n),
        Command::Walls3d(a) => walls_3d::run(&a),
        Command::DamRun {
            modes,
            n,
            t_end,
            cfl,
            threads,
            graded_walls,
            uniform_only,
            json,
        } => {
            if !(t_end.is_finite() && t_end > 0.0) {
                return Err(format!("--t-end {t_end} must be positive"));
            }
            let options = dam_run::Options {
                n: n as usize,
                t_end,
                cfl,
                threads: threads as usize,
                modes: modes.iter().map(|&m| m.into()).collect(),
                graded_walls,
                uniform_only,
            };
            dam_run::dam_run(&options, json.as_deref())
        }
        Command::Spheric(a) => spheric::run(&a),
        Command::Operators {
            scale,
            threads,
            repeat,
        } => kernels::operators(scale, threads, repeat),
        Command::Operators3d {
            n,
            threads,
            chunk,
            out,
            csv,
        } => operators_3d::operators_3d(&operators_3d::Options {
            n,
            threads,
            chunk,
            out,
            csv,
        }),
        Command::Floor {
            scale,
            threads,
            repeat,
            json,
        } => kernels::floor(scale, threads, repeat, json.as_deref()),
    }
}

fn scaling(c: &Common, layouts: &[Layout], sizes: &[usize]) -> Result<(), String> {
    let t = c.threads as usize;
    let ppe = c.ppe.map(Into::into);
    let mut runs = Vec::new();
    let mut groups = Vec::new();
    for &layout in layouts {
        let name = if layout == Layout::Band {
            "band"
        } else {
            "uniform"
        };
        for &size in sizes {
            let (set, d_min) = match layout {
                // 25,000 particles per unit scale squared.
                Layout::Band => taylor_green_particles((size as f64 / 25_000.0).sqrt(), 0),
                // A side that is a multiple of 10 near sqrt(size).
                Layout::Uniform => {
                    let side = (((size as f64).sqrt() / 10.0).round() as usize).max(1) * 10;
                    taylor_green_particles(1.0, side)
                }
            };
            for m in c.modes() {
                let label = format!("{name} {} {}", m.name(), set.len());
                let configs = [(label, m, t, ppe)];
                let run = taylor_green_runs(c, configs, (&set, d_min)).remove(0);
                if let Some(r) = run.ok() {
                    println!(
                        "  {}: {:.2} ms/step, {:.3} us per particle-step",
                        run.label,
                        r.total() * 1e3,
                        r.total() * 1e6 / r.particles as f64
                    );
                }
                groups.push((name, m));
                runs.push(run);
            }
        }
    }
    print_table(&format!("Size scaling, {t} thread(s)"), &runs);
    for &layout in layouts {
        let name = if layout == Layout::Band {
            "band"
        } else {
            "uniform"
        };
        for m in c.modes() {
            let group: Vec<_> = runs
                .iter()
                .zip(&groups)
                .filter(|(_, g)| **g == (name, m))
                .filter_map(|(r, _)| r.ok())
                .collect();
            if let (Some(first), Some(last)) = (group.first(), group.last()) {
                let cost = |r: &measure::Measurement| r.total() / r.particles as f64;
                println!(
                    "{name} {}: per-particle-step cost at {} particles is {:.2}x that at {}",
                    m.name(),
                    last.particles,
                    cost(last) / cost(first),
                    first.particles
                );
            }
        }
    }
    finish("scaling", c.plan(), &runs, c.json.as_deref())
}

/// The wall-bounded cases: for each, the uniform layout at the fine spacing (hybrid mode), then
/// the MR layout in each mode, side by side, with the MR/uniform per-step ratios.
fn walls(c: &Common, cases: &[WallCase], n: usize) -> Result<(), String> {
    use mrisph::cases::{dam_break, tank, Layout as CaseLayout, G};
    let t = c.threads as usize;
    let ppe = c.ppe.map(Into::into);
    let mut runs = Vec::new();
    for &case in cases {
        let name = if case == WallCase::Dam { "dam" } else { "tank" };
        let build = |layout| match case {
            WallCase::Dam if layout == CaseLayout::Uniform => dam_break::case(2 * n, layout),
            WallCase::Dam => dam_break::case(n, layout),
            WallCase::Tank if layout == CaseLayout::Uniform => tank::case(2 * n, layout),
            WallCase::Tank => tank::case(n, layout),
        };
        let mut configs = vec![(CaseLayout::Uniform, MrMode::Hybrid)];
        configs.extend(
            c.modes()
                .into_iter()
                .map(|m| (CaseLayout::MultiResolution, m)),
        );
        let mut group = Vec::new();
        for (layout, mode) in configs {
            let kind = if layout == CaseLayout::Uniform {
                "uniform fine"
            } else {
                "MR"
            };
            let label = format!("{name} {kind} {}", mode.name());
            let outcome = build(layout).map_err(|e| e.to_string()).and_then(|setup| {
                let mut solver = setup.solver(mode, t).map_err(|e| e.to_string())?;
                measure::configure(&mut solver, mode, t, ppe)?;
                let dt = 0.1 * (setup.d_fine / G).sqrt() * c.dt_scale;
                let figures: measure::Figures = if case == WallCase::Dam {
                    Box::new(|s| vec![("front_over_a", dam_break::front(s))])
                } else {
                    Box::new(|s| {
                        let (u, v) = (&s.velocity()[0], &s.velocity()[1]);
                        let max = u
                            .iter()
                            .zip(v)
                            .map(|(a, b)| a.hypot(*b))
                            .fold(0.0, f64::max);
                        vec![("max_speed", max)]
                    })
                };
                measure(
                    c.plan(),
                    measure::Case {
                        solver,
                        dt,
                        figures,
                    },
                )
            });
            group.push(runs.len());
            runs.push(Run { label, outcome });
        }
        let uniform = runs[group[0]].ok().map(|m| m.total());
        for &k in &group[1..] {
            if let (Some(u), Some(m)) = (uniform, runs[k].ok()) {
                println!(
                    "{}: per step {:.3}x the uniform fine layout",
                    runs[k].label,
                    m.total() / u
                );
            }
        }
    }
    print_table(
        &format!(
            "Wall-bounded cases, {t} thread(s), {} steps x {} repeats",
            c.steps, c.repeat
        ),
        &runs,
    );
    finish("walls", c.plan(), &runs, c.json.as_deref())
}

fn main() {
    let cli = Cli::parse();
    let overrides = match &cli.command {
        Command::TaylorGreen(c) => c.set.clone(),
        Command::Threads { common, .. } | Command::Solvers { common, .. } => common.set.clone(),
        _ => Vec::new(),
    };
    measure::PARAMETER_OVERRIDES
        .set(overrides)
        .expect("set once, before any solver");
    if let Err(e) = run(cli.command) {
        eprintln!("mrisph-bench: {e}");
        std::process::exit(1);
    }
}
