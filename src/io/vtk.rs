//! VTK XML PolyData output (`.vtp`, one vertex per particle) and `.pvd` time series.
//!
//! Arrays are stored as raw little-endian appended data (header type UInt64), which VTK 9 and
//! ParaView read directly. Points have 3 components (z = 0 in 2-D). Point data: velocity (3
//! components, w = 0 in 2-D), pressure, density,
//! spacing, smoothing_length, id (the particle's index in insertion order), kind (0 fluid, 1
//! wall) and free_surface (1 on flagged particles).

use std::io::Write;
use std::path::{Path, PathBuf};

use super::write_atomically;
use crate::error::{Error, Result};
use crate::space::Space;
use crate::step::Solver;

/// One named array of the file.
enum Array<'a> {
    Float64 {
        name: &'a str,
        components: usize,
        values: Vec<f64>,
    },
    Int64 {
        name: &'a str,
        values: Vec<i64>,
    },
}

impl Array<'_> {
    fn bytes(&self) -> usize {
        8 * match self {
            Array::Float64 { values, .. } => values.len(),
            Array::Int64 { values, .. } => values.len(),
        }
    }

    fn header(&self, offset: usize) -> String {
        match self {
            Array::Float64 {
                name, components, ..
            } => format!(
                "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"appended\" offset=\"{offset}\"/>"
            ),
            Array::Int64 { name, .. } => format!(
                "<DataArray type=\"Int64\" Name=\"{name}\" NumberOfComponents=\"1\" format=\"appended\" offset=\"{offset}\"/>"
            ),
        }
    }

    fn write_data(&self, out: &mut dyn Write) -> std::io::Result<()> {
        out.write_all(&(self.bytes() as u64).to_le_bytes())?;
        match self {
            Array::Float64 { values, .. } => {
                for v in values {
                    out.write_all(&v.to_le_bytes())?;
                }
            }
            Array::Int64 { values, .. } => {
                for v in values {
                    out.write_all(&v.to_le_bytes())?;
                }
            }
        }
        Ok(())
    }
}

/// Writes the solver's particles and fields to a `.vtp` file (atomically; positions of a
/// periodic set wrapped into the box), adding the time it took to the solver's output time.
pub fn write_vtp<S: Space>(path: &Path, solver: &Solver<S>) -> Result<()> {
    let start = std::time::Instant::now();
    let result = solver.install(|| write_fields(path, solver));
    solver.record_output_time(start.elapsed().as_secs_f64());
    result
}

/// The 3 components of a point or vector of S (z = 0 in 2-D).
fn three<S: Space>(v: impl Fn(usize) -> f64) -> [f64; 3] {
    std::array::from_fn(|d| if d < S::D { v(d) } else { 0.0 })
}

