//! C ABI for particle sets and their operator settings.

use std::ffi::c_int;

use super::dim::{check_dim, dims, wrong_dim, Dims};
use super::handles::{self, Kind};
use super::{expect_len, guard, input_slice, output_slice, write_out, Failure};
use crate::layout::{block_in, tank_walls_in};
use crate::operators::{OperatorSettings, TaylorWeight};
use crate::parallel::{resolve_threads, thread_pool};
use crate::particles::{ParticleKind, ParticleSet, PeriodicBox};
use crate::space::{Space, D2, D3};

/// A particle set of either dimension.
pub(crate) type AnySet = Dims<ParticleSet<D2>, ParticleSet<D3>>;

/// An opaque particle set: its dimension (2 or 3, chosen at creation), positions, spacings, an
/// optional periodic box, the operator settings (smoothing ratio, least-squares weight,
/// condition limit) and a thread pool of its own.
pub struct MrisphParticles {
    pub(crate) set: AnySet,
    pub(crate) settings: OperatorSettings,
    pub(crate) pool: rayon::ThreadPool,
    pub(crate) threads: usize,
}

/// Safety: `p` must be NULL or a live handle from `mrisph_particles_create`.
pub(crate) unsafe fn particles_ref<'a>(
    p: *const MrisphParticles,
) -> Result<&'a MrisphParticles, Failure> {
    // SAFETY: the registry admits only live handles; one thread at a time by contract.
    unsafe { handles::get(Kind::Particles, p) }
}

/// Safety: as for `particles_ref`, and no other reference to the handle may be live.
unsafe fn particles_mut<'a>(p: *mut MrisphParticles) -> Result<&'a mut MrisphParticles, Failure> {
    // SAFETY: the registry admits only live handles; one thread at a time by contract.
    unsafe { handles::get_mut(Kind::Particles, p) }
}

/// Creates an empty, non-periodic 2-D particle set with default settings (smoothing ratio
/// 1.3, the paper's least-squares weight, condition limit 1e6, 1 thread) and stores it in
/// `*out`: the same as `mrisph_particles_create_dim(2, out)`. `*out` is set to NULL first, so
/// it is NULL on failure. Destroy with `mrisph_particles_destroy`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`out`), MRISPH_ERROR_INVALID_ARGUMENT (the thread pool
/// cannot be started).
///
/// Safety: `out` must be NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_create(out: *mut *mut MrisphParticles) -> c_int {
    guard("mrisph_particles_create", || {
        // SAFETY: by contract `out` is writable when non-null.
        unsafe { create(2, out) }
    })
}

/// Creates an empty, non-periodic particle set of dimension `dim` (2: the plane, x and y; 3:
/// space, x, y and z) with default settings, as `mrisph_particles_create` does. The dimension
/// is fixed for the set's life and passed on to the solvers created from it; every array then
/// carries `dim` values per particle where it carries a point or a vector (positions,
/// velocities, gradients), and a Hessian `dim (dim + 1) / 2` (2-D: xx, xy, yy; 3-D: xx, yy,
/// zz, xy, xz, yz). `*out` is set to NULL first. Destroy with `mrisph_particles_destroy`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`out`), MRISPH_ERROR_INVALID_ARGUMENT (`dim` is neither 2
/// nor 3: the message names the value; or the thread pool cannot be started).
///
/// Safety: `out` must be NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_create_dim(
    dim: c_int,
    out: *mut *mut MrisphParticles,
) -> c_int {
    guard("mrisph_particles_create_dim", || {
        // SAFETY: by contract `out` is writable when non-null.
        unsafe { create(dim, out) }
    })
}

/// The body of both creation functions.
///
/// Safety: `out` must be NULL or valid for writing a pointer.
unsafe fn create(dim: c_int, out: *mut *mut MrisphParticles) -> Result<(), Failure> {
    // SAFETY: by contract `out` is writable when non-null.
    unsafe { write_out(out, std::ptr::null_mut(), "out")? };
    let set = match check_dim(dim, "dim")? {
        2 => Dims::Two(ParticleSet::<D2>::empty()),
        _ => Dims::Three(ParticleSet::<D3>::empty()),
    };
    let handle = Box::new(MrisphParticles {
        set,
        settings: OperatorSettings::default(),
        pool: thread_pool(1)?,
        threads: 1,
    });
    let handle = handles::publish(Kind::Particles, handle)?;
    // SAFETY: checked non-null above.
    unsafe { *out = handle };
    Ok(())
}

