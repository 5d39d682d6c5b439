//! Subnormal numbers flushed to zero during the GP's linear algebra.
//!
//! Along the paths of random optimiser restarts (tiny lengthscales: a nearly diagonal
//! covariance), the Cholesky factor and the inverse fill with products of many small
//! entries, and hundreds of them fall below 2.2e-308. On x86 every operation on such a
//! subnormal number takes a microcode assist: such an evaluation at n = 500 took 110 ms
//! instead of 8 ms, and these made up half of a restart's time in the benchmark.
//!
//! So the evaluations run with the processor's flush-to-zero and denormals-are-zero modes
//! (MXCSR bits FTZ and DAZ), as TensorFlow's and Intel's compilers' defaults do: a result
//! below 2.2e-308 becomes 0, which changes a likelihood by far less than its last bit, and
//! every thread that takes part runs in the same mode, so results stay independent of the
//! thread count. The mode is set on entry and restored on exit ([`Flushed`]); faer's
//! parallel kernels run on a pool of threads of our own that are always in this mode
//! ([`run`]). Elsewhere than on x86-64 nothing changes.
//!
//! Rust (through LLVM) assumes the default floating-point environment, so it may fold a
//! constant expression differently from how the flushing processor would compute it; inside
//! the flushed region the code computes on run-time data only, where the one difference is
//! that results and operands below 2.2e-308 are 0.

use std::sync::OnceLock;

use faer::Par;

#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);

#[cfg(target_arch = "x86_64")]
fn read_mxcsr() -> u32 {
    let mut v: u32 = 0;
    // SAFETY: stmxcsr stores the 32-bit control register into `v`, nothing else.
    unsafe {
        std::arch::asm!("stmxcsr [{}]", in(reg) &mut v, options(nostack, preserves_flags));
    }
    v
}

#[cfg(target_arch = "x86_64")]
fn write_mxcsr(v: u32) {
    // SAFETY: ldmxcsr loads the control register from `v`; the values written are the
    // register's own with only the FTZ and DAZ bits changed (no exception is unmasked).
    unsafe {
        std::arch::asm!("ldmxcsr [{}]", in(reg) &v, options(nostack, readonly, preserves_flags));
    }
}

/// While alive, this thread flushes subnormal results and operands to zero; dropping it
/// restores the previous mode.
pub(crate) struct Flushed {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl Flushed {
    pub(crate) fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let saved = read_mxcsr();
            write_mxcsr(saved | FTZ_DAZ);
            Flushed { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Flushed {}
    }
}

impl Drop for Flushed {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        write_mxcsr(self.saved);
    }
}

/// The threads faer's parallel kernels run on: as many as the machine has, all in the
/// flushing mode for their whole life (they run nothing but GP linear algebra).
fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(crate::par::cores())
            .thread_name(|i| format!("pam-gp-{i}"))
            .start_handler(|_| std::mem::forget(Flushed::new()))
            .build()
            .ok()
    })
    .as_ref()
}

/// Run `work` in the flushing mode; with a parallel `par`, on the pool above so that faer's
/// helper threads are in that mode too.
pub(crate) fn run<R: Send>(par: Par, work: impl FnOnce() -> R + Send) -> R {
    match (par, pool()) {
        (Par::Rayon(_), Some(pool)) => pool.install(|| {
            let _f = Flushed::new();
            work()
        }),
        _ => {
            let _f = Flushed::new();
            work()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subnormals_flush_inside_and_not_outside() {
        // Computed at run time (black_box), so the compiler cannot fold them.
        let tiny = std::hint::black_box(1e-300f64);
        let scale = std::hint::black_box(1e-10f64);
        assert!(tiny * scale > 0.0, "subnormal results exist by default");
        let inside = run(Par::Seq, || tiny * scale);
        #[cfg(target_arch = "x86_64")]
        assert_eq!(inside, 0.0);
        let _ = inside;
        let par = run(Par::rayon(2), || {
            let (a, b) = rayon::join(|| tiny * scale, || tiny * scale);
            a + b
        });
        #[cfg(target_arch = "x86_64")]
        assert_eq!(par, 0.0, "faer's helper threads flush too");
        let _ = par;
        assert!(tiny * scale > 0.0, "the mode is restored afterwards");
    }
}