fn write_fields<S: Space>(path: &Path, solver: &Solver<S>) -> Result<()> {
    let p = solver.particles();
    let n = p.len();
    let velocity = solver.velocity();
    let k = solver.settings().operators.smoothing_ratio;
    let points: Vec<f64> = (0..n)
        .flat_map(|i| {
            let r = p.wrapped(i);
            three::<S>(|d| r[d])
        })
        .collect();
    let velocity: Vec<f64> = (0..n)
        .flat_map(|i| three::<S>(|d| velocity[d][i]))
        .collect();
    let point_data = [
        Array::Float64 {
            name: "velocity",
            components: 3,
            values: velocity,
        },
        Array::Float64 {
            name: "pressure",
            components: 1,
            values: solver.pressure().to_vec(),
        },
        Array::Float64 {
            name: "density",
            components: 1,
            values: solver.density().to_vec(),
        },
        Array::Float64 {
            name: "spacing",
            components: 1,
            values: p.spacing().to_vec(),
        },
        Array::Float64 {
            name: "smoothing_length",
            components: 1,
            values: p.spacing().iter().map(|d| k * d).collect(),
        },
        Array::Int64 {
            name: "id",
            values: (0..n as i64).collect(),
        },
        Array::Int64 {
            name: "kind",
            values: p.kinds().iter().map(|k| i64::from(k.code())).collect(),
        },
        Array::Int64 {
            name: "free_surface",
            values: solver
                .free_surface()
                .iter()
                .map(|&f| i64::from(f))
                .collect(),
        },
    ];
    let geometry = [
        Array::Float64 {
            name: "Points",
            components: 3,
            values: points,
        },
        Array::Int64 {
            name: "connectivity",
            values: (0..n as i64).collect(),
        },
        Array::Int64 {
            name: "offsets",
            values: (1..=n as i64).collect(),
        },
    ];
    write_atomically(path, |out| {
        let mut offset = 0usize;
        let mut headers = Vec::new();
        for a in point_data.iter().chain(&geometry) {
            headers.push(a.header(offset));
            offset += 8 + a.bytes();
        }
        writeln!(out, "<?xml version=\"1.0\"?>")?;
        writeln!(
            out,
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        )?;
        writeln!(out, "  <PolyData>")?;
        writeln!(
            out,
            "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
        )?;
        writeln!(
            out,
            "      <PointData Scalars=\"pressure\" Vectors=\"velocity\">"
        )?;
        for h in &headers[..point_data.len()] {
            writeln!(out, "        {h}")?;
        }
        writeln!(out, "      </PointData>")?;
        writeln!(
            out,
            "      <Points>\n        {}\n      </Points>",
            headers[point_data.len()]
        )?;
        writeln!(
            out,
            "      <Verts>\n        {}\n        {}\n      </Verts>",
            headers[point_data.len() + 1],
            headers[point_data.len() + 2]
        )?;
        writeln!(out, "    </Piece>\n  </PolyData>")?;
        write!(out, "  <AppendedData encoding=\"raw\">\n   _")?;
        for a in point_data.iter().chain(&geometry) {
            a.write_data(out)?;
        }
        writeln!(out, "\n  </AppendedData>\n</VTKFile>")?;
        Ok(())
    })
}

/// A time series of `.vtp` files with a `.pvd` index that ParaView opens as one dataset.
///
/// Files are `<dir>/<name>_<index>.vtp`; the index `<dir>/<name>.pvd` is rewritten (atomically)
/// after each file, so it is valid at any moment of a run.
#[derive(Debug, Clone)]
pub struct VtkSeries {
    pvd: PathBuf,
    stem: String,
    entries: Vec<(f64, String)>,
}

impl VtkSeries {
    /// A series indexed by `pvd_path` (which must end in `.pvd`; its folder must exist).
    pub fn new(pvd_path: &Path) -> Result<Self> {
        let bad = |reason: &str| Error::Io {
            path: pvd_path.display().to_string(),
            reason: reason.into(),
        };
        if pvd_path.extension().and_then(|e| e.to_str()) != Some("pvd") {
            return Err(Error::InvalidArgument(format!(
                "{}: a series index must end in .pvd",
                pvd_path.display()
            )));
        }
        let stem = pvd_path
            .file_stem()
            .and_then(|s| s.to_str())
            .ok_or_else(|| bad("the file name is not valid UTF-8"))?
            .to_string();
        let dir = pvd_path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(d) = dir {
            if !d.is_dir() {
                return Err(bad("its folder does not exist"));
            }
        }
        Ok(Self {
            pvd: pvd_path.to_path_buf(),
            stem,
            entries: Vec::new(),
        })
    }

    /// Number of files written so far.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True before the first file.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Writes the solver's state as the next file of the series and updates the index.
    /// Returns the path of the `.vtp` file written.
    pub fn write<S: Space>(&mut self, solver: &Solver<S>) -> Result<PathBuf> {
        let file = format!("{}_{:06}.vtp", self.stem, self.entries.len());
        let path = self.pvd.with_file_name(&file);
        write_vtp(&path, solver)?;
        self.entries.push((solver.time(), file));
        let entries = &self.entries;
        write_atomically(&self.pvd, |out| {
            writeln!(out, "<?xml version=\"1.0\"?>")?;
            writeln!(
                out,
                "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
            )?;
            writeln!(out, "  <Collection>")?;
            for (t, f) in entries {
                writeln!(
                    out,
                    "    <DataSet timestep=\"{t:.10e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
                )?;
            }
            writeln!(out, "  </Collection>\n</VTKFile>")?;
            Ok(())
        })?;
        Ok(path)
    }
}
