//! Checkpoints: the whole state of a solver in a versioned binary file with a checksum, written
//! atomically (temporary file, then rename), so that a crash mid-write leaves the previous
//! checkpoint intact.
//!
//! Layout (little endian): magic `MRISPHCK`, format version (u32), payload length (u64), the
//! payload, then the CRC-32 (IEEE) of everything after the magic. The payload of version 5
//! holds the dimension D (u8: 2 or 3), the particles (D coordinate columns, spacings, kinds,
//! D periodic axis flags and the box's D lower and D upper bounds), velocity (D columns),
//! pressure,
//! time, MR mode, every parameter of the settings table as (code u32, value f64) pairs, the
//! statistics (with the kinetic-energy budget since version 4) and the thread count: a run continued from a checkpoint is bitwise identical to one that never
//! stopped. The density is not stored: it is the kernel sum of the positions. A file is loaded
//! only as its own dimension ([`load`] of a 2-D file as 3-D, and back, is refused naming both;
//! [`dimension`] tells a file's). Version 4 files (the layout of version 5 without the
//! dimension: 2-D) are still read, as 2-D. A parameter
//! missing from a file (written before the parameter existed) keeps its default; an unknown
//! code, or a code given twice, is refused. Not stored: the walls' velocity of the step before
//! (the first step after a load sees no wall acceleration, as the first step of a run does;
//! walls at a constant velocity, or fixed, continue bitwise). Version 3 files (no energy budget:
//! it counts from the load) and version 2 files (before wall particles: every particle fluid,
//! periodic along both axes or none) are still read, with `PPE_POSITION_FRACTION` = 1, the
//! value they were computed with (a fixed- or variable-mode run continued from such a file
//! gets the close-pair separation, which acts in every mode, and so departs from the run
//! that wrote it). A file without
//! `HYPERVISCOSITY_VARIABLE` (written when `HYPERVISCOSITY` was the velocity filter of both
//! pair-mean modes) gives the variable mode the file's `HYPERVISCOSITY`. (A build older than
//! these parameters refuses a current file: "unknown parameter code 36".)

use std::path::Path;

use super::write_atomically;
use crate::error::{Error, Result};
use crate::mr::MrMode;
use crate::particles::{ParticleKind, ParticleSet, PeriodicBox};
use crate::space::Space;
use crate::step::{
    parameter, EnergyBudget, PhaseTimes, Solver, SolverSettings, SolverStats, PARAMETERS,
};

const MAGIC: &[u8; 8] = b"MRISPHCK";
/// The format version this build writes and reads.
pub(crate) const FORMAT_VERSION: u32 = 5;
/// The first format version that records the dimension (older files are 2-D).
const FIRST_WITH_DIMENSION: u32 = 5;
/// The oldest format version this build still reads.
const OLDEST_READABLE: u32 = 2;

/// CRC-32 (IEEE 802.3, reflected, as zlib and PNG use).
pub fn crc32(data: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc = TABLE[((crc ^ u32::from(b)) & 0xFF) as usize] ^ (crc >> 8);
    }
    crc ^ 0xFFFF_FFFF
}

#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn slice(&mut self, v: &[f64]) {
        v.iter().for_each(|&x| self.f64(x));
    }
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