/// Stores the set's dimension (2 or 3) in `*dim`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p` or `dim`), MRISPH_ERROR_INVALID_HANDLE.
///
/// Safety: `p` must be NULL or a live handle; `dim` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_dim(p: *const MrisphParticles, dim: *mut c_int) -> c_int {
    guard("mrisph_particles_dim", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_ref(p)? };
        // SAFETY: contract of this function.
        unsafe { write_out(dim, handle.set.dim(), "dim") }
    })
}

/// Destroys a particle set. Afterwards the handle value is dead: the caller's copy of it dangles,
/// must not be used again, and is refused by every function (MRISPH_ERROR_INVALID_HANDLE) even
/// after new handles are created (handle values are never reused). NULL, a dead handle and a
/// handle of another kind are no-ops.
///
/// Safety: no other thread may be using `p` during the call.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_destroy(p: *mut MrisphParticles) {
    // SAFETY: one thread at a time by contract; the registry ignores anything not live.
    unsafe { handles::destroy(Kind::Particles, p) };
}

/// Appends `n` >= 1 particles: `positions` holds D n values (D the set's dimension: x0, y0,
/// x1, y1, ... in 2-D, x0, y0, z0, x1, ... in 3-D) and `spacing` n positive spacings (a
/// particle's initial lattice spacing d; its volume is d^D and smoothing length k d). Non-finite coordinates and non-positive or non-finite spacings are rejected
/// (`MRISPH_ERROR_INVALID_ARGUMENT`, the message names the first bad particle); on any error no
/// particle is added. Particles keep the order in which they were added.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`, `positions` or `spacing`),
/// MRISPH_ERROR_INVALID_HANDLE (`p`), MRISPH_ERROR_INVALID_ARGUMENT (`n` = 0, a bad coordinate
/// or spacing, a misaligned buffer), MRISPH_ERROR_BUFFER_SIZE (`n` too large for a buffer).
///
/// Safety: `p` must be NULL or a live handle; `positions` and `spacing` must be NULL or hold D n
/// and n readable doubles.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_add(
    p: *mut MrisphParticles,
    n: usize,
    positions: *const f64,
    spacing: *const f64,
) -> c_int {
    guard("mrisph_particles_add", || {
        // SAFETY: contract of this function.
        unsafe { add_particles(p, ParticleKind::Fluid, n, positions, spacing) }
    })
}

/// Appends `n` particles of one kind from C buffers (the body of `mrisph_particles_add` and
/// `mrisph_particles_add_kind`).
///
/// Safety: as for `mrisph_particles_add`.
unsafe fn add_particles(
    p: *mut MrisphParticles,
    kind: ParticleKind,
    n: usize,
    positions: *const f64,
    spacing: *const f64,
) -> Result<(), Failure> {
    // SAFETY: contract of this function.
    let handle = unsafe { particles_mut(p)? };
    if n == 0 {
        return Err(Failure::invalid("n must be at least 1"));
    }
    let width = handle.set.dim() as usize;
    let d_n = n
        .checked_mul(width)
        .ok_or_else(|| Failure::new(super::MRISPH_ERROR_BUFFER_SIZE, "n is too large"))?;
    // SAFETY: contract of this function.
    let positions = unsafe { input_slice(positions, d_n, "positions")? };
    // SAFETY: contract of this function.
    let spacing = unsafe { input_slice(spacing, n, "spacing")? };
    dims!(&mut handle.set, set => set.add_kind(kind, positions, spacing))?;
    Ok(())
}

/// The kind of a C kind code, or an InvalidArgument failure naming the valid codes.
fn kind_of(kind: c_int) -> Result<ParticleKind, Failure> {
    ParticleKind::from_code(kind).ok_or_else(|| {
        Failure::invalid(format!(
            "unknown particle kind {kind} (MRISPH_KIND_FLUID = 0, MRISPH_KIND_WALL = 1)"
        ))
    })
}

