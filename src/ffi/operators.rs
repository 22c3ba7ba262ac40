//! C ABI for the differential operators on a particle set.

use std::ffi::c_int;

use super::dim::dims;
use super::particles::{particles_ref, MrisphParticles};
use super::{
    guard, input_slice, output_slice, write_out, Failure, MRISPH_MR_FIXED, MRISPH_MR_HYBRID,
    MRISPH_MR_VARIABLE, MRISPH_OPERATOR_HIGH_ORDER, MRISPH_OPERATOR_ZEROTH_ORDER,
};
use crate::mr::{MrMode, Smoothing};
use crate::operators::{evaluate, Derivative, OperatorOrder, Stencils};

/// Maps an `MRISPH_MR_*` code onto a mode.
pub(crate) fn mr_mode(code: c_int) -> Result<MrMode, Failure> {
    match code {
        MRISPH_MR_FIXED => Ok(MrMode::Fixed),
        MRISPH_MR_VARIABLE => Ok(MrMode::Variable),
        MRISPH_MR_HYBRID => Ok(MrMode::Hybrid),
        other => Err(Failure::invalid(format!(
            "unknown MR mode {other} (expected MRISPH_MR_FIXED 0, MRISPH_MR_VARIABLE 1 or \
             MRISPH_MR_HYBRID 2)"
        ))),
    }
}

/// Maps an `MRISPH_OPERATOR_*` code onto an order.
pub(crate) fn operator_order(code: c_int) -> Result<OperatorOrder, Failure> {
    match code {
        MRISPH_OPERATOR_ZEROTH_ORDER => Ok(OperatorOrder::Zeroth),
        MRISPH_OPERATOR_HIGH_ORDER => Ok(OperatorOrder::Second),
        other => Err(Failure::invalid(format!(
            "unknown operator order {other} (expected MRISPH_OPERATOR_ZEROTH_ORDER 0 or \
             MRISPH_OPERATOR_HIGH_ORDER 1)"
        ))),
    }
}

/// Shared body of the derivative entry points.
///
/// Safety: pointers as documented on the exported functions.
#[allow(clippy::too_many_arguments)]
unsafe fn derivative(
    function: &str,
    p: *const MrisphParticles,
    mr_mode_code: c_int,
    order_code: c_int,
    kind: Derivative,
    phi: *const f64,
    n: usize,
    out: *mut f64,
    out_len: usize,
) -> c_int {
    guard(function, || {
        // SAFETY: contract of the exported function.
        let handle = unsafe { particles_ref(p)? };
        let mode = mr_mode(mr_mode_code)?;
        let order = operator_order(order_code)?;
        // SAFETY: contract of the exported function.
        let phi = unsafe { input_slice(phi, n, "phi")? };
        // SAFETY: contract of the exported function.
        let out = unsafe { output_slice(out, out_len, "out")? };
        handle.pool.install(|| {
            dims!(&handle.set, set => evaluate(set, &handle.settings, mode, order, kind, phi, out))
        })?;
        Ok(())
    })
}

/// Gradient of the field `phi` (n values, one per particle in the order added) into `out`
/// (`out_len` = D n values, D the set's dimension: d/dx, d/dy (, d/dz) of particle 0, then
/// particle 1, ...).
///
/// `mr_mode` (`MRISPH_MR_*`) selects the pair smoothing length: h_large in fixed mode, the pair
/// mean in variable and hybrid modes. `operator_order` is `MRISPH_OPERATOR_ZEROTH_ORDER` or
/// `MRISPH_OPERATOR_HIGH_ORDER`. Particles whose moment matrix is singular or ill-conditioned
/// fall back to a lower order (count them with `mrisph_stencil_fallbacks`). On error `out` is
/// not written.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`, `phi` or `out`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (unknown codes, an empty set, a non-finite `phi` value, a
/// periodic box too small, a misaligned buffer), MRISPH_ERROR_BUFFER_SIZE (`n` is not the
/// particle count or `out_len` not D n).
///
/// Safety: `p` must be NULL or a live handle; `phi` NULL or n readable doubles; `out` NULL or
/// `out_len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn mrisph_gradient(
    p: *const MrisphParticles,
    mr_mode: c_int,
    operator_order: c_int,
    phi: *const f64,
    n: usize,
    out: *mut f64,
    out_len: usize,
) -> c_int {
    // SAFETY: same contract.
    unsafe {
        derivative(
            "mrisph_gradient",
            p,
            mr_mode,
            operator_order,
            Derivative::Gradient,
            phi,
            n,
            out,
            out_len,
        )
    }
}

