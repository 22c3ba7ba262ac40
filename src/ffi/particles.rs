//! C ABI for particle sets and their operator settings.

use std::ffi::c_int;

use super::handles::{self, Kind};
use super::{expect_len, guard, input_slice, output_slice, write_out, Failure};
use crate::layout::{block, tank_walls};
use crate::operators::{OperatorSettings, TaylorWeight};
use crate::parallel::{resolve_threads, thread_pool};
use crate::particles::{ParticleKind, ParticleSet, PeriodicBox};

/// An opaque particle set: positions, spacings, an optional periodic box, the operator settings
/// (smoothing ratio, least-squares weight, condition limit) and a thread pool of its own.
pub struct MrisphParticles {
    pub(crate) set: ParticleSet,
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

/// Creates an empty, non-periodic particle set with default settings (smoothing ratio 1.3,
/// the paper's least-squares weight, condition limit 1e6, 1 thread) and stores it in `*out`.
/// `*out` is set to NULL first, so it is NULL on failure. Destroy with
/// `mrisph_particles_destroy`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`out`), MRISPH_ERROR_INVALID_ARGUMENT (the thread pool
/// cannot be started).
///
/// Safety: `out` must be NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn mrisph_particles_create(out: *mut *mut MrisphParticles) -> c_int {
    guard("mrisph_particles_create", || {
        // SAFETY: by contract `out` is writable when non-null.
        unsafe { write_out(out, std::ptr::null_mut(), "out")? };
        let handle = Box::new(MrisphParticles {
            set: ParticleSet::new(),
            settings: OperatorSettings::default(),
            pool: thread_pool(1)?,
            threads: 1,
        });
        let handle = handles::publish(Kind::Particles, handle)?;
        // SAFETY: checked non-null above.
        unsafe { *out = handle };
        Ok(())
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

/// Appends `n` >= 1 particles: `positions` holds 2n values x0, y0, x1, y1, ... and `spacing` n
/// positive spacings (a particle's initial lattice spacing d; its volume is d^2 and smoothing
/// length k d). Non-finite coordinates and non-positive or non-finite spacings are rejected
/// (`MRISPH_ERROR_INVALID_ARGUMENT`, the message names the first bad particle); on any error no
/// particle is added. Particles keep the order in which they were added.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`, `positions` or `spacing`),
/// MRISPH_ERROR_INVALID_HANDLE (`p`), MRISPH_ERROR_INVALID_ARGUMENT (`n` = 0, a bad coordinate
/// or spacing, a misaligned buffer), MRISPH_ERROR_BUFFER_SIZE (`n` too large for a buffer).
///
/// Safety: `p` must be NULL or a live handle; `positions` and `spacing` must be NULL or hold 2n and n
/// readable doubles.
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
    let two_n = n
        .checked_mul(2)
        .ok_or_else(|| Failure::new(super::MRISPH_ERROR_BUFFER_SIZE, "n is too large"))?;
    // SAFETY: contract of this function.
    let positions = unsafe { input_slice(positions, two_n, "positions")? };
    // SAFETY: contract of this function.
    let spacing = unsafe { input_slice(spacing, n, "spacing")? };
    handle.set.add_kind(kind, positions, spacing)?;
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

/// Appends a rectangular block [x_min, x_max) x [y_min, y_max) of particles of one kind and
/// spacing `d`, one on the centre of each lattice cell (x_min + (i + 1/2) d, ...), row by row
/// from the bottom. Both sides must be whole multiples of `d` (to a relative 1e-9); one call
/// makes at most 1e8 particles.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (an unknown kind, non-finite or empty bounds, a side that is not a whole multiple of `d`, a
/// bad spacing, more than 1e8 particles).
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
    guard("mrisph_particles_add_block", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let kind = kind_of(kind)?;
        let (positions, spacing) = block([x_min, y_min], [x_max, y_max], d)?;
        handle.set.add_kind(kind, &positions, &spacing)?;
        Ok(())
    })
}

/// Appends the wall particles of an open-topped rectangular tank whose inside is
/// [x_min, x_max) x [y_min, y_max): `layers` layers of spacing `d` below the bottom (corners
/// included) and beside both sides up to y_max. The sides must be whole multiples of `d`. For a
/// full kernel support of the fluid next to the wall, `layers` must be at least
/// (2 h_large - d/2) / d: 3 when walls and the coarsest fluid share one spacing (k = 1.3), more
/// when the fluid is coarser than the wall; `mrisph_solver_create` checks it and names the
/// first thin place.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (`layers` = 0, non-finite or empty bounds, a side that is not a whole multiple of `d`, more
/// than 1e8 particles in one of the three blocks).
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
    guard("mrisph_particles_add_tank_walls", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let (positions, spacing) = tank_walls([x_min, y_min], [x_max, y_max], d, layers)?;
        handle
            .set
            .add_kind(ParticleKind::Wall, &positions, &spacing)?;
        Ok(())
    })
}

/// Makes the set periodic along the axes whose flag is 1 (`periodic_x`, `periodic_y`: 0 or 1,
/// at least one 1) on the box [x_min, x_max) x [y_min, y_max); an axis that is not periodic
/// ignores its bounds (any values). Both flags 0 makes the set non-periodic again. A periodic
/// axis must not be closed by walls: `mrisph_solver_create` refuses a set with a wall facing
/// along a periodic axis and names the first such wall particle.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (a flag other than 0 or 1, non-finite or empty bounds along a periodic axis).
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
    guard("mrisph_particles_set_periodic_axes", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let flag = |f: c_int, axis: &str| match f {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(Failure::invalid(format!(
                "periodic_{axis} = {f} must be 0 or 1"
            ))),
        };
        let axes = [flag(periodic_x, "x")?, flag(periodic_y, "y")?];
        let periodic = if axes == [false, false] {
            None
        } else {
            Some(PeriodicBox::with_axes(
                axes,
                [x_min, y_min],
                [x_max, y_max],
            )?)
        };
        handle.set.set_periodic(periodic);
        Ok(())
    })
}

/// Makes the set periodic on [x_min, x_max) x [y_min, y_max) (minimum-image distances; particles
/// outside the box count as their periodic images). The corners must be finite with
/// x_max > x_min and y_max > y_min. The box must be at least twice the largest interaction
/// radius 2 h_large in each direction; that is checked when operators run.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT
/// (non-finite corners or an empty box).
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
    guard("mrisph_particles_set_periodic", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_mut(p)? };
        let b = PeriodicBox::new([x_min, y_min], [x_max, y_max])?;
        handle.set.set_periodic(Some(b));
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
        unsafe { write_out(n, handle.set.len(), "n") }
    })
}

/// Copies the positions (x0, y0, x1, y1, ...) into `out`, whose length `len` must be exactly
/// twice the number of particles. In a periodic set they are wrapped into the box.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`, or `out` with `len` > 0),
/// MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT (a misaligned `out`),
/// MRISPH_ERROR_BUFFER_SIZE (`len` is not twice the particle count).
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
        let set = &handle.set;
        expect_len("out", len, 2 * set.len())?;
        // SAFETY: contract of this function.
        let out = unsafe { output_slice(out, len, "out")? };
        for (i, o) in out.chunks_exact_mut(2).enumerate() {
            o.copy_from_slice(&set.wrapped(i));
        }
        Ok(())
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
        expect_len("out", len, handle.set.len())?;
        // SAFETY: contract of this function.
        let out = unsafe { output_slice(out, len, "out")? };
        out.copy_from_slice(handle.set.spacing());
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