fn corrupt(path: &Path, reason: impl Into<String>) -> Error {
    Error::Checkpoint {
        path: path.display().to_string(),
        reason: reason.into(),
    }
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> std::result::Result<&[u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let end = end.ok_or("the payload ends early")?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> std::result::Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> std::result::Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> std::result::Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self) -> std::result::Result<f64, String> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn vec(&mut self, n: usize) -> std::result::Result<Vec<f64>, String> {
        let bytes = self.take(n.checked_mul(8).ok_or("length overflow")?)?;
        Ok(bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    }
}

fn mode_code(mode: MrMode) -> u8 {
    match mode {
        MrMode::Fixed => 0,
        MrMode::Variable => 1,
        MrMode::Hybrid => 2,
    }
}

/// Writes the solver's state to `path` atomically, adding the time it took to the solver's
/// output time.
pub fn save<S: Space>(solver: &Solver<S>, path: &Path) -> Result<()> {
    let start = std::time::Instant::now();
    let result = save_state(solver, path);
    // The run restarted from this checkpoint builds its multigrid hierarchy afresh: so does
    // this one, so that both go on bitwise alike.
    solver.renew_multigrid();
    solver.record_output_time(start.elapsed().as_secs_f64());
    result
}

fn save_state<S: Space>(solver: &Solver<S>, path: &Path) -> Result<()> {
    let mut w = Writer::default();
    let p = solver.particles();
    let n = p.len();
    w.u8(S::D as u8);
    w.u64(n as u64);
    for column in p.coords() {
        w.slice(column);
    }
    w.slice(p.spacing());
    for kind in p.kinds() {
        w.u8(*kind as u8);
    }
    match p.periodic() {
        Some(b) => {
            // Code 2: per-axis flags, then the box (code 1, both axes, is read from version 2).
            w.u8(2);
            for &axis in b.axes.as_ref() {
                w.u8(u8::from(axis));
            }
            w.slice(b.min.as_ref());
            w.slice(b.max.as_ref());
        }
        None => w.u8(0),
    }
    for column in solver.velocity() {
        w.slice(column);
    }
    w.slice(solver.pressure());
    w.f64(solver.time());
    w.u8(mode_code(solver.mode()));
    let settings = solver.settings();
    w.u64(PARAMETERS.len() as u64);
    for parameter in &PARAMETERS {
        w.u32(parameter.code as u32);
        w.f64((parameter.get)(settings));
    }
    let st = solver.stats();
    let t = &st.times;
    w.u64(st.steps);
    w.u64(st.failed_steps);
    w.slice(&[
        t.prediction,
        t.ppe_build,
        t.ppe_solve,
        t.pressure_gradient,
        t.shifting,
        t.output,
    ]);
    w.u64(st.last_ppe_iterations as u64);
    w.f64(st.last_ppe_residual);
    w.u64(st.total_ppe_iterations);
    w.f64(st.max_ppe_residual);
    w.u64(st.last_ppe_nonzeros as u64);
    w.u64(st.last_fallbacks as u64);
    w.u64(st.total_fallbacks);
    let e = st.energy;
    w.slice(&[e.prediction, e.projection, e.filter, e.shifting]);
    w.u64(solver.threads() as u64);

    let mut body = Vec::with_capacity(w.0.len() + 12);
    body.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    body.extend_from_slice(&(w.0.len() as u64).to_le_bytes());
    body.extend_from_slice(&w.0);
    let crc = crc32(&body);
    write_atomically(path, |out| {
        out.write_all(MAGIC)?;
        out.write_all(&body)?;
        out.write_all(&crc.to_le_bytes())
    })
}

/// The checked frame of a checkpoint file: its format version and payload.
fn payload<'a>(path: &Path, data: &'a [u8]) -> Result<(u32, &'a [u8])> {
    if data.len() < 8 || &data[..8] != MAGIC {
        return Err(corrupt(
            path,
            "not an mrisph checkpoint (no MRISPHCK signature)",
        ));
    }
    if data.len() < 8 + 4 + 8 + 4 {
        return Err(corrupt(path, "truncated: the file ends inside its header"));
    }
    let version = u32::from_le_bytes(data[8..12].try_into().expect("4 bytes"));
    if !(OLDEST_READABLE..=FORMAT_VERSION).contains(&version) {
        let why = if version < OLDEST_READABLE {
            " (an older mrisph wrote it; that version stored the settings in another layout: \
             rerun the case, or read the file with the mrisph release that wrote it)"
        } else {
            " (a newer mrisph wrote it)"
        };
        return Err(corrupt(
            path,
            format!(
                "format version {version}; this build reads versions {OLDEST_READABLE} to \
                 {FORMAT_VERSION}{why}"
            ),
        ));
    }
    let length = u64::from_le_bytes(data[12..20].try_into().expect("8 bytes"));
    let expected = 20u64.checked_add(length).and_then(|l| l.checked_add(4));
    if expected != Some(data.len() as u64) {
        return Err(corrupt(
            path,
            format!(
                "truncated or padded: {} bytes where the header announces {}",
                data.len(),
                expected.map_or("too many".into(), |e| e.to_string())
            ),
        ));
    }
    let (body, tail) = data[8..].split_at(data.len() - 12);
    let stored = u32::from_le_bytes(tail.try_into().expect("4 bytes"));
    if crc32(body) != stored {
        return Err(corrupt(path, "checksum mismatch: the file is corrupted"));
    }
    Ok((version, &body[12..]))
}

