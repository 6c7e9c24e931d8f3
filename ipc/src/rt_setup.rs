//! Real-time setup of a process: memory locking, core pinning, SCHED_FIFO. Setup only. rt-loop and
//! the FRI bridge share it.
//!
//! Each step reports what it did. A step the host refuses is an error, unless the process was
//! started with `--allow-non-rt`, when it is a loud warning and the process runs without it.

/// What the real-time setup asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtRequest {
    /// Name of the process, for its log lines.
    pub process: &'static str,
    /// `mlockall` current and future pages, and pre-fault the stack.
    pub lock_memory: bool,
    /// Pin to this CPU core.
    pub cpu_core: Option<usize>,
    /// SCHED_FIFO at this priority.
    pub fifo_priority: Option<i32>,
    /// Run on even if the host refuses a step.
    pub allow_non_rt: bool,
}

/// A real-time step the host refused.
#[derive(Debug, thiserror::Error)]
#[error(
    "{step} failed: {reason}. Fix the host (see `deploy/`), or pass --allow-non-rt to run without real-time guarantees"
)]
pub struct RtRefused {
    /// The step.
    pub step: &'static str,
    /// The operating system's reason.
    pub reason: String,
}

/// Bytes of stack touched up front so the cycle never faults a stack page in.
const PREFAULT_STACK_BYTES: usize = 512 * 1024;

/// Runs every requested step, reporting each on stderr. Returns the warnings of refused steps
/// when `allow_non_rt` is set.
pub fn apply(request: &RtRequest) -> Result<Vec<String>, RtRefused> {
    let mut warnings = Vec::new();
    let mut outcome = |step: &'static str, result: Result<String, String>| match result {
        Ok(done) => {
            eprintln!("{}: setup: {step}: {done}", request.process);
            Ok(())
        }
        Err(reason) if request.allow_non_rt => {
            let warning =
                format!("{step} refused ({reason}): running WITHOUT real-time guarantees");
            eprintln!("{}: WARNING: {warning}", request.process);
            warnings.push(warning);
            Ok(())
        }
        Err(reason) => Err(RtRefused { step, reason }),
    };
    if request.lock_memory {
        outcome("mlockall", lock_memory())?;
    } else {
        outcome("mlockall", Err("disabled in the configuration".to_string()))?;
    }
    match request.cpu_core {
        Some(core) => outcome("pin to core", pin(core))?,
        None => outcome("pin to core", Err("no cpu_core configured".to_string()))?,
    }
    match request.fifo_priority {
        Some(priority) => outcome("SCHED_FIFO", set_fifo(priority))?,
        None => outcome("SCHED_FIFO", Err("no fifo_priority configured".to_string()))?,
    }
    Ok(warnings)
}

fn lock_memory() -> Result<String, String> {
    // SAFETY: mlockall takes only flags and has no memory-safety preconditions.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc != 0 {
        return Err(std::io::Error::last_os_error().to_string());
    }
    prefault_stack();
    Ok(format!(
        "current and future pages locked, {} KiB of stack pre-faulted",
        PREFAULT_STACK_BYTES / 1024
    ))
}

#[inline(never)]
fn prefault_stack() {
    let mut block = [0u8; PREFAULT_STACK_BYTES];
    // Volatile writes so the touches are not optimised away.
    for i in (0..block.len()).step_by(4096) {
        // SAFETY: `i` is within `block`.
        unsafe { std::ptr::write_volatile(block.as_mut_ptr().add(i), 1) };
    }
    std::hint::black_box(&block);
}

fn pin(core: usize) -> Result<String, String> {
    let cores = core_affinity::get_core_ids().ok_or("cannot list the CPU cores")?;
    let id = cores
        .into_iter()
        .find(|c| c.id == core)
        .ok_or_else(|| format!("core {core} does not exist or is not allowed"))?;
    if core_affinity::set_for_current(id) {
        Ok(format!("pinned to core {core}"))
    } else {
        Err(format!("sched_setaffinity to core {core} refused"))
    }
}

fn set_fifo(priority: i32) -> Result<String, String> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        return Err(std::io::Error::last_os_error().to_string());
    }
    Ok(format!("SCHED_FIFO priority {priority}"))
}
