//! The stepping loop every host writes, in the library: steps to an end time with the
//! suggested (or a fixed) time step, retries a step the CFL guard refuses with a shorter one,
//! stops a run whose suggested step collapses (blown up), and reports what it did.
//!
//! [`Solver::advance`] runs the loop with a host function called after every accepted step;
//! [`Advance`] is the same loop one accepted step at a time, for hosts that must hold the solver
//! between steps (the C ABI's callback reads the solver through its handle).
//!
//! The policy, in the order a step applies it:
//! 1. the run has reached `t_end` when the time is at or past it, or the remainder is at most
//!    1e-9 of the step it would take (rounding noise, not a step: the time is set to `t_end`,
//!    which moves it by at most 1e-9 of a step);
//! 2. the step is the fixed `dt` of the policy or `Solver::suggest_dt(cfl)`;
//! 3. with the suggested step, a step below `blow_up_fraction` of the reference (the policy's,
//!    or the first suggested step of this run) stops the run as blown up: a step a thousand
//!    times below the first means a particle hundreds of times faster than any at the start;
//! 4. a step too short to change the time (below half an ulp of it: a fixed step of 1e-20 s at
//!    t = 1 s, say) is refused as an invalid argument, since the loop would never end;
//!    otherwise the step is shortened to the remainder when it would pass `t_end`, and the solver's time
//!    is then set to `t_end` exactly (`t + (t_end - t)` rounds to `t_end` whenever
//!    `t >= t_end / 2`, so this changes the time by at most an ulp in the other case);
//! 5. a step refused with [`Error::TimeStepTooLarge`] (the CFL guard) is retried with the step
//!    times `retry_factor`, up to `max_retries` times; each try is atomic (a refused step leaves
//!    the state bitwise as before). No other error is retried: the PPE's non-convergence or
//!    divergence, deficient stencils, a particle leaving the domain or a non-finite value
//!    come from the particle configuration, which a shorter step from the same state does not
//!    change, so a retry would repeat the failure at the cost of a step;
//! 6. the run stops after `max_steps` accepted steps, when the host asks, or at the first
//!    step refused after its retries (the error is returned with the report).

use std::fmt;
use std::ops::ControlFlow;

use super::Solver;
use crate::error::{Error, Result};
use crate::space::Space;

/// A remainder to `t_end` of at most this fraction of the step is taken as reached (not
/// public: cbindgen would put a public constant into the C header).
const END_TOLERANCE: f64 = 1e-9;

/// The most retries a policy may ask for (not public: cbindgen would put a public constant
/// into the C header): 64 halvings make a step 5e-20 of itself, below any time's rounding, so
/// more would only repeat refused steps (each try costs a whole step).
pub(crate) const MAX_RETRIES: u32 = 64;

/// How [`Solver::advance`] chooses, retries and stops steps (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct AdvancePolicy {
    /// CFL number of the suggested step (`Solver::suggest_dt`), in (0, 1]; default 0.2.
    pub cfl: f64,
    /// A fixed step instead of the suggested one (finite, > 0); default None.
    pub fixed_dt: Option<f64>,
    /// Retries of a step the CFL guard refused, at most 64; default 3.
    pub max_retries: u32,
    /// Factor of the step at each retry, in (0, 1); default 0.5.
    pub retry_factor: f64,
    /// With the suggested step: a suggested step below this fraction of the reference stops
    /// the run as blown up; in [0, 1), 0 switches the test off; default 1e-3. Not used with a
    /// fixed step.
    pub blow_up_fraction: f64,
    /// The reference of the blow-up test (finite, > 0); None: the first suggested step of this
    /// run. A host that advances in several calls passes the report's `reference_dt` on.
    pub reference_dt: Option<f64>,
    /// Accepted steps after which the run stops; None: no limit.
    pub max_steps: Option<u64>,
}

impl Default for AdvancePolicy {
    fn default() -> Self {
        Self {
            cfl: 0.2,
            fixed_dt: None,
            max_retries: 3,
            retry_factor: 0.5,
            blow_up_fraction: 1e-3,
            reference_dt: None,
            max_steps: None,
        }
    }
}

