//! The live handles. Every handle the library gives out is recorded here
//! with its type, and every call checks its handle arguments against the
//! record, so that a pointer freed already, a pointer of another handle
//! type or a pointer the library never made is `DRYSTACK_ERR_HANDLE`
//! rather than undefined behaviour; `_free` of such a pointer does
//! nothing. What cannot be detected: a freed pointer whose address the
//! allocator has since reused for a new handle of the same type.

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

static LIVE: Mutex<BTreeMap<usize, Kind>> = Mutex::new(BTreeMap::new());

fn live() -> MutexGuard<'static, BTreeMap<usize, Kind>> {
    // A panic while the lock was held cannot leave the map half-changed
    // (insert and remove are single calls), so a poisoned lock is usable.
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Boxes `value`, records it as a live handle of `kind` and returns it.
pub(crate) fn hand_out<T>(value: T, kind: Kind) -> *mut T {
    let ptr = Box::into_raw(Box::new(value));
    live().insert(ptr as usize, kind);
    ptr
}

/// Ok when `ptr` is a live handle of `kind`; `what` names the argument.
pub(crate) fn check<T>(ptr: *const T, kind: Kind, what: &str) -> Result<(), Failure> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    match live().get(&(ptr as usize)) {
        Some(k) if *k == kind => Ok(()),
        Some(k) => Err(Failure::new(
            drystack_status::DRYSTACK_ERR_HANDLE,
            format!("{what} is a {}, not a {}", k.name(), kind.name()),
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
/// A recorded pointer of `kind` must have come from [`hand_out`] with a `T`
/// (each kind is handed out with one type only).
pub(crate) unsafe fn take_back<T>(ptr: *mut T, kind: Kind) -> Option<Box<T>> {
    if ptr.is_null() {
        return None;
    }
    let mut l = live();
    if l.get(&(ptr as usize)) != Some(&kind) {
        return None;
    }
    l.remove(&(ptr as usize));
    drop(l);
    // SAFETY: recorded as live until the line above, so it came from
    // Box::into_raw in hand_out with this kind's type and was not freed.
    Some(unsafe { Box::from_raw(ptr) })
}
