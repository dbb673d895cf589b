//! Independent pieces of one job (a calibration's recordings and runs, a validation's legs)
//! on the machine's cores. Results come back in input order, so what a command prints and
//! writes does not depend on the thread count.

/// `f` of every item, in order, on up to one thread per core. Each thread takes the next item
/// not yet taken (not every n-th one: the items of one job differ in cost, a leg's recording in
/// length, and a fixed share left one core idle while the other finished its last item).
pub fn in_parallel<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len());
    if threads <= 1 {
        return items.iter().map(f).collect();
    }
    let f = &f;
    let next = std::sync::atomic::AtomicUsize::new(0);
    let next = &next;
    let mut parts: Vec<Vec<(usize, R)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(move || {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(x) = items.get(i) else { break };
                        done.push((i, f(x)));
                    }
                    done
                })
            })
            .collect();
        handles
            .into_iter()
            // A panic in a decode is a bug: let it surface as the panic it is.
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut out: Vec<(usize, R)> = parts.drain(..).flatten().collect();
    out.sort_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, r)| r).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uneven work: some items take far longer than others.
    fn work(k: u64) -> (u64, u64) {
        let mut x = k;
        for _ in 0..(k % 5) * 20_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
        }
        (k, x)
    }

    #[test]
    fn results_come_in_input_order_whatever_each_item_costs() {
        let items: Vec<u64> = (0..37).collect();
        let want: Vec<(u64, u64)> = items.iter().map(|&k| work(k)).collect();
        assert_eq!(in_parallel(&items, |&k| work(k)), want);
        assert!(in_parallel(&[] as &[u8], |_| 0).is_empty());
    }
}
