//! Where the in-process fleet's lockstep chain runs (`shoal run --transport zenoh --chain-cpu`,
//! and the round-trip bench, which places its threads the same way).
//!
//! A lockstep tick is one serial chain over two threads: the tank's loop (the thread that
//! runs `shoal run`) puts the samples, Zenoh's one thread
//! ([`shoal_link::session::ONE_THREAD_ZENOH_RUNTIME`]) carries them, runs the agents'
//! callbacks and carries the commands back, and the tank's loop steps the physics. Each
//! hand-over wakes the other thread. On different CPUs that wake-up is an inter-processor
//! interrupt, and on this project's 2-core virtual machine those cost tens of µs each, several
//! times a tick. With both threads on one CPU a wake-up only queues the other thread, which
//! runs when this one waits, as the chain needs anyway: 16 vehicles went from 2 300–2 900 to
//! 3 300–4 600 ticks/s (docs/performance.md, "2026-12-18, evening"). The runtime's workers
//! (the shore, the agents' tasks) get the other CPUs.
//!
//! [`ChainCpu::Auto`] takes the CPU the process is on when the run starts, and only when
//! the process may use more than one. The chain does not move off that CPU afterwards, so
//! on a machine where another job is busy on it, `--chain-cpu none` (the kernel places
//! every thread) or a CPU number may do better.
//!
//! `libc` rather than a crate such as `core_affinity`: the workers need a set of CPUs (all but
//! the chain's), which those crates do not express. Linux only; elsewhere `auto` does nothing
//! and a CPU number is an error.

use std::fmt;
use std::str::FromStr;

/// `--chain-cpu`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChainCpu {
    /// The CPU the process is on at the start (nothing when it may use only one).
    Auto,
    /// No placement: the kernel schedules every thread.
    None,
    /// This CPU.
    Cpu(usize),
}

impl FromStr for ChainCpu {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(Self::Auto),
            "none" => Ok(Self::None),
            n => n
                .parse()
                .map(Self::Cpu)
                .map_err(|_| format!("`{n}` is not `auto`, `none` or a CPU number (0, 1, ...)")),
        }
    }
}

impl fmt::Display for ChainCpu {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Auto => f.write_str("auto"),
            Self::None => f.write_str("none"),
            Self::Cpu(n) => write!(f, "{n}"),
        }
    }
}

/// Where the chain was put.
#[derive(Debug, Clone, Copy)]
pub struct Placement {
    /// The chain's CPU.
    pub chain_cpu: usize,
    /// The CPUs for every other thread started from now on (the runtime's workers).
    others: CpuSet,
}

impl Placement {
    /// Puts the calling thread on the CPUs for everything but the chain (a runtime worker's
    /// `on_thread_start`). A failure leaves the thread where it is: placement is for speed.
    pub fn move_this_thread_off_the_chain(&self) {
        let _ = self.others.apply_to_this_thread();
    }
}

/// The runtime of an in-process fleet (`shoal run --transport zenoh`, the round-trip bench):
/// two workers for the shore and the agents' tasks, off the chain's CPU when `placement` is
/// given; the tank's loop runs on the thread that blocks on it.
pub fn fleet_runtime(placement: Option<Placement>) -> std::io::Result<tokio::runtime::Runtime> {
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.worker_threads(2).enable_all();
    if let Some(p) = placement {
        builder.on_thread_start(move || p.move_this_thread_off_the_chain());
    }
    builder.build()
}

/// Puts the calling thread, and every thread it starts afterwards (Zenoh's, when the first
/// session opens), on the chain's CPU. Call it on the thread that will run the tank's loop,
/// before the runtime is built ([`fleet_runtime`] moves its workers off that CPU). `Ok(None)`:
/// nothing was placed.
pub fn place_chain(choice: ChainCpu) -> Result<Option<Placement>, String> {
    match choice {
        ChainCpu::None => Ok(None),
        // Placement is for speed: `auto` never fails a run, it places nothing instead.
        ChainCpu::Auto => Ok(auto().ok().flatten()),
        ChainCpu::Cpu(n) => on(n),
    }
}

fn auto() -> Result<Option<Placement>, String> {
    let allowed = CpuSet::of_this_thread()?;
    match current_cpu() {
        Some(n) if allowed.count() > 1 && allowed.contains(n) => on(n),
        _ => Ok(None),
    }
}

fn on(cpu: usize) -> Result<Option<Placement>, String> {
    let allowed = CpuSet::of_this_thread()?;
    if !allowed.contains(cpu) {
        return Err(format!(
            "CPU {cpu} is not one this process may use ({allowed})"
        ));
    }
    let mut others = allowed;
    others.remove(cpu);
    if others.count() == 0 {
        // The only CPU this process may use: everything is on it already.
        return Ok(None);
    }
    CpuSet::only(cpu)
        .apply_to_this_thread()
        .map_err(|e| format!("putting the tank's thread on CPU {cpu}: {e}"))?;
    Ok(Some(Placement {
        chain_cpu: cpu,
        others,
    }))
}

#[cfg(target_os = "linux")]
fn current_cpu() -> Option<usize> {
    // SAFETY: sched_getcpu takes no argument and only returns a number (or -1).
    let n = unsafe { libc::sched_getcpu() };
    usize::try_from(n).ok()
}