/// Laplacian of the field `phi` (n values) into `out` (`out_len` = n values). Arguments as for
/// `mrisph_gradient`. The zeroth-order Laplacian is Morris's form.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT,
/// MRISPH_ERROR_BUFFER_SIZE (`out_len` not n), as for `mrisph_gradient`.
///
/// Safety: as for `mrisph_gradient`.
#[no_mangle]
pub unsafe extern "C" fn mrisph_laplacian(
    p: *const MrisphParticles,
    mr_mode: c_int,
    operator_order: c_int,
    phi: *const f64,
    n: usize,
    out: *mut f64,
    out_len: usize,
) -> c_int {
    // SAFETY: same contract.
    unsafe {
        derivative(
            "mrisph_laplacian",
            p,
            mr_mode,
            operator_order,
            Derivative::Laplacian,
            phi,
            n,
            out,
            out_len,
        )
    }
}

/// Hessian of the field `phi` (n values) into `out`: in 2-D `out_len` = 3n values, d2/dx2,
/// d2/dxdy, d2/dy2 per particle in 2-D; in 3-D `out_len` = 6n values,
/// d2/dx2, d2/dy2, d2/dz2, d2/dxdy, d2/dxdz, d2/dydz per particle. High order only: `MRISPH_OPERATOR_ZEROTH_ORDER` gives
/// `MRISPH_ERROR_INVALID_ARGUMENT`. Otherwise as for `mrisph_gradient`.
///
/// Errors: MRISPH_ERROR_NULL_POINTER, MRISPH_ERROR_INVALID_HANDLE, MRISPH_ERROR_INVALID_ARGUMENT,
/// MRISPH_ERROR_BUFFER_SIZE (`out_len` not 3n in 2-D, 6n in 3-D), as for `mrisph_gradient`.
///
/// Safety: as for `mrisph_gradient`.
#[no_mangle]
pub unsafe extern "C" fn mrisph_hessian(
    p: *const MrisphParticles,
    mr_mode: c_int,
    operator_order: c_int,
    phi: *const f64,
    n: usize,
    out: *mut f64,
    out_len: usize,
) -> c_int {
    // SAFETY: same contract.
    unsafe {
        derivative(
            "mrisph_hessian",
            p,
            mr_mode,
            operator_order,
            Derivative::Hessian,
            phi,
            n,
            out,
            out_len,
        )
    }
}

/// Counts the particles whose high-order derivative stencil (for `mr_mode`) falls back: to a
/// first-order fit (`*first_order`) or to zeroth-order SPH (`*zeroth_order`). Either output may
/// be NULL if not wanted.
///
/// Errors: MRISPH_ERROR_NULL_POINTER (`p`), MRISPH_ERROR_INVALID_HANDLE,
/// MRISPH_ERROR_INVALID_ARGUMENT (an unknown mode, an empty set, a periodic box too small).
///
/// Safety: `p` must be NULL or a live handle; the outputs NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mrisph_stencil_fallbacks(
    p: *const MrisphParticles,
    mr_mode: c_int,
    first_order: *mut usize,
    zeroth_order: *mut usize,
) -> c_int {
    guard("mrisph_stencil_fallbacks", || {
        // SAFETY: contract of this function.
        let handle = unsafe { particles_ref(p)? };
        let mode = self::mr_mode(mr_mode)?;
        if dims!(&handle.set, set => set.is_empty()) {
            return Err(Failure::invalid("the particle set is empty"));
        }
        let report = handle.pool.install(|| {
            dims!(&handle.set, set => {
                let smoothing = Smoothing::new(set.spacing(), handle.settings.smoothing_ratio)?;
                let mut stencils = Stencils::empty();
                stencils.build(
                    set,
                    &smoothing,
                    mode.derivative_rule(),
                    OperatorOrder::Second,
                    &handle.settings,
                )?;
                crate::Result::Ok(stencils.fallbacks())
            })
        })?;
        if !first_order.is_null() {
            // SAFETY: non-null and writable by contract.
            unsafe { write_out(first_order, report.first_order, "first_order")? };
        }
        if !zeroth_order.is_null() {
            // SAFETY: non-null and writable by contract.
            unsafe { write_out(zeroth_order, report.zeroth_order, "zeroth_order")? };
        }
        Ok(())
    })
}