/// Reads the particles of a payload.
fn read_particles<S: Space>(
    r: &mut Reader<'_>,
    version: u32,
) -> std::result::Result<ParticleSet<S>, String> {
    let n = r.u64()? as usize;
    if n == 0 || n > r.data.len() / 8 {
        return Err(format!("implausible particle count {n}"));
    }
    let mut columns = Vec::with_capacity(S::D);
    for _ in 0..S::D {
        columns.push(r.vec(n)?);
    }
    let spacing = r.vec(n)?;
    let mut positions = Vec::with_capacity(S::D * n);
    for i in 0..n {
        positions.extend(columns.iter().map(|c| c[i]));
    }
    let mut kinds = vec![ParticleKind::Fluid; n];
    if version >= 3 {
        for (i, kind) in kinds.iter_mut().enumerate() {
            let code = r.u8()?;
            *kind = ParticleKind::from_code(i32::from(code))
                .ok_or_else(|| format!("particle {i}: unknown kind code {code}"))?;
        }
    }
    let mut particles = ParticleSet::<S>::empty();
    // Runs of one kind keep the stored order.
    let mut start = 0;
    while start < n {
        let end = (start..n).find(|&j| kinds[j] != kinds[start]).unwrap_or(n);
        particles
            .add_kind(
                kinds[start],
                &positions[S::D * start..S::D * end],
                &spacing[start..end],
            )
            .map_err(|e| e.to_string())?;
        start = end;
    }
    let axes = match r.u8()? {
        0 => None,
        1 => Some(S::flags(|_| true)),
        2 if version >= 3 => {
            let flags = r.take(S::D)?.to_vec();
            if flags.iter().any(|&f| f > 1) {
                return Err(format!("invalid periodic axis flags {flags:?}"));
            }
            Some(S::flags(|d| flags[d] == 1))
        }
        c => return Err(format!("unknown periodicity code {c}")),
    };
    if let Some(axes) = axes {
        let b = r.vec(2 * S::D)?;
        let (min, max) = (S::vector(|d| b[d]), S::vector(|d| b[S::D + d]));
        particles.set_periodic(Some(
            PeriodicBox::with_axes(axes, min, max).map_err(|e| e.to_string())?,
        ));
    }
    Ok(particles)
}

/// Reads the (code, value) parameter pairs into settings, each checked against the table.
fn read_settings<S: Space>(
    r: &mut Reader<'_>,
    version: u32,
) -> std::result::Result<SolverSettings, String> {
    let count = r.u64()?;
    if count > 4096 {
        return Err(format!("implausible parameter count {count}"));
    }
    let mut settings = SolverSettings::for_space::<S>();
    if version < 4 {
        // Written before the PPE position fraction existed: continue with the study's PPE
        // positions, as the run was computed (a file that names the code still overrides it).
        settings.ppe_position_fraction = 1.0;
    }
    let mut seen = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let code = r.u32()?;
        let value = r.f64()?;
        if seen.contains(&code) {
            return Err(format!("parameter code {code} appears twice"));
        }
        seen.push(code);
        let p = i32::try_from(code)
            .ok()
            .and_then(parameter)
            .ok_or_else(|| format!("unknown parameter code {code}"))?;
        p.check(value).map_err(|e| e.to_string())?;
        (p.set)(&mut settings, value);
    }
    let variable_filter = PARAMETERS
        .iter()
        .find(|p| p.name == "HYPERVISCOSITY_VARIABLE")
        .map(|p| p.code as u32);
    if variable_filter.is_some_and(|code| !seen.contains(&code)) {
        // Written when HYPERVISCOSITY was the filter of both pair-mean modes (and the fixed
        // mode had none, the default of its own coefficient): a variable-mode run continues
        // with the filter it was computed with.
        settings.hyperviscosity_variable = settings.hyperviscosity;
    }
    let carried = PARAMETERS
        .iter()
        .find(|p| p.name == "PPE_CARRIED_DIVERGENCE")
        .map(|p| p.code as u32);
    if carried.is_some_and(|code| !seen.contains(&code)) {
        // Written before the carried divergence was subtracted below theta = 1: continue as
        // the run was computed.
        settings.ppe_carried_divergence = false;
    }
    let warm_start = PARAMETERS
        .iter()
        .find(|p| p.name == "PPE_WARM_START_ORDER")
        .map(|p| p.code as u32);
    if warm_start.is_some_and(|code| !seen.contains(&code)) {
        // Written when every solve started from the last pressure: continue as the run was
        // computed.
        settings.ppe_warm_start_order = 0;
    }
    settings.validate().map_err(|e| e.to_string())?;
    Ok(settings)
}

