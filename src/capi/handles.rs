//! The live handles. Every handle the library gives out is recorded here
//! with its type, and every call checks its handle arguments against the
//! record, so that a pointer freed already, a pointer of another handle
//! type or a pointer the library never made is `DRYSTACK_ERR_HANDLE`
//! rather than undefined behaviour; `_free` of such a pointer does
//! nothing.
//!
//! A handle is not the object's address: it is a serial number, never
//! reused in the process, written as a pointer value in a range no
//! allocation occupies (non-canonical on x86-64 and AArch64). The record
//! maps it to the object's box. So a handle freed and then passed again is
//! refused even when the allocator has put a new object at the old
//! object's address: the handle carries its own generation. C code never
//! dereferences a handle (its types are opaque), so nothing else changes.

use super::guard::{drystack_status, Failure};
use std::collections::BTreeMap;
use std::sync::{Mutex, MutexGuard};

/// A handle's type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Env,
    EnvConfig,
    PlannerConfig,
    Policy,
    Rock,
    Scene,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Env => "drystack_env",
            Kind::EnvConfig => "drystack_env_config",
            Kind::PlannerConfig => "drystack_planner_config",
            Kind::Policy => "drystack_policy",
            Kind::Rock => "drystack_rock",
            Kind::Scene => "drystack_scene",
        }
    }
}

/// The first handle value: bits 62 and 58 set, far outside any address a
/// user-space allocation has on 64-bit targets.
const HANDLE_BASE: usize = if usize::BITS == 64 {
    0x4400_0000_0000_0000_u64 as usize
} else {
    // 32-bit targets have no unused range; serials still never repeat.
    0x1000
};
/// Handle values step by this, so that they stay aligned for any object.
const HANDLE_STEP: usize = 16;

/// A live handle: its type and the address of its boxed object.
#[derive(Clone, Copy)]
struct Entry {
    kind: Kind,
    object: usize,
}

struct Live {
    /// Handles handed out so far.
    serial: usize,
    entries: BTreeMap<usize, Entry>,
}

static LIVE: Mutex<Live> = Mutex::new(Live {
    serial: 0,
    entries: BTreeMap::new(),
});

fn live() -> MutexGuard<'static, Live> {
    // A panic while the lock was held cannot leave the record half-changed
    // (each change is one insert or remove), so a poisoned lock is usable.
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Boxes `value`, records it as a live handle of `kind` and returns the
/// handle (a new serial number, not the box's address).
pub(crate) fn hand_out<T>(value: T, kind: Kind) -> *mut T {
    let object = Box::into_raw(Box::new(value)) as usize;
    let mut l = live();
    l.serial += 1;
    let handle = HANDLE_BASE.wrapping_add(l.serial.wrapping_mul(HANDLE_STEP));
    l.entries.insert(handle, Entry { kind, object });
    handle as *mut T
}

/// The object of handle `ptr` when it is a live handle of `kind`; `what`
/// names the argument in the error.
pub(crate) fn check<T>(ptr: *const T, kind: Kind, what: &str) -> Result<*mut T, Failure> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    match live().entries.get(&(ptr as usize)) {
        Some(e) if e.kind == kind => Ok(e.object as *mut T),
        Some(e) => Err(Failure::new(
            drystack_status::DRYSTACK_ERR_HANDLE,
            format!("{what} is a {}, not a {}", e.kind.name(), kind.name()),
        )),
        None => Err(Failure::new(
            drystack_status::DRYSTACK_ERR_HANDLE,
            format!(
                "{what} ({ptr:p}) is not a live {}: freed already, or not made by this library",
                kind.name()
            ),
        )),
    }
}

/// Forgets the live handle `ptr` of `kind` and gives its box back to be
/// dropped; None for NULL and for pointers that are not live handles of `kind`.
///
/// # Safety
/// A recorded handle of `kind` must have come from [`hand_out`] with a `T`
/// (each kind is handed out with one type only).
pub(crate) unsafe fn take_back<T>(ptr: *mut T, kind: Kind) -> Option<Box<T>> {
    if ptr.is_null() {
        return None;
    }
    let mut l = live();
    let e = *l.entries.get(&(ptr as usize))?;
    if e.kind != kind {
        return None;
    }
    l.entries.remove(&(ptr as usize));
    drop(l);
    // SAFETY: recorded as live until the line above, so its object came from
    // Box::into_raw in hand_out with this kind's type and was not freed.
    Some(unsafe { Box::from_raw(e.object as *mut T) })
}
