//! Status codes, the thread-local last error and the panic guard that every
//! exported function goes through.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Major version of the library.
pub const DRYSTACK_VERSION_MAJOR: u32 = 0;
/// Minor version of the library.
pub const DRYSTACK_VERSION_MINOR: u32 = 2;
/// Patch version of the library.
pub const DRYSTACK_VERSION_PATCH: u32 = 0;
/// Version of the C ABI: the N of the shared library's soname
/// `libdrystack.so.N`. It changes whenever a signature or struct layout in
/// this header changes incompatibly; a new function (such as a new
/// configuration setter) does not change it. Compare it with
/// `drystack_abi_version()`.
pub const DRYSTACK_ABI_VERSION: u32 = 2;

/// Status of every drystack call. 0 is success; errors are negative. In C the
/// type is `int32_t`, so unknown values from newer libraries stay representable.
/// Each function's comment lists every status it can return (its
/// "Statuses:" line); `DRYSTACK_ERR_INTERNAL` there means a panic inside the
/// library was caught. A handle is a serial number, never reused in the
/// process: once freed, passing it again is `DRYSTACK_ERR_HANDLE`, even after
/// the allocator has reused the object's memory.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum drystack_status {
    /// Success.
    DRYSTACK_OK = 0,
    /// A required pointer argument was NULL.
    DRYSTACK_ERR_NULL_POINTER = -1,
    /// An argument has an invalid value (NaN, negative mass, degenerate mesh, ...).
    DRYSTACK_ERR_INVALID_ARGUMENT = -2,
    /// A caller buffer is shorter than needed.
    DRYSTACK_ERR_BUFFER_TOO_SMALL = -3,
    /// An index or action is out of range.
    DRYSTACK_ERR_OUT_OF_RANGE = -4,
    /// A file could not be read or written.
    DRYSTACK_ERR_IO = -5,
    /// A file's contents could not be understood.
    DRYSTACK_ERR_PARSE = -6,
    /// The simulation blew up (NaN state or runaway speed).
    DRYSTACK_ERR_PHYSICS = -7,
    /// A placement ran past its simulated-time limit.
    DRYSTACK_ERR_TIME_LIMIT = -8,
    /// The call is not valid in the object's current state (e.g. a step after the episode ended).
    DRYSTACK_ERR_STATE = -9,
    /// A handle argument is not a live handle of its type: freed already, of
    /// another type, or not made by this library.
    DRYSTACK_ERR_HANDLE = -10,
    /// A panic inside the library was caught; the message says where.
    DRYSTACK_ERR_INTERNAL = -100,
}

impl drystack_status {
    /// Every status, for name lookups.
    pub(crate) const ALL: [drystack_status; 12] = [
        drystack_status::DRYSTACK_OK,
        drystack_status::DRYSTACK_ERR_NULL_POINTER,
        drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
        drystack_status::DRYSTACK_ERR_BUFFER_TOO_SMALL,
        drystack_status::DRYSTACK_ERR_OUT_OF_RANGE,
        drystack_status::DRYSTACK_ERR_IO,
        drystack_status::DRYSTACK_ERR_PARSE,
        drystack_status::DRYSTACK_ERR_PHYSICS,
        drystack_status::DRYSTACK_ERR_TIME_LIMIT,
        drystack_status::DRYSTACK_ERR_STATE,
        drystack_status::DRYSTACK_ERR_HANDLE,
        drystack_status::DRYSTACK_ERR_INTERNAL,
    ];

