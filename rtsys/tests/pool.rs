//! The pool allocator, installed as this test binary's global allocator.

use rtsys::pool::{self, PoolAllocator, ThreadCounts};

#[global_allocator]
static ALLOC: PoolAllocator = PoolAllocator;

#[test]
fn small_allocations_come_from_the_pool_after_arming_and_large_ones_do_not() {
    let before = ThreadCounts::now();
    let v: Vec<u8> = Vec::with_capacity(100);
    drop(v);
    let c = ThreadCounts::since(&before);
    if !pool::armed() {
        assert_eq!(c.system, 1);
    }
    pool::arm();
    let before = ThreadCounts::now();
    let mut boxes: Vec<Box<[u64; 16]>> = Vec::with_capacity(1000);
    let mid = ThreadCounts::since(&before);
    for i in 0..1000u64 {
        boxes.push(Box::new([i; 16]));
    }
    let c = ThreadCounts::since(&before);
    assert_eq!(mid.system, 1, "the 8000-byte Vec buffer is too big for a block");
    assert_eq!(c.pool, 1000);
    assert_eq!(c.system, 1);
    // Contents survive: no two boxes share a block.
    for (i, b) in boxes.iter().enumerate() {
        assert!(b.iter().all(|&x| x == i as u64));
    }
    drop(boxes);
    let c = ThreadCounts::since(&before);
    assert_eq!(c.deallocs, 1001);
}

#[test]
fn concurrent_use_never_hands_out_a_block_twice() {
    pool::arm();
    let threads: Vec<_> = (0..4)
        .map(|t| {
            std::thread::spawn(move || {
                for round in 0..2000u64 {
                    let b: Vec<Box<u64>> = (0..8).map(|k| Box::new(t * 1_000_000 + round * 8 + k)).collect();
                    for (k, x) in b.iter().enumerate() {
                        assert_eq!(**x, t * 1_000_000 + round * 8 + k as u64);
                    }
                }
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
}

#[test]
fn zeroed_allocations_are_zero_from_both_sources() {
    // Dirty some system memory, free it, then ask for zeroed memory of the same size.
    for _ in 0..100 {
        let v = vec![0xAAu8; 4096];
        drop(v);
        let z = vec![0u8; 4096];
        assert!(z.iter().all(|&b| b == 0));
    }
    pool::arm();
    for _ in 0..100 {
        let b = Box::new([0xAAu8; 200]);
        drop(b);
        let z: Box<[u8; 200]> = Box::new([0u8; 200]);
        assert!(z.iter().all(|&b| b == 0));
        let v: Vec<u64> = vec![0; 20];
        assert!(v.iter().all(|&b| b == 0));
    }
}
