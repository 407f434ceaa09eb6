//! Keeping freed memory in the process, for training.
//!
//! A DQN update allocates and frees tens of tensors of 10 to 40 MB. glibc
//! returns blocks of that size to the kernel on `free` (they are `mmap`ed),
//! so every update maps them afresh and page-faults on first touch. Raising
//! the `mmap` threshold to its maximum and switching off trimming makes
//! `free` keep the memory for the next allocation; the cost is that the
//! process keeps its peak heap. What it saves is measured in
//! `docs/performance.md`, "Keeping freed memory".

use super::guard::{drystack_status, guard};

/// Makes the allocator keep freed memory for reuse (glibc: `mmap` threshold
/// 32 MiB, no trimming). Process-wide; call once at the start of a program
/// that trains or evaluates the Q-network. `*applied` (if not NULL) gets 1
/// when the settings were applied, 0 where the C library has no such
/// settings (not glibc); either way the status is `DRYSTACK_OK`.
///
/// Statuses: `DRYSTACK_OK`; `DRYSTACK_ERR_INTERNAL` for a caught panic.
///
/// # Safety
/// `applied` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn drystack_retain_freed_memory(applied: *mut i32) -> drystack_status {
    guard(|| {
        let done = retain_freed_memory();
        if !applied.is_null() {
            // SAFETY: non-NULL and writable by contract.
            unsafe { applied.write(i32::from(done)) };
        }
        Ok(())
    })
}

/// [`drystack_retain_freed_memory`] for Rust programs: true when applied.
pub fn retain_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // glibc's largest mmap threshold (DEFAULT_MMAP_THRESHOLD_MAX on 64-bit).
        const MAX_MMAP_THRESHOLD: libc::c_int = 32 * 1024 * 1024;
        // SAFETY: mallopt only changes allocator parameters; both values are
        // within the ranges glibc documents, and it may be called at any time
        // from any thread (it takes the arena locks itself).
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MAX_MMAP_THRESHOLD) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_allocator_settings_apply_on_glibc() {
        let mut applied = -1;
        // SAFETY: a writable int.
        let st = unsafe { super::drystack_retain_freed_memory(&mut applied) };
        assert_eq!(st, crate::capi::drystack_status::DRYSTACK_OK);
        assert_eq!(
            applied == 1,
            cfg!(all(target_os = "linux", target_env = "gnu"))
        );
    }
}