    fn name(self) -> &'static str {
        match self {
            drystack_status::DRYSTACK_OK => "DRYSTACK_OK: success\0",
            drystack_status::DRYSTACK_ERR_NULL_POINTER => {
                "DRYSTACK_ERR_NULL_POINTER: a required pointer was NULL\0"
            }
            drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT => {
                "DRYSTACK_ERR_INVALID_ARGUMENT: an argument has an invalid value\0"
            }
            drystack_status::DRYSTACK_ERR_BUFFER_TOO_SMALL => {
                "DRYSTACK_ERR_BUFFER_TOO_SMALL: a caller buffer is too short\0"
            }
            drystack_status::DRYSTACK_ERR_OUT_OF_RANGE => {
                "DRYSTACK_ERR_OUT_OF_RANGE: an index or action is out of range\0"
            }
            drystack_status::DRYSTACK_ERR_IO => {
                "DRYSTACK_ERR_IO: a file could not be read or written\0"
            }
            drystack_status::DRYSTACK_ERR_PARSE => {
                "DRYSTACK_ERR_PARSE: a file could not be understood\0"
            }
            drystack_status::DRYSTACK_ERR_PHYSICS => {
                "DRYSTACK_ERR_PHYSICS: the simulation blew up\0"
            }
            drystack_status::DRYSTACK_ERR_TIME_LIMIT => {
                "DRYSTACK_ERR_TIME_LIMIT: a placement exceeded its time limit\0"
            }
            drystack_status::DRYSTACK_ERR_STATE => {
                "DRYSTACK_ERR_STATE: the call is not valid in the current state\0"
            }
            drystack_status::DRYSTACK_ERR_HANDLE => {
                "DRYSTACK_ERR_HANDLE: a handle is freed, of another type, or foreign\0"
            }
            drystack_status::DRYSTACK_ERR_INTERNAL => {
                "DRYSTACK_ERR_INTERNAL: internal error (caught panic)\0"
            }
        }
    }
}

/// A failed call: its status and message.
#[derive(Debug)]
pub(crate) struct Failure {
    pub status: drystack_status,
    pub message: String,
}

impl Failure {
    pub(crate) fn new(status: drystack_status, message: impl Into<String>) -> Self {
        Failure {
            status,
            message: message.into(),
        }
    }

    pub(crate) fn null(what: &str) -> Self {
        Failure::new(
            drystack_status::DRYSTACK_ERR_NULL_POINTER,
            format!("{what} is NULL"),
        )
    }
}

/// The NUL-terminated UTF-8 string `ptr`, the argument called `what`.
///
/// # Safety
/// `ptr` must be NULL or a NUL-terminated string that outlives the borrow.
pub(crate) unsafe fn str_arg<'a>(ptr: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    // SAFETY: non-NULL and NUL-terminated by contract.
    unsafe { std::ffi::CStr::from_ptr(ptr) }
        .to_str()
        .map_err(|_| {
            Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                format!("{what} is not UTF-8"),
            )
        })
}

impl From<crate::bullet::PhysicsError> for Failure {
    fn from(e: crate::bullet::PhysicsError) -> Self {
        use crate::bullet::PhysicsError as P;
        let status = match e {
            P::BlowUp { .. } | P::Engine(_) => drystack_status::DRYSTACK_ERR_PHYSICS,
            P::TimeLimit { .. } => drystack_status::DRYSTACK_ERR_TIME_LIMIT,
            _ => drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
        };
        Failure::new(status, e.to_string())
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Runs an exported function's body: converts its error into a status and a
/// last-error message, and a panic into `DRYSTACK_ERR_INTERNAL`.
pub(crate) fn guard(f: impl FnOnce() -> Result<(), Failure>) -> drystack_status {
    let body = || {
        if injected_panic_due() {
            panic!("injected by DRYSTACK_INJECT_PANIC");
        }
        f()
    };
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => drystack_status::DRYSTACK_OK,
        Ok(Err(fail)) => {
            set_last_error(&fail.message);
            fail.status
        }
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            set_last_error(&format!("internal error: {what}"));
            drystack_status::DRYSTACK_ERR_INTERNAL
        }
    }
}

/// Runs a `_free` function's body: a panic (from a destructor) is caught
/// and kept as the last error, since `_free` returns nothing. Never
/// injected (see [`guard`]): a skipped free would leak.
pub(crate) fn guard_free(f: impl FnOnce()) {
    if let Err(payload) = catch_unwind(AssertUnwindSafe(f)) {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        set_last_error(&format!("internal error while freeing: {what}"));
    }
}

/// Fault injection, for testing a caller's (and this library's) handling of
/// `DRYSTACK_ERR_INTERNAL`: when the environment variable
/// `DRYSTACK_INJECT_PANIC` holds N > 0 at the first call, every N-th
/// guarded call panics inside its guard before its body runs. Only with
/// the `fault-injection` feature (the tests' build).
#[cfg(feature = "fault-injection")]
fn injected_panic_due() -> bool {
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::OnceLock;
    static EVERY: OnceLock<u64> = OnceLock::new();
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let every = *EVERY.get_or_init(|| {
        std::env::var("DRYSTACK_INJECT_PANIC")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(0)
    });
    every > 0 && (CALLS.fetch_add(1, Ordering::Relaxed) + 1).is_multiple_of(every)
}

