//! The staggering allocator: large arrays at distinct page offsets, contents kept, small ones
//! left to the system.

use std::alloc::{GlobalAlloc, Layout};

use dem::alloc::{at_offset, Staggered, LARGE};

fn page_offset(p: *mut u8) -> usize {
    p as usize % 4096
}

#[test]
fn large_arrays_get_distinct_page_offsets_and_keep_their_bytes() {
    let layout = Layout::from_size_align(64 * 1024, 16).unwrap();
    // SAFETY: every pointer is used within its layout and freed once with it.
    unsafe {
        let blocks: Vec<*mut u8> = (0..8).map(|_| Staggered.alloc(layout)).collect();
        assert!(blocks.iter().all(|p| !p.is_null() && *p as usize % 64 == 0));
        let mut offsets: Vec<usize> = blocks.iter().map(|&p| page_offset(p)).collect();
        offsets.sort();
        offsets.dedup();
        assert_eq!(
            offsets.len(),
            8,
            "eight arrays in a row, eight offsets: {offsets:?}"
        );
        // Contents survive growing into a larger staggered block and shrinking out of one.
        let p = blocks[0];
        for k in 0..layout.size() {
            p.add(k).write((k % 251) as u8);
        }
        let grown = Staggered.realloc(p, layout, 3 * layout.size());
        assert!((0..layout.size()).all(|k| grown.add(k).read() == (k % 251) as u8));
        let big = Layout::from_size_align(3 * layout.size(), 16).unwrap();
        let small = Staggered.realloc(grown, big, 100);
        assert!((0..100).all(|k| small.add(k).read() == (k % 251) as u8));
        Staggered.dealloc(small, Layout::from_size_align(100, 16).unwrap());
        for &q in &blocks[1..] {
            Staggered.dealloc(q, layout);
        }
    }
}

#[test]
fn an_array_asked_for_an_offset_gets_it_and_small_ones_are_left_alone() {
    let layout = Layout::from_size_align(LARGE, 8).unwrap();
    // SAFETY: as above.
    unsafe {
        for lines in [0, 7, 32, 63, 64 + 5] {
            let p = at_offset(lines, || Staggered.alloc(layout));
            assert_eq!(page_offset(p), (lines % 64) * 64);
            Staggered.dealloc(p, layout);
        }
        // Zeroed blocks are zero; alignment beyond a cache line goes to the system as asked.
        let z = Staggered.alloc_zeroed(layout);
        assert!((0..LARGE).all(|k| z.add(k).read() == 0));
        Staggered.dealloc(z, layout);
        let wide = Layout::from_size_align(LARGE, 4096).unwrap();
        let w = Staggered.alloc(wide);
        assert_eq!(page_offset(w), 0);
        Staggered.dealloc(w, wide);
        let small = Layout::from_size_align(LARGE - 1, 8).unwrap();
        let s = at_offset(9, || Staggered.alloc(small));
        assert!(!s.is_null());
        Staggered.dealloc(s, small);
    }
}
