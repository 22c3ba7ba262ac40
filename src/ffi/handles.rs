//! The registry of live handles.
//!
//! A handle the ABI gives out is not the address of its object: it is an opaque serial number,
//! cast to the handle's pointer type, that the registry maps to the boxed object until the
//! handle is destroyed. Serials are never reused, so a destroyed handle stays dead whatever is
//! created after it (with addresses as handles, a new object allocated where a destroyed one
//! lived would have made the stale pointer valid again). A value that is not a live handle of
//! the expected kind (never created, already destroyed, a handle of another kind, or garbage)
//! is refused with `MRISPH_ERROR_INVALID_HANDLE`; the caller never dereferences a handle.
//!
//! Thread safety: the map sits behind a mutex, so creating, destroying and looking up handles
//! from several threads at once keeps it consistent. A look-up hands out a reference into the
//! object's box after the lock is released; that reference stays valid because only `destroy`
//! frees the box, and the documented contract (a handle is used by one thread at a time; const
//! functions may share a handle only while nobody modifies or destroys it) forbids destroying a
//! handle while another call uses it. The lock therefore guards the map, not the objects.

use std::collections::BTreeMap;
use std::sync::Mutex;

use super::{Failure, MRISPH_ERROR_INVALID_ARGUMENT, MRISPH_ERROR_INVALID_HANDLE};

/// The kinds of handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Particles,
    Solver,
    VtkSeries,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Particles => "particle set handle",
            Kind::Solver => "solver handle",
            Kind::VtkSeries => "series handle",
        }
    }
}

/// The first serial: values below it (NULL, small integers used as sentinels) are never
/// handles.
const FIRST_SERIAL: usize = 0x1000;

/// Live handles: serial -> (kind, address of the boxed object from `Box::into_raw`).
struct Registry {
    next_serial: usize,
    live: BTreeMap<usize, (Kind, usize)>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    next_serial: FIRST_SERIAL,
    live: BTreeMap::new(),
});

fn registry() -> std::sync::MutexGuard<'static, Registry> {
    // Only inserts, removals and look-ups happen under the lock: a poisoned lock still holds a
    // consistent map.
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// Gives out a new handle for `value`: a serial never given out before.
pub(crate) fn publish<T>(kind: Kind, value: Box<T>) -> Result<*mut T, Failure> {
    let mut registry = registry();
    let serial = registry.next_serial;
    // Serials are never reused; on a 64-bit system they cannot run out (2^64 creations).
    let Some(next) = serial.checked_add(1) else {
        return Err(Failure::new(
            MRISPH_ERROR_INVALID_ARGUMENT,
            format!("no {} left to give out: every serial was used", kind.name()),
        ));
    };
    registry.next_serial = next;
    registry
        .live
        .insert(serial, (kind, Box::into_raw(value) as usize));
    Ok(serial as *mut T)
}

/// The address of the object behind a live handle of `kind`.
fn lookup<T>(kind: Kind, handle: *const T) -> Result<usize, Failure> {
    if handle.is_null() {
        return Err(Failure::null(kind.name()));
    }
    let value = handle as usize;
    let registry = registry();
    let why = match registry.live.get(&value) {
        Some(&(live_kind, address)) if live_kind == kind => return Ok(address),
        Some(&(live_kind, _)) => format!("it is a live {}", live_kind.name()),
        None if (FIRST_SERIAL..registry.next_serial).contains(&value) => {
            "it was destroyed".to_string()
        }
        None => "it was never created".to_string(),
    };
    Err(Failure::new(
        MRISPH_ERROR_INVALID_HANDLE,
        format!(
            "{} {handle:p} is not a live handle of that kind: {why}",
            kind.name()
        ),
    ))
}

/// Borrows a live handle.
///
/// Safety: `T` must be the type published under `kind`, and no other thread may destroy or
/// modify the handle during the borrow (the documented one-thread-at-a-time rule).
pub(crate) unsafe fn get<'a, T>(kind: Kind, handle: *const T) -> Result<&'a T, Failure> {
    let address = lookup(kind, handle)?;
    // SAFETY: registered addresses come from Box::into_raw of a `T` (one type per kind) and stay
    // valid until destroyed, which the contract excludes during the borrow.
    Ok(unsafe { &*(address as *const T) })
}

/// Borrows a live handle mutably.
///
/// Safety: As for [`get`], and no other borrow of the handle may be live.
pub(crate) unsafe fn get_mut<'a, T>(kind: Kind, handle: *mut T) -> Result<&'a mut T, Failure> {
    let address = lookup(kind, handle)?;
    // SAFETY: as for `get`; exclusivity is the caller's contract.
    Ok(unsafe { &mut *(address as *mut T) })
}

/// Destroys a handle if it is a live one of `kind`; anything else (NULL, a destroyed handle, a
/// handle of another kind, garbage) is ignored. The handle value stays dead afterwards.
///
/// Safety: `T` must be the type published under `kind`, and no other thread may be using the
/// handle.
pub(crate) unsafe fn destroy<T>(kind: Kind, handle: *mut T) {
    let address = {
        let mut registry = registry();
        match registry.live.get(&(handle as usize)) {
            Some(&(live_kind, address)) if live_kind == kind => {
                registry.live.remove(&(handle as usize));
                address
            }
            _ => return,
        }
    };
    // The object is dropped outside the lock: its drop (a thread pool's shutdown) may take time.
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // SAFETY: it was registered, so it came from Box::into_raw of a `T` and was not freed
        // yet; it is no longer in the map, so nothing else can reach it.
        drop(unsafe { Box::from_raw(address as *mut T) });
    }));
}