fn read_stats(r: &mut Reader<'_>, version: u32) -> std::result::Result<SolverStats, String> {
    let steps = r.u64()?;
    let failed_steps = r.u64()?;
    let t = r.vec(6)?;
    Ok(SolverStats {
        steps,
        failed_steps,
        times: PhaseTimes {
            prediction: t[0],
            ppe_build: t[1],
            ppe_solve: t[2],
            pressure_gradient: t[3],
            shifting: t[4],
            output: t[5],
        },
        last_ppe_iterations: r.u64()? as usize,
        last_ppe_residual: r.f64()?,
        total_ppe_iterations: r.u64()?,
        max_ppe_residual: r.f64()?,
        last_ppe_nonzeros: r.u64()? as usize,
        last_fallbacks: r.u64()? as usize,
        total_fallbacks: r.u64()?,
        last_rules: [None; 6],
        last_energy: EnergyBudget::default(),
        // Version 3 and older files have no energy budget: it counts from the load.
        energy: if version >= 4 {
            let e = r.vec(4)?;
            EnergyBudget {
                prediction: e[0],
                projection: e[1],
                filter: e[2],
                shifting: e[3],
            }
        } else {
            EnergyBudget::default()
        },
    })
}

/// The file's bytes.
fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        reason: format!("cannot read: {e}"),
    })
}

/// The dimension a payload records (2 before the format recorded it), read from `r`.
fn read_dimension(r: &mut Reader<'_>, version: u32) -> std::result::Result<usize, String> {
    if version < FIRST_WITH_DIMENSION {
        return Ok(2);
    }
    match r.u8()? {
        d @ (2 | 3) => Ok(usize::from(d)),
        d => Err(format!("unknown dimension {d} (2 or 3 expected)")),
    }
}

/// The dimension (2 or 3) of the checkpoint at `path`, after the checks of its frame that
/// [`load`] makes (signature, version, length, checksum): the instance of [`load`] to call.
pub fn dimension(path: &Path) -> Result<usize> {
    let data = read_file(path)?;
    let (version, data) = payload(path, &data)?;
    let mut r = Reader { data, pos: 0 };
    read_dimension(&mut r, version).map_err(|reason| corrupt(path, reason))
}

/// Reads a checkpoint into a solver of dimension S (with the stored thread count); a file of
/// the other dimension is refused, naming both.
pub fn load<S: Space>(path: &Path) -> Result<Solver<S>> {
    let data = read_file(path)?;
    let (version, data) = payload(path, &data)?;
    let mut r = Reader { data, pos: 0 };
    let mut parse = || -> std::result::Result<Solver<S>, String> {
        let dim = read_dimension(&mut r, version)?;
        if dim != S::D {
            return Err(format!(
                "the checkpoint is {dim}-D, but a {} solver was asked for (load it as {dim}-D)",
                S::NAME
            ));
        }
        let particles = read_particles::<S>(&mut r, version)?;
        let n = particles.len();
        let mut velocity = S::Columns::default();
        for column in velocity.as_mut() {
            *column = r.vec(n)?;
        }
        let pressure = r.vec(n)?;
        let time = r.f64()?;
        let mode = match r.u8()? {
            0 => MrMode::Fixed,
            1 => MrMode::Variable,
            2 => MrMode::Hybrid,
            c => return Err(format!("unknown MR mode code {c}")),
        };
        let settings = read_settings::<S>(&mut r, version)?;
        let stats = read_stats(&mut r, version)?;
        let threads = r.u64()? as usize;
        if r.pos != r.data.len() {
            return Err("trailing bytes after the payload".into());
        }
        Solver::from_parts(
            particles, velocity, pressure, time, mode, settings, stats, threads,
        )
        .map_err(|e| e.to_string())
    };
    parse().map_err(|reason| corrupt(path, reason))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
