//! Zenoh's async runtimes in a bridge process.
//!
//! Zenoh 1.10 runs its tasks on five tokio runtimes (receive, transmit, acceptor,
//! application, network), and QUIC's endpoint and connection drivers on the one that
//! opened the link; a sample crossing a bridge then hops between threads several times,
//! and on a loaded 2-core machine every hop is a wake-up of 20-90 us. A bridge of a remote
//! arm (the `hardware` and `controller` roles, unless `--zenoh-runtimes`) hands them all
//! to one runtime with one worker, so a sample's way through the bridge, Zenoh and QUIC
//! stays on one thread (measured: `docs/distributed.md`). The bridge's own work in those
//! tasks never waits (an import publishes into iceoryx2 and returns, an export puts with
//! congestion control *drop*, which Zenoh drops at once when no batch is free, a ping is
//! asked with *drop*, stats are answered from a thread).

/// The `ZENOH_RUNTIME` value (Zenoh's RON syntax) a bridge process uses unless the
/// variable is set.
pub const ONE_WORKER: &str =
    "(rx: (handover: net), tx: (handover: net), acc: (handover: net), app: (handover: net), net: (worker_threads: 1))";

/// Set `ZENOH_RUNTIME` to [`ONE_WORKER`] unless it is set; returns the value in effect.
///
/// # Safety
/// Call before the process starts any other thread (it writes the environment), and
/// before its first Zenoh call (Zenoh reads the variable once).
pub unsafe fn use_one_worker() -> String {
    match std::env::var("ZENOH_RUNTIME") {
        Ok(v) => v,
        Err(_) => {
            // SAFETY: the caller guarantees no other thread runs yet.
            unsafe { std::env::set_var("ZENOH_RUNTIME", ONE_WORKER) };
            ONE_WORKER.to_string()
        }
    }
}