impl AdvancePolicy {
    /// The default policy with a fixed step `dt` (no blow-up test: nothing is suggested).
    pub fn fixed(dt: f64) -> Self {
        Self {
            fixed_dt: Some(dt),
            ..Self::default()
        }
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let invalid = |what: String| Err(Error::InvalidArgument(what));
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return invalid(format!("CFL number {} must lie in (0, 1]", self.cfl));
        }
        if let Some(dt) = self.fixed_dt {
            if !(dt.is_finite() && dt > 0.0) {
                return invalid(format!("fixed time step {dt} must be finite and positive"));
            }
        }
        if self.max_retries > MAX_RETRIES {
            return invalid(format!(
                "max retries {} must be at most {MAX_RETRIES}",
                self.max_retries
            ));
        }
        if !(self.retry_factor > 0.0 && self.retry_factor < 1.0) {
            return invalid(format!(
                "retry factor {} must lie in (0, 1)",
                self.retry_factor
            ));
        }
        if !(self.blow_up_fraction >= 0.0 && self.blow_up_fraction < 1.0) {
            return invalid(format!(
                "blow-up fraction {} must lie in [0, 1)",
                self.blow_up_fraction
            ));
        }
        if let Some(dt) = self.reference_dt {
            if !(dt.is_finite() && dt > 0.0) {
                return invalid(format!(
                    "reference time step {dt} must be finite and positive"
                ));
            }
        }
        Ok(())
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum StopReason {
    /// The solver's time is `t_end`.
    ReachedEnd,
    /// The host's function asked to stop (after the step it was called for).
    Host,
    /// The suggested step fell below `blow_up_fraction` of the reference (no step was taken
    /// with it).
    BlownUp,
    /// `max_steps` accepted steps were taken.
    MaxSteps,
    /// A step was refused after its retries, or no step could be suggested, or an argument was
    /// out of range: the error comes with the report.
    Error,
}

/// What a run did. Times in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct AdvanceReport {
    /// Why it stopped (`ReachedEnd` while it runs).
    pub stop: StopReason,
    /// Accepted steps.
    pub steps: u64,
    /// Retries: refused steps tried again with a shorter step.
    pub retries: u64,
    /// The solver's time at the end.
    pub time: f64,
    /// The shortest accepted step (infinite when none was taken).
    pub min_dt: f64,
    /// The longest accepted step (0 when none was taken).
    pub max_dt: f64,
    /// The last accepted step (0 when none was taken).
    pub last_dt: f64,
    /// The last suggested step (0 with a fixed step or before the first suggestion); on a
    /// blow-up, the step that fell below the bound.
    pub suggested_dt: f64,
    /// The blow-up test's reference (the policy's or the first suggested step; 0 while there
    /// is none): pass it on as `AdvancePolicy::reference_dt` to continue the run in another
    /// call.
    pub reference_dt: f64,
}

impl AdvanceReport {
    /// The report of a run that has taken no step yet.
    pub(crate) fn empty(time: f64) -> Self {
        Self::new(time, None)
    }

    fn new(time: f64, reference_dt: Option<f64>) -> Self {
        Self {
            stop: StopReason::ReachedEnd,
            steps: 0,
            retries: 0,
            time,
            min_dt: f64::INFINITY,
            max_dt: 0.0,
            last_dt: 0.0,
            suggested_dt: 0.0,
            reference_dt: reference_dt.unwrap_or(0.0),
        }
    }
}

/// A run that stopped on an error: the error and what the run did until then (the solver is
/// at its last accepted step).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct AdvanceError {
    /// The refused step's error (after its retries), the suggestion's, or the arguments'.
    pub error: Error,
    /// The report, with `stop` = [`StopReason::Error`].
    pub report: AdvanceReport,
}

impl fmt::Display for AdvanceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "stopped at t = {:.6e} s after {} steps ({} retries): {}",
            self.report.time, self.report.steps, self.report.retries, self.error
        )
    }
}

impl std::error::Error for AdvanceError {}

/// What one call of [`Advance::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// One step was accepted; call again.
    Stepped,
    /// The run is over (the report's `stop` says why); no step was taken by this call.
    Stopped(StopReason),
}

/// The loop of [`Solver::advance`], one accepted step per call of [`Advance::step`].
#[derive(Debug, Clone)]
pub struct Advance {
    t_end: f64,
    policy: AdvancePolicy,
    report: AdvanceReport,
    stopped: Option<StopReason>,
}

impl Advance {
    /// A run of `solver` to `t_end` (finite, not before the solver's time) under `policy`.
    pub fn new<S: Space>(solver: &Solver<S>, t_end: f64, policy: &AdvancePolicy) -> Result<Self> {
        policy.validate()?;
        if !(t_end.is_finite() && t_end >= solver.time()) {
            return Err(Error::InvalidArgument(format!(
                "end time {t_end} must be finite and not before the solver's time {}",
                solver.time()
            )));
        }
        Ok(Self {
            t_end,
            policy: *policy,
            report: AdvanceReport::new(solver.time(), policy.reference_dt),
            stopped: None,
        })
    }

