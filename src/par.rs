//! Work side by side on the cores: one helper for every place that runs independent fits or
//! rollouts at once (the calibration's starts and finishes, its Jacobian's columns, the
//! diagnosis's candidate refits). Each item is taken in turn by the next free worker, so a
//! slow item does not hold back the others' queue, and the results come back in the items'
//! order: the outcome never depends on the schedule, only the wall time does. And the one
//! fix-up faer's wide kernels need before scalar code runs on (`clear_upper_simd_state`).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Clear the upper halves of the vector registers after faer's AVX-512 kernels
/// (`vzeroupper`): some of them return with the upper state dirty, and then every SSE
/// instruction of the (baseline x86-64) code that follows pays a state-transition penalty.
#[inline]
pub fn clear_upper_simd_state() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX (checked above); vzeroupper only clears the
            // upper register halves, which no live Rust value occupies between calls.
            unsafe { zeroupper() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn zeroupper() {
    std::arch::x86_64::_mm256_zeroupper();
}

/// The machine's cores (1 where it cannot be told).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `f(k, item)` for every item, with at most `workers` threads at once (at least one, at most
/// one per item), the results in the items' order. With one worker (or one item) it runs on
/// the calling thread. A panic in `f` is raised again on the calling thread.
pub fn map<I: Send, T: Send>(
    items: Vec<I>,
    workers: usize,
    f: impl Fn(usize, I) -> T + Sync,
) -> Vec<T> {
    let workers = workers.clamp(1, items.len().max(1));
    if workers == 1 {
        return items
            .into_iter()
            .enumerate()
            .map(|(k, x)| f(k, x))
            .collect();
    }
    let n = items.len();
    let slots: Vec<Mutex<Option<I>>> = items.into_iter().map(|x| Mutex::new(Some(x))).collect();
    let next = AtomicUsize::new(0);
    let mut got: Vec<(usize, T)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                let (slots, next, f) = (&slots, &next, &f);
                scope.spawn(move || {
                    let mut got = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(slot) = slots.get(k) else { break };
                        // Each slot is taken exactly once (k is unique), so the lock never
                        // waits and is never poisoned by another worker.
                        let item = slot.lock().unwrap_or_else(|e| e.into_inner()).take();
                        if let Some(item) = item {
                            got.push((k, f(k, item)));
                        }
                    }
                    got
                })
            })
            .collect();
        let mut all = Vec::with_capacity(n);
        for h in handles {
            match h.join() {
                Ok(g) => all.extend(g),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
        all
    });
    got.sort_by_key(|(k, _)| *k);
    got.into_iter().map(|(_, t)| t).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_the_items_order_whatever_the_schedule() {
        // Later items finish first (earlier ones sleep longer), so gathering by completion
        // would reverse them.
        let items: Vec<u64> = (0..8).collect();
        let got = map(items, 4, |k, x| {
            std::thread::sleep(std::time::Duration::from_millis(2 * (8 - x)));
            (k, x * x)
        });
        assert_eq!(got, (0..8).map(|x| (x as usize, x * x)).collect::<Vec<_>>());
    }

    #[test]
    fn never_more_workers_at_once_than_asked_and_every_item_once() {
        let running = AtomicUsize::new(0);
        let most = AtomicUsize::new(0);
        let calls = AtomicUsize::new(0);
        let got = map((0..24).collect::<Vec<usize>>(), 3, |_, x| {
            let now = running.fetch_add(1, Ordering::SeqCst) + 1;
            most.fetch_max(now, Ordering::SeqCst);
            calls.fetch_add(1, Ordering::SeqCst);
            std::thread::sleep(std::time::Duration::from_millis(1));
            running.fetch_sub(1, Ordering::SeqCst);
            x + 1
        });
        assert_eq!(got, (1..25).collect::<Vec<_>>());
        assert_eq!(calls.load(Ordering::SeqCst), 24);
        assert!(
            most.load(Ordering::SeqCst) <= 3,
            "{} at once",
            most.load(Ordering::SeqCst)
        );
    }

    #[test]
    fn mutable_borrows_and_empty_and_zero_workers() {
        let mut v = vec![1, 2, 3];
        let doubled = map(v.iter_mut().collect(), 2, |_, x: &mut i32| {
            *x *= 2;
            *x
        });
        assert_eq!(doubled, vec![2, 4, 6]);
        assert_eq!(v, vec![2, 4, 6]);
        assert!(map(Vec::<u8>::new(), 4, |_, x| x).is_empty());
        assert_eq!(map(vec![5, 6], 0, |k, x| k + x), vec![5, 7]);
    }

    #[test]
    #[should_panic(expected = "item 2")]
    fn a_panic_in_a_worker_reaches_the_caller() {
        map((0..4).collect::<Vec<i32>>(), 2, |_, x| {
            if x == 2 {
                panic!("item 2");
            }
            x
        });
    }
}
