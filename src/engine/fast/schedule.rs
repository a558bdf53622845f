//! The sweep's schedule: which blocks each thread sweeps ([`ranges`]), the flags that record
//! what each sweep has done to each block ([`Progress`]), and the wait for a block's drift.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::engine::blocks::BLOCK;

/// Per block, the sweep in which its drift was claimed and the one in which its particles
/// drifted (`epoch`: sweeps so far). Kept between sweeps so that no sweep clears flags.
#[derive(Debug, Default)]
pub struct Progress {
    pub(crate) epoch: u64,
    pub(crate) claimed: Vec<AtomicU64>,
    pub(crate) drifted: Vec<AtomicU64>,
}

impl Progress {
    /// Flags for `blocks` blocks (new ones have drifted in no sweep).
    pub(crate) fn resize(&mut self, blocks: usize) {
        self.claimed.resize_with(blocks, AtomicU64::default);
        self.drifted.resize_with(blocks, AtomicU64::default);
    }
}

impl Clone for Progress {
    /// A fresh record (the flags belong to the sweeps of the world they were made for).
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// The blocks cut into `parts` ranges of consecutive blocks, each range about the same work
/// (pairs plus particles), from the bottom up. A thread takes a whole range, so a block and
/// the blocks its pairs reach are mostly drifted, read and written by one core.
pub(crate) fn ranges(block_start: &[usize], n: usize, parts: usize) -> Vec<(usize, usize)> {
    let blocks = block_start.len() - 1;
    let parts = parts.clamp(1, blocks);
    let work = |b: usize| block_start[b + 1] - block_start[b] + BLOCK.min(n - b * BLOCK);
    let total: usize = (0..blocks).map(work).sum();
    let mut out = Vec::with_capacity(parts);
    let (mut lo, mut done) = (0, 0);
    for b in 0..blocks {
        done += work(b);
        let k = out.len() + 1;
        // Close the range once it holds its share, leaving a block for each range still due.
        if k < parts && (done * parts >= k * total || blocks - (b + 1) == parts - k) {
            out.push((lo, b + 1));
            lo = b + 1;
        }
    }
    out.push((lo, blocks));
    out
}

/// Waits until block `flag` has drifted in sweep `epoch` (its claimer is drifting it now).
pub(crate) fn wait_for(flag: &AtomicU64, epoch: u64) {
    let mut spins = 0u32;
    while flag.load(Ordering::Acquire) != epoch {
        if spins < 128 {
            std::hint::spin_loop();
            spins += 1;
        } else {
            std::thread::yield_now();
        }
    }
}
