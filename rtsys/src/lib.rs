//! Real-time process plumbing shared by the controller, the hardware side and the monitor.
//!
//! - [`child`]: child processes with a death signal, stopped on drop (the launcher,
//!   `rtbot chaos` and the end-to-end tests start the processes with it).
//! - [`clock`]: `CLOCK_MONOTONIC` in ns and absolute-time sleeps (`clock_nanosleep`
//!   with `TIMER_ABSTIME`), with an optional spin for the last microseconds.
//! - [`setup`]: pinning (core_affinity), `SCHED_FIFO`, `mlockall`, holding
//!   `/dev/cpu_dma_latency` at 0; each reports plainly what it got.
//! - [`files`]: final files written atomically (complete or absent, never half).
//! - [`pool`]: a lock-free fixed-block pool allocator that serves small allocations
//!   after start-up without calling the system allocator, and counts every call (the
//!   counting allocator of the no-allocation tests).
//! - [`rundir`]: fresh run folders (`runs/<YYYYmmdd-HHMMSS>-<command>/`), never over an
//!   earlier run.
//! - [`signals`]: SIGINT/SIGTERM as a stop request the loops poll.
#![warn(missing_docs)]

pub mod child;
pub mod clock;
pub mod files;
pub mod pool;
pub mod rundir;
pub mod setup;
pub mod signals;
