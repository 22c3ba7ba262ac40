//! Checkpoints: the whole state of a solver in a versioned binary file with a checksum, written
//! atomically (temporary file, then rename), so that a crash mid-write leaves the previous
//! checkpoint intact.
//!
//! Layout (little endian): magic `MRISPHCK`, format version (u32), payload length (u64), the
//! payload, then the CRC-32 (IEEE) of everything after the magic. The payload holds the
//! particles (positions, spacings, periodic box), velocity, pressure, density, time, MR mode,
//! every setting and the statistics: a run continued from a checkpoint is bitwise identical to
//! one that never stopped.

use std::path::Path;

use super::write_atomically;
use crate::error::{Error, Result};
use crate::mr::{MrMode, SmoothingRule};
use crate::operators::{OperatorSettings, TaylorWeight};
use crate::particles::{ParticleSet, PeriodicBox};
use crate::ppe::PpeSolverKind;
use crate::shifting::ShiftingSettings;
use crate::solver::{PhaseTimes, Solver, SolverSettings, SolverStats, SourceForm};

const MAGIC: &[u8; 8] = b"MRISPHCK";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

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

fn rule_code(rule: Option<SmoothingRule>) -> u8 {
    match rule {
        None => 0,
        Some(SmoothingRule::Large) => 1,
        Some(SmoothingRule::PairMean) => 2,
    }
}

fn rule_of(code: u8) -> std::result::Result<Option<SmoothingRule>, String> {
    match code {
        0 => Ok(None),
        1 => Ok(Some(SmoothingRule::Large)),
        2 => Ok(Some(SmoothingRule::PairMean)),
        c => Err(format!("unknown smoothing rule code {c}")),
    }
}

