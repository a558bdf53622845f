//! A global allocator that staggers large arrays across the 4 KiB page offsets.
//!
//! The particle state lives in parallel arrays (`pos`, `vel`, `force`, …). The system allocator
//! gives every large array the same offset within its page (the memory map's 16-byte header), so
//! `pos[i]`, `vel[i]` and `force[i]` share their low 12 address bits. The pair loop and the kick
//! store to `force[i]` and load `pos[i]`, `vel[i]` moments later; the CPU matches a load against
//! earlier stores by those 12 bits first, takes the equal ones for a dependence (4K aliasing) and
//! replays the load. Measured with `dem bench` on Luding + friction, one thread: every particle
//! array moved to the start of a page (all aliased) 31–33 ns per particle-step at N = 1950 and
//! 42–43 at 10⁶; the same arrays 512 bytes apart from one another 28 and 40. So allocations of [`LARGE`] bytes and more get their own page offset, a
//! multiple of 64 bytes that advances by 576 bytes (nine lines) per allocation (64 arrays in a
//! row land on 64 different offsets), or the one asked for with [`at_offset`] — the particle
//! arrays ask for offsets 448 bytes apart, `pos` and `force` half a page apart. Smaller
//! allocations go to the system allocator unchanged.
//!
//! The `dem` binary and the benchmark install it (`#[global_allocator]`); it changes where
//! arrays are, never a result.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Allocations of this many bytes or more are staggered (an array of 512 f64).
pub const LARGE: usize = 4096;

const PAGE: usize = 4096;
/// Room before the array for the pointer the system allocator returned.
const HEADER: usize = 64;
/// How far successive allocations move, bytes (nine cache lines: 64 distinct offsets).
const STRIDE: usize = 576;

/// The staggering allocator (module doc).
pub struct Staggered;

static NEXT: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// The page offset the next staggered allocation of this thread takes, bytes (set by
    /// [`at_offset`]; otherwise the running sequence).
    static HINT: Cell<Option<usize>> = const { Cell::new(None) };
}

/// Runs `f` with its first large allocation placed `lines` cache lines into its page (mod 64
/// lines), when this allocator is installed: for arrays read side by side, so that each gets an
/// offset of its own ([`crate::particles::Particles::spread_in_pages`]).
pub fn at_offset<R>(lines: usize, f: impl FnOnce() -> R) -> R {
    HINT.with(|h| h.set(Some(lines % (PAGE / 64) * 64)));
    let r = f();
    HINT.with(|h| h.set(None));
    r
}

/// The system allocation behind a staggered one of `layout`: a page-aligned block one page and
/// the header larger (None when the layout is not staggered).
fn outer(layout: Layout) -> Option<Layout> {
    if layout.size() < LARGE || layout.align() > HEADER {
        return None;
    }
    Layout::from_size_align(layout.size().checked_add(PAGE + HEADER)?, PAGE).ok()
}

impl Staggered {
    /// Places the array in the block at `base` (from the system allocator, `outer` bytes).
    ///
    /// # Safety
    /// `base` is a live block of `outer(layout)`.
    unsafe fn place(base: *mut u8) -> *mut u8 {
        let hint = HINT.try_with(|h| h.take()).ok().flatten();
        let offset = hint.unwrap_or_else(|| (NEXT.fetch_add(1, Ordering::Relaxed) * STRIDE) % PAGE);
        // The array starts `offset` bytes into a page, at least HEADER bytes into the block
        // (for the header word before it).
        let start = if offset >= HEADER {
            offset
        } else {
            PAGE + offset
        };
        // SAFETY: start < PAGE + HEADER, so the array and its size fit in the block; the header
        // word sits in the block before the array, aligned (start is a multiple of 64).
        unsafe {
            let p = base.add(start);
            (p as *mut *mut u8).sub(1).write(base);
            p
        }
    }
}

// SAFETY: every staggered pointer comes from `place` on a block of `outer(layout)`, and Rust
// hands `dealloc` the layout the pointer was allocated with, so `outer` makes the same choice
// and recovers the block from the header; alignment ≤ 64 is honoured (blocks are page-aligned,
// offsets multiples of 64). Everything else goes to `System` as is.
unsafe impl GlobalAlloc for Staggered {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        match outer(layout) {
            None => unsafe { System.alloc(layout) },
            Some(block) => {
                let base = unsafe { System.alloc(block) };
                if base.is_null() {
                    return base;
                }
                unsafe { Self::place(base) }
            }
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        match outer(layout) {
            None => unsafe { System.alloc_zeroed(layout) },
            Some(block) => {
                let base = unsafe { System.alloc_zeroed(block) };
                if base.is_null() {
                    return base;
                }
                unsafe { Self::place(base) }
            }
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract; a layout of `new_size` with the same alignment is valid.
        let new = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        if outer(layout).is_none() && outer(new).is_none() {
            return unsafe { System.realloc(ptr, layout, new_size) };
        }
        // Into, out of or between staggered blocks: a new block, the bytes, the old one freed.
        let p = unsafe { self.alloc(new) };
        if !p.is_null() {
            unsafe {
                std::ptr::copy_nonoverlapping(ptr, p, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        match outer(layout) {
            None => unsafe { System.dealloc(ptr, layout) },
            Some(block) => unsafe {
                let base = (ptr as *mut *mut u8).sub(1).read();
                System.dealloc(base, block)
            },
        }
    }
}
