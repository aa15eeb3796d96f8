//! Helpers shared by the engines, using none of them: hints to the memory system (huge pages
//! for large state arrays, cache-line prefetches; hints only, they never change a result).

/// Asks the kernel to back a large, not yet touched buffer with huge pages (Linux transparent
/// huge pages in `madvise` mode): the random accesses of the event loop then miss the TLB far
/// less for N ≳ 10⁶. Only a hint; nothing else changes.
pub fn advise_huge_pages<T>(buffer: &mut [T]) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let bytes = std::mem::size_of_val(buffer);
        if bytes < (4 << 20) {
            return;
        }
        let start = buffer.as_mut_ptr() as usize;
        let aligned = start.next_multiple_of(PAGE);
        let length = (start + bytes - aligned) / PAGE * PAGE;
        // SAFETY: madvise on whole pages inside the buffer only changes how they are backed.
        unsafe {
            libc::madvise(aligned as *mut libc::c_void, length, libc::MADV_HUGEPAGE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = buffer;
}

/// Asks for the cache line at `item` (any address: a prefetch is only a hint).
#[inline(always)]
pub fn prefetch<T>(item: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and has no visible effect, whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch(item as *const i8, std::arch::x86_64::_MM_HINT_T0);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = item;
}