/// Writes the solver's state to `path` atomically. `threads` (the caller's thread count, kept
/// for convenience) is stored too.
pub fn save(solver: &Solver, threads: usize, path: &Path) -> Result<()> {
    let mut w = Writer::default();
    let p = solver.particles();
    let n = p.len();
    w.u64(n as u64);
    w.slice(p.x());
    w.slice(p.y());
    w.slice(p.spacing());
    match p.periodic() {
        Some(b) => {
            w.u8(1);
            w.slice(&[b.min[0], b.min[1], b.max[0], b.max[1]]);
        }
        None => w.u8(0),
    }
    let (u, v) = solver.velocity();
    w.slice(u);
    w.slice(v);
    w.slice(solver.pressure());
    w.slice(solver.density());
    w.f64(solver.time());
    w.u8(match solver.mode() {
        MrMode::Fixed => 0,
        MrMode::Variable => 1,
        MrMode::Hybrid => 2,
    });
    let s = solver.settings();
    w.slice(&[
        s.density,
        s.viscosity,
        s.gravity[0],
        s.gravity[1],
        s.ppe_tolerance,
    ]);
    w.u64(s.ppe_max_iterations as u64);
    w.u8(match s.ppe_solver {
        PpeSolverKind::BiCgStabJacobi => 0,
        PpeSolverKind::SparseLu => 1,
        PpeSolverKind::BiCgStabAmg => 2,
    });
    w.u8(match s.source_form {
        SourceForm::HighOrder => 0,
        SourceForm::KernelGradient => 1,
    });
    w.u8(rule_code(s.source_rule));
    let sh = &s.shifting;
    w.slice(&[
        sh.coefficient,
        sh.own_scale_coefficient,
        sh.max_fraction,
        sh.anti_clumping_weight,
    ]);
    w.u64(sh.anti_clumping_exponent as i64 as u64);
    w.u8(rule_code(sh.rule));
    w.u8(u8::from(sh.global_speed));
    w.slice(&[sh.separation_coefficient, sh.separation_threshold]);
    w.u8(u8::from(sh.correct_velocity));
    w.f64(s.hyperviscosity);
    let o = &s.operators;
    w.slice(&[o.smoothing_ratio, o.max_condition]);
    w.u8(match o.weight {
        TaylorWeight::Paper => 0,
        TaylorWeight::OverR => 1,
    });
    w.slice(&[s.max_cfl, s.max_fallback_fraction]);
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
    w.u64(threads as u64);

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

/// Reads a checkpoint; returns the solver and the stored thread count.
pub fn load(path: &Path) -> Result<(Solver, usize)> {
    let data = std::fs::read(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        reason: format!("cannot read: {e}"),
    })?;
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
    if version != FORMAT_VERSION {
        return Err(corrupt(
            path,
            format!("format version {version}; this build reads version {FORMAT_VERSION}"),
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
    let mut r = Reader {
        data: &body[12..],
        pos: 0,
    };
    let mut parse = || -> std::result::Result<(Solver, usize), String> {
        let n = r.u64()? as usize;
        if n == 0 || n > r.data.len() / 8 {
            return Err(format!("implausible particle count {n}"));
        }
        let (x, y, spacing) = (r.vec(n)?, r.vec(n)?, r.vec(n)?);
        let mut positions = Vec::with_capacity(2 * n);
        for i in 0..n {
            positions.extend([x[i], y[i]]);
        }
        let mut particles = ParticleSet::new();
        particles
            .add(&positions, &spacing)
            .map_err(|e| e.to_string())?;
        match r.u8()? {
            0 => {}
            1 => {
                let b = r.vec(4)?;
                particles.set_periodic(Some(
                    PeriodicBox::new([b[0], b[1]], [b[2], b[3]]).map_err(|e| e.to_string())?,
                ));
            }
            c => return Err(format!("unknown periodicity code {c}")),
        }
        let (u, v, pressure, density) = (r.vec(n)?, r.vec(n)?, r.vec(n)?, r.vec(n)?);
        let time = r.f64()?;
        let mode = match r.u8()? {
            0 => MrMode::Fixed,
            1 => MrMode::Variable,
            2 => MrMode::Hybrid,
            c => return Err(format!("unknown MR mode code {c}")),
        };
        let a = r.vec(5)?;
        let ppe_max_iterations = r.u64()? as usize;
        let ppe_solver = match r.u8()? {
            0 => PpeSolverKind::BiCgStabJacobi,
            1 => PpeSolverKind::SparseLu,
            2 => PpeSolverKind::BiCgStabAmg,
            c => return Err(format!("unknown PPE solver code {c}")),
        };
        let source_form = match r.u8()? {
            0 => SourceForm::HighOrder,
            1 => SourceForm::KernelGradient,
            c => return Err(format!("unknown source form code {c}")),
        };
        let source_rule = rule_of(r.u8()?)?;
        let sh = r.vec(4)?;
        let exponent = r.u64()? as i64 as i32;
        let shifting_rule = rule_of(r.u8()?)?;
        let global_speed = match r.u8()? {
            0 => false,
            1 => true,
            c => return Err(format!("unknown shifting speed code {c}")),
        };
        let separation = r.vec(2)?;
        let correct_velocity = match r.u8()? {
            0 => false,
            1 => true,
            c => return Err(format!("unknown velocity-correction code {c}")),
        };
        let hyperviscosity = r.f64()?;
        let o = r.vec(2)?;
        let weight = match r.u8()? {
            0 => TaylorWeight::Paper,
            1 => TaylorWeight::OverR,
            c => return Err(format!("unknown weight code {c}")),
        };
        let limits = r.vec(2)?;
        let settings = SolverSettings {
            density: a[0],
            viscosity: a[1],
            gravity: [a[2], a[3]],
            ppe_tolerance: a[4],
            ppe_max_iterations,
            ppe_solver,
            source_form,
            source_rule,
            shifting: ShiftingSettings {
                coefficient: sh[0],
                rule: shifting_rule,
                own_scale_coefficient: sh[1],
                max_fraction: sh[2],
                anti_clumping_weight: sh[3],
                anti_clumping_exponent: exponent,
                global_speed,
                separation_coefficient: separation[0],
                separation_threshold: separation[1],
                correct_velocity,
            },
            hyperviscosity,
            operators: OperatorSettings {
                smoothing_ratio: o[0],
                weight,
                max_condition: o[1],
            },
            max_cfl: limits[0],
            max_fallback_fraction: limits[1],
        };
        let steps = r.u64()?;
        let failed_steps = r.u64()?;
        let t = r.vec(6)?;
        let stats = SolverStats {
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
        };
        let threads = r.u64()? as usize;
        if r.pos != r.data.len() {
            return Err("trailing bytes after the payload".into());
        }
        let solver = Solver::from_parts(
            particles,
            [u, v, pressure, density],
            time,
            mode,
            settings,
            stats,
        )
        .map_err(|e| e.to_string())?;
        Ok((solver, threads))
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