/// Appends `n` >= 1 particles of one kind (`MRISPH_KIND_FLUID` or `MRISPH_KIND_WALL`), with
/// positions and spacings as for `mrisph_particles_add`. Wall particles stay where they are put
/// and move only with the velocity prescribed through `MRISPH_FIELD_VELOCITY` (default 0); the
/// layers a wall needs are checked when a solver is created. On any error no particle is added.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`, `positions` or `spacing`),
/// MRISPH_ERROR_INVALID_HANDLE (`p`), MRISPH_ERROR_INVALID_ARGUMENT (an unknown kind, `n` = 0,
/// a bad coordinate or spacing, a misaligned buffer), MRISPH_ERROR_BUFFER_SIZE (`n` too large).
///
/// Safety: as for `mrisph_particles_add`.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_add_kind(
    p: *mut MrisphParticles,
    kind: c_int,
    n: usize,
    positions: *const f64,
    spacing: *const f64,
) -> c_int {
    guard("mrisph_particles_add_kind", || {
        let kind = kind_of(kind)?;
        // SAFETY: contract of this function.
        unsafe { add_particles(p, kind, n, positions, spacing) }
    })
}

/// The set as the `S`-D instance, or the refusal of `function` (which takes `S`-D arguments)
/// naming `instead`, the function for the set's dimension.
fn set_of<'a, S: Space>(
    set: &'a mut AnySet,
    function: &str,
    instead: &str,
) -> Result<&'a mut ParticleSet<S>, Failure> {
    let actual = set.dim();
    let wrong = || wrong_dim(function, S::D as c_int, actual, instead);
    // Only the arm whose type is `ParticleSet<S>` can match: the other is refused.
    let any: &mut dyn std::any::Any = match set {
        Dims::Two(s) => s,
        Dims::Three(s) => s,
    };
    any.downcast_mut::<ParticleSet<S>>().ok_or_else(wrong)
}

/// The body of the block functions: a block [min, max) of kind `kind` and spacing `d`.
fn add_block<S: Space>(
    set: &mut ParticleSet<S>,
    kind: c_int,
    min: S::Vector,
    max: S::Vector,
    d: f64,
) -> Result<(), Failure> {
    let kind = kind_of(kind)?;
    let (positions, spacing) = block_in::<S>(min, max, d)?;
    set.add_kind(kind, &positions, &spacing)?;
    Ok(())
}

/// Appends a rectangular block [x_min, x_max) x [y_min, y_max) of particles of one kind and
/// spacing `d` to a 2-D set, one on the centre of each lattice cell (x_min + (i + 1/2) d,
/// ...), row by row from the bottom. Both sides must be whole multiples of `d` (to a relative
/// 1e-9); one call makes at most 1e8 particles. A 3-D set takes `mrisph_particles_add_block_3d`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (an unknown kind, non-finite or empty bounds, a side that is not a whole multiple of `d`, a
/// bad spacing, more than 1e8 particles), MRISPH_ERROR_UNSUPPORTED (a 3-D set).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_add_block(
    p: *mut MrisphParticles,
    kind: c_int,
    x_min: f64,
    y_min: f64,
    x_max: f64,
    y_max: f64,
    d: f64,
) -> c_int {
    const NAME: &str = "mrisph_particles_add_block";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D2>(&mut handle.set, NAME, "mrisph_particles_add_block_3d")?;
        add_block(set, kind, [x_min, y_min], [x_max, y_max], d)
    })
}

/// Appends a box [x_min, x_max) x [y_min, y_max) x [z_min, z_max) of particles of one kind and
/// spacing `d` to a 3-D set, one on the centre of each lattice cell, x fastest, then y, then z
/// (layer by layer from the bottom). Every side must be a whole multiple of `d` (to a relative
/// 1e-9); one call makes at most 1e8 particles.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (an unknown kind, non-finite or empty bounds, a side that is not a whole multiple of `d`, a
/// bad spacing, more than 1e8 particles), MRISPH_ERROR_UNSUPPORTED (a 2-D set: use
/// `mrisph_particles_add_block`).
///
/// Safety: `p` must be NULL or a live handle.
#[allow(clippy::too_many_arguments)]
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_add_block_3d(
    p: *mut MrisphParticles,
    kind: c_int,
    x_min: f64,
    y_min: f64,
    z_min: f64,
    x_max: f64,
    y_max: f64,
    z_max: f64,
    d: f64,
) -> c_int {
    const NAME: &str = "mrisph_particles_add_block_3d";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D3>(&mut handle.set, NAME, "mrisph_particles_add_block")?;
        add_block(set, kind, [x_min, y_min, z_min], [x_max, y_max, z_max], d)
    })
}

