//! What a real-time pipeline does on a shared machine, where the OS permits it: the
//! latency-critical loops (capture, sim, the render loop that takes frames off the
//! transport) run at a higher priority than everything else, the draw thread (and the
//! software rasteriser's workers it starts) at a lower one, so a frame that arrives is
//! picked up at once instead of after another process's time slice.
//!
//! On a machine with more than one core, the sim's loop also gets the last core to
//! itself and every other pipeline thread the rest: measured on this 2-core machine, the
//! render loop's spin and the rasteriser otherwise shared the sim's core now and then,
//! and its step time doubled on those frames.
//!
//! Nothing here is required: without permission the call reports `false` and the
//! pipeline runs at normal priority, wherever the OS puts it.

/// Nice value of the capture, sim and render-loop threads.
pub const LATENCY_NICE: i32 = -10;
/// Nice value of the draw thread (inherited by the threads it starts).
pub const BACKGROUND_NICE: i32 = 10;

/// Sets the calling thread's nice value (Linux: `setpriority` on the thread id).
/// `false` when not permitted; `TRYON_NO_PRIORITY=1` skips it.
pub fn set_thread_nice(nice: i32) -> bool {
    if std::env::var_os("TRYON_NO_PRIORITY").is_some() {
        return false;
    }
    // SAFETY: gettid has no preconditions; setpriority on our own thread id only changes
    // this thread's scheduling priority.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, nice) == 0
    }
}

/// Which cores a pipeline thread may run on (see [`pin`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cores {
    /// The sim's step: the last allowed core, alone.
    Sim,
    /// Everything else (capture, the render loop, the draw thread): all but that core.
    Others,
}

/// Pins the calling thread (and the threads it starts later) as `role` says. `false` on
/// a single core, where not permitted, or with `TRYON_NO_PIN=1`.
pub fn pin(role: Cores) -> bool {
    if std::env::var_os("TRYON_NO_PIN").is_some() {
        return false;
    }
    // SAFETY: cpu_set_t is plain data; sched_{get,set}affinity with pid 0 act on the
    // calling thread only and are given the set's true size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        let size = std::mem::size_of::<libc::cpu_set_t>();
        if libc::sched_getaffinity(0, size, &mut set) != 0 {
            return false;
        }
        let allowed: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect();
        let Some(&last) = allowed.last() else {
            return false;
        };
        if allowed.len() < 2 {
            return false;
        }
        let mut want: libc::cpu_set_t = std::mem::zeroed();
        match role {
            Cores::Sim => libc::CPU_SET(last, &mut want),
            Cores::Others => allowed
                .iter()
                .filter(|&&c| c != last)
                .for_each(|&c| libc::CPU_SET(c, &mut want)),
        }
        libc::sched_setaffinity(0, size, &want) == 0
    }
}

/// Raises the calling thread to [`LATENCY_NICE`] and pins it ([`pin`]: the sim to its
/// own core); says so on stderr where raising is not permitted. `true` when pinned.
pub fn latency_critical(who: &str) -> bool {
    if !set_thread_nice(LATENCY_NICE) {
        eprintln!("{who}: running at normal priority (raising it is not permitted here)");
    }
    pin(if who == "sim" {
        Cores::Sim
    } else {
        Cores::Others
    })
}

/// SCHED_FIFO priority of the sim's loop under `--realtime`: above every normal thread,
/// far below the kernel's own real-time threads (up to 99).
pub const FIFO_PRIORITY: i32 = 20;

/// Puts the calling thread in SCHED_FIFO at [`FIFO_PRIORITY`]: nothing of normal
/// priority preempts it on its core. Only for a thread pinned to a core of its own
/// ([`pin`]), and only while it works: a FIFO thread runs until it blocks, and one that
/// also spins is stopped by the kernel for 50 ms of every second (`sched_rt_runtime_us`),
/// so the sim enters it for each step and leaves it with [`normal`].
pub fn fifo() -> bool {
    // SAFETY: sched_param is plain data; pid 0 is the calling thread.
    unsafe {
        let p = libc::sched_param {
            sched_priority: FIFO_PRIORITY,
        };
        libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) == 0
    }
}

/// Back to normal scheduling (SCHED_OTHER; the thread keeps its nice value).
pub fn normal() -> bool {
    // SAFETY: as in `fifo`.
    unsafe {
        let p = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(0, libc::SCHED_OTHER, &p) == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinning_leaves_the_sim_one_core_and_the_others_the_rest() {
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        if n < 2 || std::env::var_os("TRYON_NO_PIN").is_some() {
            eprintln!("skipped: one core or TRYON_NO_PIN set");
            return;
        }
        // On threads of their own, so the test harness's threads keep their cores.
        let cores_after = |role| {
            std::thread::spawn(move || {
                assert!(pin(role), "{role:?} not pinned");
                std::thread::available_parallelism().unwrap().get()
            })
            .join()
            .unwrap()
        };
        assert_eq!(cores_after(Cores::Sim), 1);
        assert_eq!(cores_after(Cores::Others), n - 1);
    }
}