/// Without the `fault-injection` feature nothing is injected.
#[cfg(not(feature = "fault-injection"))]
fn injected_panic_due() -> bool {
    false
}

/// The message of the most recent failed call on this thread, or "" if none
/// failed yet; a call that succeeds leaves it as it was. Never NULL.
///
/// Lifetime: the pointer is owned by the library and stays valid, its text
/// unchanged, until the next drystack call on the same thread that fails
/// (which replaces the message and frees the old text) or until that thread
/// exits. Copy the text to keep it; do not free it; another thread's calls
/// never touch it (each thread has its own message). Returns no status.
#[no_mangle]
pub extern "C" fn drystack_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// A static, NUL-terminated description of a status code ("unknown status"
/// for values this library does not define). Never NULL.
#[no_mangle]
pub extern "C" fn drystack_status_str(status: i32) -> *const c_char {
    let s = drystack_status::ALL
        .iter()
        .find(|s| **s as i32 == status)
        .map_or("unknown status\0", |s| s.name());
    s.as_ptr().cast()
}

/// The library version, "MAJOR.MINOR.PATCH", static and NUL-terminated.
#[no_mangle]
pub extern "C" fn drystack_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// The C ABI version the library was built with (`DRYSTACK_ABI_VERSION`).
#[no_mangle]
pub extern "C" fn drystack_abi_version() -> u32 {
    DRYSTACK_ABI_VERSION
}

/// Reads `n` items from a caller pointer, rejecting NULL when `n > 0`.
///
/// # Safety
/// When non-NULL, `ptr` must point at `n` readable, initialised `T`.
pub(crate) unsafe fn slice_arg<'a, T>(
    ptr: *const T,
    n: usize,
    what: &str,
) -> Result<&'a [T], Failure> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    // SAFETY: the caller guarantees `n` readable items at `ptr` (documented contract).
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// A caller's triangle mesh: `3 * n_vertices` doubles (x y z per vertex, m)
/// and `3 * n_triangles` indices, copied; counts that overflow are refused.
/// Values and indices are not checked here.
///
/// # Safety
/// When non-NULL, each pointer must hold its count.
pub(crate) unsafe fn mesh_arg(
    vertices: *const f64,
    n_vertices: usize,
    triangles: *const u32,
    n_triangles: usize,
) -> Result<crate::rock::TriMesh, Failure> {
    let (n_v3, n_t3) = match (n_vertices.checked_mul(3), n_triangles.checked_mul(3)) {
        (Some(a), Some(b)) => (a, b),
        _ => {
            return Err(Failure::new(
                drystack_status::DRYSTACK_ERR_INVALID_ARGUMENT,
                "the vertex or triangle count overflows",
            ))
        }
    };
    // SAFETY: each pointer holds its count by contract (slice_arg refuses NULL).
    let (v, t) = unsafe {
        (
            slice_arg(vertices, n_v3, "vertices")?,
            slice_arg(triangles, n_t3, "triangles")?,
        )
    };
    Ok(crate::rock::TriMesh {
        vertices: v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
        triangles: t.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    #[test]
    fn version_constants_match_cargo() {
        let v =
            format!("{DRYSTACK_VERSION_MAJOR}.{DRYSTACK_VERSION_MINOR}.{DRYSTACK_VERSION_PATCH}");
        assert_eq!(v, env!("CARGO_PKG_VERSION"));
        // SAFETY: drystack_version returns a static NUL-terminated string.
        let c = unsafe { CStr::from_ptr(drystack_version()) };
        assert_eq!(c.to_str().unwrap(), v);
    }

    #[test]
    fn panics_become_internal_errors() {
        let st = guard(|| panic!("boom"));
        assert_eq!(st, drystack_status::DRYSTACK_ERR_INTERNAL);
        // SAFETY: last_error returns a valid NUL-terminated thread-local string.
        let msg = unsafe { CStr::from_ptr(drystack_last_error()) };
        assert!(msg.to_str().unwrap().contains("boom"));
    }

    #[test]
    fn every_status_has_a_distinct_name() {
        let mut names = std::collections::HashSet::new();
        for s in drystack_status::ALL {
            assert!(names.insert(s.name()));
        }
        // SAFETY: status_str returns a static NUL-terminated string.
        let unknown = unsafe { CStr::from_ptr(drystack_status_str(12345)) };
        assert_eq!(unknown.to_str().unwrap(), "unknown status");
    }
}
