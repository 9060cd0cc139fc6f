//! A lock-free fixed-block pool allocator that also counts allocations.
//!
//! Installed as the `#[global_allocator]` of the real-time processes. Before
//! [`arm`] every request goes to the system allocator. After it, requests of at
//! most [`BLOCK_BYTES`] bytes (alignment at most 64) are served in O(1) from a
//! static, pre-faulted pool through a Treiber stack with an ABA tag: no lock, no
//! system call, no call into malloc. Larger requests, or any request when the pool is
//! empty, still go to the system allocator and are counted as such.
//!
//! Why it exists: iceoryx2 0.10 makes one small heap allocation per `loan_uninit`
//! (its per-sample bookkeeping, freed again on `send`). The pool keeps that off the
//! system allocator; the tests prove that the tick makes no system allocation and
//! that the pure tick compute makes no allocation at all.
//!
//! Counters are per thread ([`ThreadCounts`]), so a test measures only its own thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, UnsafeCell};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Size of one pool block (bytes).
pub const BLOCK_BYTES: usize = 256;
/// Number of blocks (the pool is `BLOCK_BYTES * BLOCKS` = 1 MiB).
pub const BLOCKS: usize = 4096;
const ALIGN: usize = 64;

#[repr(C, align(64))]
struct Block(UnsafeCell<[u8; BLOCK_BYTES]>);

struct Arena([Block; BLOCKS]);

// SAFETY: blocks are handed out to one owner at a time by the lock-free stack.
unsafe impl Sync for Arena {}

#[allow(clippy::declare_interior_mutable_const)]
const EMPTY_BLOCK: Block = Block(UnsafeCell::new([0; BLOCK_BYTES]));
static ARENA: Arena = Arena([EMPTY_BLOCK; BLOCKS]);
/// Free-list head: `(tag << 32) | (index + 1)`, 0 when empty.
static HEAD: AtomicU64 = AtomicU64::new(0);
static ARMED: AtomicBool = AtomicBool::new(false);

thread_local! {
    static SYSTEM_ALLOCS: Cell<u64> = const { Cell::new(0) };
    static POOL_ALLOCS: Cell<u64> = const { Cell::new(0) };
    static DEALLOCS: Cell<u64> = const { Cell::new(0) };
}

/// Allocation counts of the calling thread since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ThreadCounts {
    /// Calls that reached the system allocator (alloc, zeroed alloc, realloc).
    pub system: u64,
    /// Allocations served by the pool.
    pub pool: u64,
    /// Deallocations of either kind.
    pub deallocs: u64,
}

impl ThreadCounts {
    /// Counts now.
    pub fn now() -> Self {
        ThreadCounts {
            system: SYSTEM_ALLOCS.with(Cell::get),
            pool: POOL_ALLOCS.with(Cell::get),
            deallocs: DEALLOCS.with(Cell::get),
        }
    }

    /// Counts since `earlier`.
    pub fn since(earlier: &ThreadCounts) -> Self {
        let n = Self::now();
        ThreadCounts {
            system: n.system - earlier.system,
            pool: n.pool - earlier.pool,
            deallocs: n.deallocs - earlier.deallocs,
        }
    }
}

fn block_ptr(i: usize) -> *mut u8 {
    ARENA.0[i].0.get() as *mut u8
}

fn index_of(p: *mut u8) -> Option<usize> {
    let base = block_ptr(0) as usize;
    let a = p as usize;
    if a >= base && a < base + BLOCKS * BLOCK_BYTES { Some((a - base) / BLOCK_BYTES) } else { None }
}

/// Link every block into the free list, touch the memory, and start serving small
/// allocations from the pool. Call once at start-up, before the real-time loop.
pub fn arm() {
    static INIT: std::sync::Once = std::sync::Once::new();
    INIT.call_once(|| {
        for i in 0..BLOCKS {
            let next: u32 = if i + 1 < BLOCKS { (i + 2) as u32 } else { 0 };
            // SAFETY: before arming nobody else uses the arena; the first 4 bytes of a
            // free block hold the next index + 1.
            unsafe {
                std::ptr::write_bytes(block_ptr(i), 0, BLOCK_BYTES);
                (block_ptr(i) as *mut u32).write(next);
            }
        }
        HEAD.store(1, Ordering::Release);
        // Only now may allocations come from the pool.
        ARMED.store(true, Ordering::Release);
    });
}