    /// What the run did so far.
    pub fn report(&self) -> &AdvanceReport {
        &self.report
    }

    /// Ends the run on the host's request.
    pub fn stop_by_host(&mut self) {
        self.finish(StopReason::Host);
    }

    fn finish(&mut self, reason: StopReason) -> Progress {
        self.report.stop = reason;
        self.stopped = Some(reason);
        Progress::Stopped(reason)
    }

    /// Takes one accepted step (with its retries), or says why the run is over. On an error
    /// the run is over too (`stop` = `Error`) and the solver is at its last accepted step.
    pub fn step<S: Space>(&mut self, solver: &mut Solver<S>) -> Result<Progress> {
        if let Some(reason) = self.stopped {
            return Ok(Progress::Stopped(reason));
        }
        let result = self.try_step(solver);
        self.report.time = solver.time();
        if result.is_err() {
            self.finish(StopReason::Error);
        }
        result
    }

    fn try_step<S: Space>(&mut self, solver: &mut Solver<S>) -> Result<Progress> {
        let t = solver.time();
        if t >= self.t_end {
            return Ok(self.finish(StopReason::ReachedEnd));
        }
        if self
            .policy
            .max_steps
            .is_some_and(|m| self.report.steps >= m)
        {
            return Ok(self.finish(StopReason::MaxSteps));
        }
        let dt = match self.policy.fixed_dt {
            Some(dt) => dt,
            None => {
                let dt = solver.suggest_dt(self.policy.cfl)?;
                self.report.suggested_dt = dt;
                dt
            }
        };
        let remaining = self.t_end - t;
        if remaining <= END_TOLERANCE * dt {
            solver.time = self.t_end;
            return Ok(self.finish(StopReason::ReachedEnd));
        }
        if self.policy.fixed_dt.is_none() {
            let reference = *self.policy.reference_dt.get_or_insert(dt);
            self.report.reference_dt = reference;
            if dt < self.policy.blow_up_fraction * reference {
                return Ok(self.finish(StopReason::BlownUp));
            }
        }
        let last = dt >= remaining;
        let mut step = if last { remaining } else { dt };
        if t + step <= t {
            return Err(Error::InvalidArgument(format!(
                "a time step of {step:e} s does not change the time {t:e} s (it is below the \
                 time's rounding): the run would never reach t_end"
            )));
        }
        let mut result = solver.step(step);
        for _ in 0..self.policy.max_retries {
            if !matches!(result, Err(Error::TimeStepTooLarge { .. })) {
                break;
            }
            step *= self.policy.retry_factor;
            self.report.retries += 1;
            result = solver.step(step);
        }
        result?;
        if last && step == remaining {
            solver.time = self.t_end;
        }
        let r = &mut self.report;
        r.steps += 1;
        r.last_dt = step;
        r.min_dt = r.min_dt.min(step);
        r.max_dt = r.max_dt.max(step);
        Ok(Progress::Stepped)
    }
}

impl<S: Space> Solver<S> {
    /// Steps the flow to `t_end` under `policy` (module documentation), calling `on_step`
    /// after every accepted step (`ControlFlow::Break` stops the run there). Returns the
    /// report, whose `stop` says whether the run reached `t_end`, the host stopped it, it blew
    /// up or hit `max_steps`. Fails when an argument is out of range (before any step), when
    /// no step can be suggested, or when a step was refused after its retries: the error comes
    /// with the report (boxed: it is large), and the solver is at its last accepted step.
    pub fn advance(
        &mut self,
        t_end: f64,
        policy: &AdvancePolicy,
        mut on_step: impl FnMut(&Solver<S>) -> ControlFlow<()>,
    ) -> std::result::Result<AdvanceReport, Box<AdvanceError>> {
        let mut run = Advance::new(self, t_end, policy).map_err(|error| {
            Box::new(AdvanceError {
                error,
                report: AdvanceReport {
                    stop: StopReason::Error,
                    ..AdvanceReport::new(self.time(), None)
                },
            })
        })?;
        loop {
            match run.step(self) {
                Ok(Progress::Stepped) => {
                    if on_step(self).is_break() {
                        run.stop_by_host();
                        return Ok(*run.report());
                    }
                }
                Ok(Progress::Stopped(_)) => return Ok(*run.report()),
                Err(error) => {
                    return Err(Box::new(AdvanceError {
                        error,
                        report: *run.report(),
                    }))
                }
            }
        }
    }
}
