//! The figures, as SVG: what the seed paper shows in Figs. 4, 9 and 10, and the track.
//!
//! The four figures share one house style, kept here so that a change of look (legend box,
//! axis padding, the error a failed draw gives) is made once.

pub mod calibration;
pub mod kappa;
pub mod track;
pub mod validation;

use anyhow::anyhow;
use plotters::coord::CoordTranslate;
use plotters::prelude::*;

/// A drawing failure as the command's one-line error (plotters' errors say which backend call
/// failed, which is all a user can act on).
pub(crate) fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// The smallest and the largest finite value, or `None` when there is none.
pub(crate) fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// An axis range around the values with 5 % headroom each side (at least `min_pad`, so a
/// constant series still gets an axis); `empty` when there is nothing to show.
pub(crate) fn padded(values: impl IntoIterator<Item = f64>, min_pad: f64, empty: (f64, f64)) -> (f64, f64) {
    match extent(values) {
        Some((lo, hi)) => {
            let pad = ((hi - lo) * 0.05).max(min_pad);
            (lo - pad, hi + pad)
        }
        None => empty,
    }
}

/// The legend box every figure draws: black border over a translucent white ground.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_pad_and_skip_what_is_not_finite() {
        assert_eq!(extent([3.0, f64::NAN, -1.0, f64::INFINITY]), Some((-1.0, 3.0)));
        assert_eq!(extent([f64::NAN]), None);
        let (lo, hi) = padded([0.0, 10.0], 1e-6, (0.0, 1.0));
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
        assert_eq!(padded([2.0], 0.25, (0.0, 1.0)), (1.75, 2.25));
        assert_eq!(padded(std::iter::empty(), 0.25, (0.0, 1.0)), (0.0, 1.0));
    }
}
