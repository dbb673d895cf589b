//! Sorting the decoder's streams, which arrive nearly in order: the gateware queues each pulse
//! at its fall, so pulses (and the hits and samples made from them) are in time order but for
//! neighbours a few places apart.

/// Sorts, stably, a list that is in order but for items a few places off (pulses queued at
/// their fall and wanted by rise; samples of two stations' interleaved windows): insertion,
/// one comparison per item already in place, where the library's sorts spent ~100
/// instructions per item on such lists. A list farther from order than that goes to the
/// library's stable sort, which gives the same order (insertion keeps equal items in turn).
pub(crate) fn sort_nearly_sorted_by<T>(v: &mut [T], less: impl Fn(&T, &T) -> bool) {
    let budget = 8 * v.len() + 64;
    let mut moved = 0;
    for i in 1..v.len() {
        let mut j = i;
        while j > 0 && less(&v[j], &v[j - 1]) {
            v.swap(j, j - 1);
            j -= 1;
        }
        if j < i {
            moved += i - j;
            if moved > budget {
                v.sort_by(|a, b| {
                    if less(a, b) {
                        std::cmp::Ordering::Less
                    } else if less(b, a) {
                        std::cmp::Ordering::Greater
                    } else {
                        std::cmp::Ordering::Equal
                    }
                });
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Nearly sorted (items displaced a few places) and far from it (the fallback), with
        /// equal keys whose order must stay as given.
        #[test]
        fn nearly_sorted_lists_sort_as_the_stable_sort_does(
            keys in proptest::collection::vec(0u32..400, 0..300),
            displaced in proptest::bool::ANY,
        ) {
            let mut v: Vec<(u32, usize)> = if displaced {
                let mut k = keys.clone();
                k.sort_unstable();
                k.iter().enumerate().map(|(i, &x)| (x + (i as u32 * 7919 % 13), i)).collect()
            } else {
                keys.iter().copied().enumerate().map(|(i, x)| (x, i)).collect()
            };
            let mut expected = v.clone();
            expected.sort_by_key(|x| x.0);
            sort_nearly_sorted_by(&mut v, |a, b| a.0 < b.0);
            prop_assert_eq!(v, expected);
        }
    }
}
