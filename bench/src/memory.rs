//! The memory an env holds, for `bench-envs`. Built with `--features alloc-count`, the binary
//! counts live heap bytes (exact); otherwise the production allocator is left alone and the
//! figure is the growth of the resident set over many envs, divided: an estimate, page-granular
//! and counting the allocator's own overhead.

/// How many values the resident-set estimate spreads its growth over.
#[cfg(not(feature = "alloc-count"))]
const SPREAD: usize = 64;

/// A value made by `make`, and the bytes it holds.
#[cfg(feature = "alloc-count")]
pub fn held_by<T, E>(mut make: impl FnMut() -> Result<T, E>) -> Result<(T, usize), E> {
    let before = crate::alloc_count::live_bytes();
    let value = make()?;
    Ok((value, crate::alloc_count::live_bytes().saturating_sub(before)))
}

/// A value made by `make`, and the heap bytes it holds: VmRSS's growth over `SPREAD` values made
/// together, less their own size, divided (0 where /proc/self/status cannot be read). Free
/// memory is handed back to the kernel first, so that the values cannot grow into pages the
/// process already holds.
#[cfg(not(feature = "alloc-count"))]
pub fn held_by<T, E>(mut make: impl FnMut() -> Result<T, E>) -> Result<(T, usize), E> {
    let mut values = Vec::with_capacity(SPREAD);
    release_free_memory();
    let before = rss_bytes();
    for _ in 0..SPREAD {
        values.push(make()?);
    }
    let bytes = match (before, rss_bytes()) {
        (Some(b), Some(a)) => a.saturating_sub(b).saturating_sub(SPREAD * std::mem::size_of::<T>()) / SPREAD,
        _ => 0,
    };
    values.truncate(1);
    Ok((values.pop().expect("SPREAD > 0"), bytes))
}

/// glibc keeps freed pages resident for reuse; `malloc_trim(0)` returns every free page of every
/// arena. Elsewhere nothing is released, and the figure may read low.
#[cfg(all(not(feature = "alloc-count"), target_os = "linux", target_env = "gnu"))]
fn release_free_memory() {
    unsafe extern "C" {
        safe fn malloc_trim(pad: usize) -> std::ffi::c_int;
    }
    malloc_trim(0);
}

#[cfg(all(not(feature = "alloc-count"), not(all(target_os = "linux", target_env = "gnu"))))]
fn release_free_memory() {}

/// The resident set (VmRSS of /proc/self/status), in bytes.
#[cfg(not(feature = "alloc-count"))]
fn rss_bytes() -> Option<usize> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
