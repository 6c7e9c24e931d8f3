//! A configurable load on the cores the real-time processes do not use: busy threads, each
//! pinned to one core, spinning until stopped.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

/// The running load; dropping it stops the threads.
pub struct Load {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    /// The cores loaded, one thread each.
    pub cores: Vec<usize>,
}

impl Load {
    /// `threads` busy threads spread over every core except `rt_core`.
    pub fn start(threads: usize, rt_core: usize) -> Self {
        let others: Vec<usize> = (0..num_cores()).filter(|&c| c != rt_core).collect();
        let cores: Vec<usize> = if others.is_empty() {
            Vec::new()
        } else {
            (0..threads).map(|i| others[i % others.len()]).collect()
        };
        let stop = Arc::new(AtomicBool::new(false));
        let threads = cores
            .iter()
            .map(|&core| {
                let stop = stop.clone();
                std::thread::spawn(move || spin(core, &stop))
            })
            .collect();
        Self {
            stop,
            threads,
            cores,
        }
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

fn spin(core: usize, stop: &AtomicBool) {
    if let Some(id) =
        core_affinity::get_core_ids().and_then(|ids| ids.into_iter().find(|c| c.id == core))
    {
        core_affinity::set_for_current(id);
    }
    let mut x = 0u64;
    while !stop.load(Ordering::Relaxed) {
        for _ in 0..10_000 {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
    }
}

/// Online CPU cores.
pub fn num_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