/// Whether [`arm`] has run.
pub fn armed() -> bool {
    ARMED.load(Ordering::Acquire)
}

fn pop() -> Option<*mut u8> {
    let mut head = HEAD.load(Ordering::Acquire);
    loop {
        let idx = (head & 0xffff_ffff) as usize;
        if idx == 0 {
            return None;
        }
        let i = idx - 1;
        // SAFETY: a block in the list is free; its first 4 bytes hold the next link, read
        // atomically (a stale read races with the block's next owner, so it must be an
        // atomic access); the CAS below fails when the tag moved on.
        let next = unsafe { &*(block_ptr(i) as *const std::sync::atomic::AtomicU32) }.load(Ordering::Relaxed) as u64;
        let tag = (head >> 32).wrapping_add(1);
        match HEAD.compare_exchange_weak(head, (tag << 32) | next, Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return Some(block_ptr(i)),
            Err(h) => head = h,
        }
    }
}

fn push(i: usize) {
    let mut head = HEAD.load(Ordering::Acquire);
    loop {
        // SAFETY: the caller owns block i until the CAS publishes it.
        unsafe { &*(block_ptr(i) as *const std::sync::atomic::AtomicU32) }
            .store((head & 0xffff_ffff) as u32, Ordering::Relaxed);
        let tag = (head >> 32).wrapping_add(1);
        match HEAD.compare_exchange_weak(head, (tag << 32) | (i as u64 + 1), Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return,
            Err(h) => head = h,
        }
    }
}

/// The allocator; install with `#[global_allocator] static A: rtsys::pool::PoolAllocator = rtsys::pool::PoolAllocator;`.
pub struct PoolAllocator;

fn bump(c: &'static std::thread::LocalKey<Cell<u64>>) {
    // `try_with`: thread-locals may be gone while a thread exits.
    let _ = c.try_with(|v| v.set(v.get() + 1));
}

// SAFETY: pool blocks are 64-byte aligned, BLOCK_BYTES long and owned by one caller at
// a time; everything else is delegated to the system allocator.
unsafe impl GlobalAlloc for PoolAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed)
            && layout.size() <= BLOCK_BYTES
            && layout.align() <= ALIGN
            && let Some(p) = pop()
        {
            bump(&POOL_ALLOCS);
            return p;
        }
        bump(&SYSTEM_ALLOCS);
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed)
            && layout.size() <= BLOCK_BYTES
            && layout.align() <= ALIGN
            && let Some(p) = pop()
        {
            bump(&POOL_ALLOCS);
            // SAFETY: p is a pool block of at least layout.size() bytes.
            unsafe { std::ptr::write_bytes(p, 0, layout.size()) };
            return p;
        }
        bump(&SYSTEM_ALLOCS);
        // SAFETY: forwarded contract; the system allocator zeroes.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        bump(&DEALLOCS);
        match index_of(ptr) {
            Some(i) => push(i),
            // SAFETY: not a pool block, so it came from System with this layout.
            None => unsafe { System.dealloc(ptr, layout) },
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if let Some(_i) = index_of(ptr) {
            if new_size <= BLOCK_BYTES {
                return ptr;
            }
            // SAFETY: forwarded contract; copy the old contents out of the pool block.
            unsafe {
                let new_layout = Layout::from_size_align_unchecked(new_size, layout.align());
                let np = self.alloc(new_layout);
                if !np.is_null() {
                    std::ptr::copy_nonoverlapping(ptr, np, layout.size().min(new_size));
                    self.dealloc(ptr, layout);
                }
                return np;
            }
        }
        bump(&SYSTEM_ALLOCS);
        // SAFETY: forwarded contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