#[cfg(not(target_os = "linux"))]
fn current_cpu() -> Option<usize> {
    None
}

/// A set of CPUs (Linux's `cpu_set_t`, up to 1 024 CPUs).
#[derive(Clone, Copy)]
struct CpuSet(#[cfg(target_os = "linux")] libc::cpu_set_t);

impl fmt::Debug for CpuSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CpuSet({self})")
    }
}

impl fmt::Display for CpuSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cpus: Vec<String> = (0..Self::MAX)
            .filter(|&n| self.contains(n))
            .map(|n| n.to_string())
            .collect();
        write!(f, "CPUs {}", cpus.join(", "))
    }
}

#[cfg(target_os = "linux")]
impl CpuSet {
    const MAX: usize = libc::CPU_SETSIZE as usize;

    fn empty() -> Self {
        // SAFETY: cpu_set_t is a plain bit array; all zeros is the empty set.
        Self(unsafe { std::mem::zeroed() })
    }

    fn only(cpu: usize) -> Self {
        let mut s = Self::empty();
        if cpu < Self::MAX {
            // SAFETY: cpu is below CPU_SETSIZE, inside the array.
            unsafe { libc::CPU_SET(cpu, &mut s.0) };
        }
        s
    }

    fn of_this_thread() -> Result<Self, String> {
        let mut s = Self::empty();
        // SAFETY: the pointer and size are those of a live cpu_set_t; pid 0 is this thread.
        let r =
            unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut s.0) };
        if r != 0 {
            return Err(format!(
                "reading this thread's CPUs: {}",
                std::io::Error::last_os_error()
            ));
        }
        Ok(s)
    }

    fn apply_to_this_thread(&self) -> std::io::Result<()> {
        // SAFETY: the pointer and size are those of a live cpu_set_t; pid 0 is this thread.
        let r =
            unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &self.0) };
        if r == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }

    fn contains(&self, cpu: usize) -> bool {
        // SAFETY: CPU_ISSET reads the bit; cpu is checked against CPU_SETSIZE first.
        cpu < Self::MAX && unsafe { libc::CPU_ISSET(cpu, &self.0) }
    }

    fn remove(&mut self, cpu: usize) {
        if cpu < Self::MAX {
            // SAFETY: cpu is below CPU_SETSIZE, inside the array.
            unsafe { libc::CPU_CLR(cpu, &mut self.0) };
        }
    }

    fn count(&self) -> usize {
        // SAFETY: CPU_COUNT reads the array.
        usize::try_from(unsafe { libc::CPU_COUNT(&self.0) }).unwrap_or(0)
    }
}

#[cfg(not(target_os = "linux"))]
impl CpuSet {
    const MAX: usize = 0;

    fn only(_cpu: usize) -> Self {
        Self()
    }

    fn of_this_thread() -> Result<Self, String> {
        Err("CPU placement is only implemented on Linux".into())
    }

    fn apply_to_this_thread(&self) -> std::io::Result<()> {
        Err(std::io::Error::other(
            "CPU placement is only implemented on Linux",
        ))
    }

    fn contains(&self, _cpu: usize) -> bool {
        false
    }

    fn remove(&mut self, _cpu: usize) {}

    fn count(&self) -> usize {
        0
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_forms_and_says_what_it_wants() {
        assert_eq!("auto".parse(), Ok(ChainCpu::Auto));
        assert_eq!("none".parse(), Ok(ChainCpu::None));
        assert_eq!("3".parse(), Ok(ChainCpu::Cpu(3)));
        let e = "fast".parse::<ChainCpu>().unwrap_err();
        assert!(e.contains("`fast`") && e.contains("auto"), "{e}");
    }

    #[test]
    fn a_cpu_the_process_may_not_use_is_refused_by_number() {
        let e = place_chain(ChainCpu::Cpu(CpuSet::MAX - 1)).unwrap_err();
        assert!(e.contains("CPU 1023 is not") && e.contains("(CPUs "), "{e}");
    }

    #[test]
    fn the_chain_and_the_workers_get_disjoint_cpus() {
        // On a thread of its own: placement changes the calling thread.
        std::thread::spawn(|| {
            let allowed = CpuSet::of_this_thread().unwrap();
            let Some(p) = place_chain(ChainCpu::Auto).unwrap() else {
                assert!(allowed.count() < 2, "{allowed}: nothing placed");
                return;
            };
            let here = CpuSet::of_this_thread().unwrap();
            assert_eq!((here.count(), here.contains(p.chain_cpu)), (1, true));
            // A thread started now inherits the chain's CPU; a worker moves off it.
            let worker = std::thread::spawn(move || {
                let inherited = CpuSet::of_this_thread().unwrap();
                p.move_this_thread_off_the_chain();
                (
                    inherited.contains(p.chain_cpu),
                    CpuSet::of_this_thread().unwrap(),
                )
            })
            .join()
            .unwrap();
            assert!(worker.0, "a new thread inherits the chain's CPU");
            assert!(!worker.1.contains(p.chain_cpu), "{}", worker.1);
            assert_eq!(worker.1.count(), allowed.count() - 1);
        })
        .join()
        .unwrap();
    }
}
