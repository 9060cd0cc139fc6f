//! Real-time set-up of a process: pin to a core, SCHED_FIFO, mlockall, and hold
//! `/dev/cpu_dma_latency` at 0. Each step reports what it got; nothing here fails
//! the process, since a development machine may refuse any of them.

use std::fmt;

/// What the process asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RtRequest {
    /// Core to pin to.
    pub core: Option<usize>,
    /// SCHED_FIFO priority (1..=99); `None` keeps SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// Lock current and future memory (tried only where it can hold: see
    /// [`can_lock_all_future_memory`]).
    pub lock_memory: bool,
    /// Keep the CPU out of deep idle states while the process runs.
    pub hold_dma_latency: bool,
}

impl RtRequest {
    /// Pinning to `core` and, unless `no_rt`, SCHED_FIFO at `priority` with locked
    /// memory (and cpu_dma_latency held when `hold_dma_latency`).
    pub fn for_process(core: Option<usize>, no_rt: bool, priority: i32, hold_dma_latency: bool) -> Self {
        if no_rt {
            RtRequest { core, ..Default::default() }
        } else {
            RtRequest { core, fifo_priority: Some(priority), lock_memory: true, hold_dma_latency }
        }
    }
}

/// What the process got.
#[derive(Debug, Default)]
pub struct RtGranted {
    /// The core it is pinned to, if pinning worked.
    pub core: Option<usize>,
    /// `SCHED_FIFO` priority if granted.
    pub fifo_priority: Option<i32>,
    /// Whether `mlockall` succeeded.
    pub memory_locked: bool,
    /// The open `/dev/cpu_dma_latency` file (the request lasts while it is open).
    pub dma_latency: Option<std::fs::File>,
    /// What was refused, and why.
    pub refused: Vec<String>,
}

impl RtGranted {
    /// Scheduling policy code for the wire (0 = SCHED_OTHER, 1 = SCHED_FIFO).
    pub fn policy_code(&self) -> u32 {
        u32::from(self.fifo_priority.is_some())
    }
}

impl fmt::Display for RtGranted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.core {
            Some(c) => write!(f, "core {c}")?,
            None => write!(f, "no pinning")?,
        }
        match self.fifo_priority {
            Some(p) => write!(f, ", SCHED_FIFO {p}")?,
            None => write!(f, ", SCHED_OTHER")?,
        }
        write!(f, ", memory {}", if self.memory_locked { "locked" } else { "not locked" })?;
        write!(f, ", cpu_dma_latency {}", if self.dma_latency.is_some() { "held at 0" } else { "not held" })?;
        if !self.refused.is_empty() {
            write!(f, " (refused: {})", self.refused.join("; "))?;
        }
        Ok(())
    }
}

/// Apply `req` to the calling thread/process.
pub fn apply(req: &RtRequest) -> RtGranted {
    let mut g = RtGranted::default();
    if let Some(core) = req.core {
        let ids = core_affinity::get_core_ids().unwrap_or_default();
        match ids.into_iter().find(|c| c.id == core) {
            Some(id) if core_affinity::set_for_current(id) => g.core = Some(core),
            Some(_) => g.refused.push(format!("pinning to core {core} failed")),
            None => g.refused.push(format!("core {core} does not exist")),
        }
    }
    if req.lock_memory && !can_lock_all_future_memory() {
        g.refused.push(
            "mlockall: not tried, RLIMIT_MEMLOCK is finite and the process lacks CAP_IPC_LOCK (a later mapping of a peer's shared memory could fail)".into(),
        );
    } else if req.lock_memory {
        // SAFETY: plain syscall.
        let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if r == 0 {
            g.memory_locked = true;
        } else {
            g.refused.push(format!("mlockall: {}", std::io::Error::last_os_error()));
        }
    }
    if let Some(prio) = req.fifo_priority {
        let param = libc::sched_param { sched_priority: prio };
        // SAFETY: valid sched_param; 0 = the calling thread.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if r == 0 {
            g.fifo_priority = Some(prio);
        } else {
            g.refused.push(format!("SCHED_FIFO {prio}: {}", std::io::Error::last_os_error()));
        }
    }
    if req.hold_dma_latency {
        use std::io::Write;
        match std::fs::OpenOptions::new().write(true).open("/dev/cpu_dma_latency") {
            Ok(mut f) => match f.write_all(&0i32.to_ne_bytes()) {
                Ok(()) => g.dma_latency = Some(f),
                Err(e) => g.refused.push(format!("cpu_dma_latency: {e}")),
            },
            Err(e) => g.refused.push(format!("cpu_dma_latency: {e}")),
        }
    }
    g
}

/// Whether `mlockall(MCL_CURRENT | MCL_FUTURE)` can hold for everything a process maps
/// later: with `CAP_IPC_LOCK` in its effective capabilities (root normally has it, a
/// container's root may not) or with an unlimited `RLIMIT_MEMLOCK`. Under a finite limit
/// the lock may succeed at start-up and then make a later `mmap` (a peer's shared
/// memory) fail, so a process that maps memory after locking should not lock then.
pub fn can_lock_all_future_memory() -> bool {
    let mut lim = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit writes into `lim`.
    let unlimited =
        unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) == 0 && lim.rlim_cur == libc::RLIM_INFINITY };
    unlimited || std::fs::read_to_string("/proc/self/status").is_ok_and(|s| has_cap_ipc_lock(&s))
}

/// Whether a `/proc/<pid>/status` text lists `CAP_IPC_LOCK` (bit 14) in `CapEff`.
pub fn has_cap_ipc_lock(status: &str) -> bool {
    const CAP_IPC_LOCK: u32 = 14;
    status
        .lines()
        .find_map(|l| l.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .is_some_and(|caps| caps & (1 << CAP_IPC_LOCK) != 0)
}

/// Pre-fault `bytes` of stack so that the hot path never page-faults on it.
pub fn prefault_stack(bytes: usize) {
    fn touch(n: usize) {
        let mut buf = [0u8; 4096];
        std::hint::black_box(&mut buf);
        if n > 4096 {
            touch(n - 4096);
        }
    }
    touch(bytes);
}

/// The machine, for reports: CPU model, core count, kernel.
pub fn machine_description() -> (String, usize, String) {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let kernel =
        std::fs::read_to_string("/proc/sys/kernel/osrelease").map(|s| s.trim().to_string()).unwrap_or_default();
    (cpu, cores, kernel)
}

#[cfg(test)]
mod tests {
    use super::has_cap_ipc_lock;

    fn status(cap_eff: &str) -> String {
        format!(
            "Name:\tmonitor\nCapInh:\t0000000000000000\nCapPrm:\t000001ffffffffff\nCapEff:\t{cap_eff}\nCapBnd:\t000001ffffffffff\n"
        )
    }

    #[test]
    fn cap_ipc_lock_is_bit_14_of_the_effective_set() {
        assert!(has_cap_ipc_lock(&status("000001ffffffffff")));
        assert!(has_cap_ipc_lock(&status("0000000000004000")));
        assert!(!has_cap_ipc_lock(&status("0000000000003fff")));
        assert!(!has_cap_ipc_lock(&status("ffffffffffffbfff")));
        assert!(!has_cap_ipc_lock(&status("0000000000000000")));
        // Only CapEff counts (CapPrm above has the bit), and a missing or garbled line is no.
        assert!(!has_cap_ipc_lock("CapPrm:\t000001ffffffffff\n"));
        assert!(!has_cap_ipc_lock(&status("not hex")));
    }
}