/// The body of the tank-wall functions.
fn add_tank_walls<S: Space>(
    set: &mut ParticleSet<S>,
    min: S::Vector,
    max: S::Vector,
    d: f64,
    layers: usize,
) -> Result<(), Failure> {
    let (positions, spacing) = tank_walls_in::<S>(min, max, d, layers)?;
    set.add_kind(ParticleKind::Wall, &positions, &spacing)?;
    Ok(())
}

/// Appends the wall particles of an open-topped rectangular tank whose inside is
/// [x_min, x_max) x [y_min, y_max) to a 2-D set: `layers` layers of spacing `d` below the
/// bottom (corners included) and beside both sides up to y_max. The sides must be whole
/// multiples of `d`. For a full kernel support of the fluid next to the wall, `layers` must be
/// at least (2 h_large - d/2) / d: 3 when walls and the coarsest fluid share one spacing
/// (k = 1.3), more when the fluid is coarser than the wall; `mrisph_solver_create` checks it
/// and names the first thin place. A 3-D set takes `mrisph_particles_add_tank_walls_3d`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (`layers` = 0, non-finite or empty bounds, a side that is not a whole multiple of `d`, more
/// than 1e8 particles in one of the three blocks), MRISPH_ERROR_UNSUPPORTED (a 3-D set).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_add_tank_walls(
    p: *mut MrisphParticles,
    x_min: f64,
    y_min: f64,
    x_max: f64,
    y_max: f64,
    d: f64,
    layers: usize,
) -> c_int {
    const NAME: &str = "mrisph_particles_add_tank_walls";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D2>(&mut handle.set, NAME, "mrisph_particles_add_tank_walls_3d")?;
        add_tank_walls(set, [x_min, y_min], [x_max, y_max], d, layers)
    })
}

/// Appends the wall particles of an open-topped box-shaped tank whose inside is
/// [x_min, x_max) x [y_min, y_max) x [z_min, z_max) to a 3-D set (z is up): `layers` layers of
/// spacing `d` below the bottom (edges and corners included) and on the four sides up to z_max;
/// the top stays open. The sides must be whole multiples of `d`; the layers needed are as in
/// 2-D (`mrisph_particles_add_tank_walls`).
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (`layers` = 0, non-finite or empty bounds, a side that is not a whole multiple of `d`, more
/// than 1e8 particles in one of the five blocks), MRISPH_ERROR_UNSUPPORTED (a 2-D set: use
/// `mrisph_particles_add_tank_walls`).
///
/// Safety: `p` must be NULL or a live handle.
#[allow(clippy::too_many_arguments)]
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_add_tank_walls_3d(
    p: *mut MrisphParticles,
    x_min: f64,
    y_min: f64,
    z_min: f64,
    x_max: f64,
    y_max: f64,
    z_max: f64,
    d: f64,
    layers: usize,
) -> c_int {
    const NAME: &str = "mrisph_particles_add_tank_walls_3d";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D3>(&mut handle.set, NAME, "mrisph_particles_add_tank_walls")?;
        add_tank_walls(set, [x_min, y_min, z_min], [x_max, y_max, z_max], d, layers)
    })
}

/// The body of the periodic-axes functions: `flags` (0 or 1 each, named by axis) on [min, max).
fn set_periodic_axes<S: Space>(
    set: &mut ParticleSet<S>,
    flags: &[c_int],
    min: S::Vector,
    max: S::Vector,
) -> Result<(), Failure> {
    const AXES: [&str; 3] = ["x", "y", "z"];
    let mut axes = S::Flags::default();
    for (d, &f) in flags.iter().enumerate() {
        axes[d] = match f {
            0 => false,
            1 => true,
            _ => {
                return Err(Failure::invalid(format!(
                    "periodic_{} = {f} must be 0 or 1",
                    AXES[d]
                )))
            }
        };
    }
    let periodic = if axes.as_ref().iter().all(|&a| !a) {
        None
    } else {
        Some(PeriodicBox::<S>::with_axes(axes, min, max)?)
    };
    set.set_periodic(periodic);
    Ok(())
}

