//! What a real-time pipeline does on a shared machine, where the OS permits it: the
//! latency-critical loops (capture, sim, the render loop that takes frames off the
//! transport) run at a higher priority than everything else, the draw thread (and the
//! software rasteriser's workers it starts) at a lower one, so a frame that arrives is
//! picked up at once instead of after another process's time slice.
//!
//! Nothing here is required: without permission the call reports `false` and the
//! pipeline runs at normal priority.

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

/// Raises the calling thread to [`LATENCY_NICE`]; says so on stderr once per process.
pub fn latency_critical(who: &str) {
    if !set_thread_nice(LATENCY_NICE) {
        eprintln!("{who}: running at normal priority (raising it is not permitted here)");
    }
}