/// Makes a 2-D set periodic along the axes whose flag is 1 (`periodic_x`, `periodic_y`: 0 or
/// 1, at least one 1) on the box [x_min, x_max) x [y_min, y_max); an axis that is not periodic
/// ignores its bounds (any values). Both flags 0 makes the set non-periodic again. A periodic
/// axis must not be closed by walls: `mrisph_solver_create` refuses a set with a wall facing
/// along a periodic axis and names the first such wall particle. A 3-D set takes
/// `mrisph_particles_set_periodic_axes_3d`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (a flag other than 0 or 1, non-finite or empty bounds along a periodic axis),
/// MRISPH_ERROR_UNSUPPORTED (a 3-D set).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_periodic_axes(
    p: *mut MrisphParticles,
    periodic_x: c_int,
    periodic_y: c_int,
    x_min: f64,
    y_min: f64,
    x_max: f64,
    y_max: f64,
) -> c_int {
    const NAME: &str = "mrisph_particles_set_periodic_axes";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D2>(
            &mut handle.set,
            NAME,
            "mrisph_particles_set_periodic_axes_3d",
        )?;
        set_periodic_axes(
            set,
            &[periodic_x, periodic_y],
            [x_min, y_min],
            [x_max, y_max],
        )
    })
}

/// Makes a 3-D set periodic along the axes whose flag is 1 (`periodic_x`, `periodic_y`,
/// `periodic_z`: 0 or 1) on the box [x_min, x_max) x [y_min, y_max) x [z_min, z_max), as
/// `mrisph_particles_set_periodic_axes` does in 2-D; all three flags 0 makes the set
/// non-periodic again.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (a flag other than 0 or 1, non-finite or empty bounds along a periodic axis),
/// MRISPH_ERROR_UNSUPPORTED (a 2-D set: use `mrisph_particles_set_periodic_axes`).
///
/// Safety: `p` must be NULL or a live handle.
#[allow(clippy::too_many_arguments)]
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_periodic_axes_3d(
    p: *mut MrisphParticles,
    periodic_x: c_int,
    periodic_y: c_int,
    periodic_z: c_int,
    x_min: f64,
    y_min: f64,
    z_min: f64,
    x_max: f64,
    y_max: f64,
    z_max: f64,
) -> c_int {
    const NAME: &str = "mrisph_particles_set_periodic_axes_3d";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D3>(&mut handle.set, NAME, "mrisph_particles_set_periodic_axes")?;
        set_periodic_axes(
            set,
            &[periodic_x, periodic_y, periodic_z],
            [x_min, y_min, z_min],
            [x_max, y_max, z_max],
        )
    })
}

/// Makes a 2-D set periodic on [x_min, x_max) x [y_min, y_max) (minimum-image distances;
/// particles outside the box count as their periodic images). The corners must be finite with
/// x_max > x_min and y_max > y_min. The box must be at least twice the largest interaction
/// radius 2 h_large in each direction; that is checked when operators run. A 3-D set takes
/// `mrisph_particles_set_periodic_3d`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (non-finite corners or an empty box), MRISPH_ERROR_UNSUPPORTED (a 3-D set).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_periodic(
    p: *mut MrisphParticles,
    x_min: f64,
    y_min: f64,
    x_max: f64,
    y_max: f64,
) -> c_int {
    const NAME: &str = "mrisph_particles_set_periodic";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D2>(&mut handle.set, NAME, "mrisph_particles_set_periodic_3d")?;
        set.set_periodic(Some(PeriodicBox::new([x_min, y_min], [x_max, y_max])?));
        Ok(())
    })
}

/// Makes a 3-D set periodic along all three axes on [x_min, x_max) x [y_min, y_max) x
/// [z_min, z_max), as `mrisph_particles_set_periodic` does in 2-D.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (non-finite corners or an empty box), MRISPH_ERROR_UNSUPPORTED (a 2-D set: use
/// `mrisph_particles_set_periodic`).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_periodic_3d(
    p: *mut MrisphParticles,
    x_min: f64,
    y_min: f64,
    z_min: f64,
    x_max: f64,
    y_max: f64,
    z_max: f64,
) -> c_int {
    const NAME: &str = "mrisph_particles_set_periodic_3d";
    guard(NAME, || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let set = set_of::<D3>(&mut handle.set, NAME, "mrisph_particles_set_periodic")?;
        set.set_periodic(Some(PeriodicBox::new(
            [x_min, y_min, z_min],
            [x_max, y_max, z_max],
        )?));
        Ok(())
    })
}

/// Stores the number of particles in `*n`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p` or `n`), MRISPH_ERROR_INVALID_HANDLE.
///
/// Safety: `p` must be NULL or a live handle; `n` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_len(p: *const MrisphParticles, n: *mut usize) -> c_int {
    guard("mrisph_particles_len", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_ref(p)? };
        // SAFETY: contract of this function.
        unsafe { write_out(n, dims!(&handle.set, set => set.len()), "n") }
    })
}

/// Copies the positions (D values per particle: x0, y0, x1, y1, ... in 2-D, x0, y0, z0, x1,
/// ... in 3-D) into `out`, whose length `len` must be exactly D times the number of
/// particles. In a periodic set they are wrapped into the box.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`, or `out` with `len` > 0),
/// MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT (a misaligned `out`),
/// MRISPH_ERROR_BUFFER_SIZE (`len` is not D times the particle count).
///
/// Safety: `p` must be NULL or a live handle; `out` NULL or `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_get_positions(
    p: *const MrisphParticles,
    out: *mut f64,
    len: usize,
) -> c_int {
    guard("mrisph_particles_get_positions", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_ref(p)? };
        dims!(&handle.set, set => {
            let width = set_width(set);
            expect_len("out", len, width * set.len())?;
            // SAFETY: contract of this function.
            let out = unsafe { output_slice(out, len, "out")? };
            for (i, o) in out.chunks_exact_mut(width).enumerate() {
                o.copy_from_slice(set.wrapped(i).as_ref());
            }
            Ok(())
        })
    })
}

/// Copies the spacings into `out`, whose length `len` must equal the number of particles.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`, or `out` with `len` > 0),
/// MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT (a misaligned `out`),
/// MRISPH_ERROR_BUFFER_SIZE (`len` is not the particle count).
///
/// Safety: `p` must be NULL or a live handle; `out` NULL or `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_get_spacing(
    p: *const MrisphParticles,
    out: *mut f64,
    len: usize,
) -> c_int {
    guard("mrisph_particles_get_spacing", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_ref(p)? };
        let spacing = dims!(&handle.set, set => set.spacing());
        expect_len("out", len, spacing.len())?;
        // SAFETY: contract of this function.
        let out = unsafe { output_slice(out, len, "out")? };
        out.copy_from_slice(spacing);
        Ok(())
    })
}

/// Sets the smoothing ratio k = h / d (default 1.3, accepted range [1.0, 2.0]).
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (`k` outside the range).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_smoothing_ratio(
    p: *mut MrisphParticles,
    k: f64,
) -> c_int {
    guard("mrisph_particles_set_smoothing_ratio", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let settings = OperatorSettings {
            smoothing_ratio: k,
            ..handle.settings
        };
        settings.validate()?;
        handle.settings = settings;
        Ok(())
    })
}

/// Chooses the least-squares weight of the high-order operators: `MRISPH_WEIGHT_PAPER`
/// (default) or `MRISPH_WEIGHT_OVER_R`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (an unknown weight).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_taylor_weight(
    p: *mut MrisphParticles,
    weight: c_int,
) -> c_int {
    guard("mrisph_particles_set_taylor_weight", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        handle.settings.weight = TaylorWeight::from_code(weight).ok_or_else(|| {
            Failure::invalid(format!(
                "unknown weight {weight} (expected MRISPH_WEIGHT_PAPER 0 or MRISPH_WEIGHT_OVER_R 1)"
            ))
        })?;
        Ok(())
    })
}

/// Sets the largest accepted condition number (1-norm) of a particle's scaled moment matrix
/// before its high-order stencil falls back to a lower order (default 1e6; must be >= 1).
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (a value below 1 or not finite).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_max_condition(
    p: *mut MrisphParticles,
    max_condition: f64,
) -> c_int {
    guard("mrisph_particles_set_max_condition", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let settings = OperatorSettings {
            max_condition,
            ..handle.settings
        };
        settings.validate()?;
        handle.settings = settings;
        Ok(())
    })
}

/// Sets the number of worker threads this handle's operators use (default 1; 0 means every core
/// the process may use; solvers created from the set start with the same count). Results are
/// bitwise identical whatever the count.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (more than 256 threads, or the threads cannot be started).
///
/// Safety: `p` must be NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_set_threads(
    p: *mut MrisphParticles,
    threads: usize,
) -> c_int {
    guard("mrisph_particles_set_threads", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let n = resolve_threads(threads)?;
        if n != handle.threads {
            handle.pool = thread_pool(n)?;
            handle.threads = n;
        }
        Ok(())
    })
}

/// Values per particle of a point in the set's dimension (D).
pub(crate) fn set_width<S: Space>(_: &ParticleSet<S>) -> usize {
    S::D
}
