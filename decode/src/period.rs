//! A base station's window period in board ticks, from its own flash times.
//!
//! The capture board's crystal is not the base station's (50 ppm of mismatch is 80 µrad at the
//! edge of the field of view), and a station's rotors are locked to its own crystal, so the true
//! period in board ticks is constant up to slow drift. The flash times are not: each flash moves
//! with its rotor's jitter and with which sensor happened to trigger first (on real light the
//! spacing of successive flashes scatters by a median 1 µs, up to 11 µs). A mean of a few
//! spacings, or a median, carries that jitter into every angle of the window (tens of µrad); the
//! slope of a least-squares line through ~4 s of the station's flash times against their window
//! numbers averages it down with the cube of the span (about a µrad), and needs no threshold that
//! real jitter would exceed.
//!
//! Flash times are whole ticks and window numbers whole windows, so the sums of the fit are kept
//! as exact integers: a sliding window costs one addition and one subtraction per flash, and a
//! recording of any length loses no precision.

use lighthouse_lh1::WINDOW_S;

/// Flashes on each side of the one whose period is wanted (batch), or half the flashes before
/// it (live): ~2 s.
pub const HALF_SPAN: usize = 240;
/// A slope farther than this from nominal (relative) is a numbering fault, not a period.
const MAX_OFFSET: f64 = 0.01;
/// A flash farther than this from the line of its neighbours is not one of the station's
/// (a pulse damaged on the link that looked like a sync pulse, a reflection), seconds.
pub const OUTLIER_S: f64 = 50e-6;

/// The exact sums of a least-squares line through (window number, rise tick) points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Sums {
    n: i128,
    x: i128,
    y: i128,
    xx: i128,
    xy: i128,
}

impl Sums {
    /// Adds (`sign` = 1) or removes (`sign` = −1) a point.
    pub fn add(&mut self, number: u64, rise: f64, sign: i128) {
        let (x, y) = (number as i128, rise.round() as i64 as i128);
        self.n += sign;
        self.x += sign * x;
        self.y += sign * y;
        self.xx += sign * x * x;
        self.xy += sign * x * y;
    }

    fn minus(&self, o: &Sums) -> Sums {
        Sums {
            n: self.n - o.n,
            x: self.x - o.x,
            y: self.y - o.y,
            xx: self.xx - o.xx,
            xy: self.xy - o.xy,
        }
    }

    /// The period, seconds, of the line through the points, when they define one near nominal.
    pub fn period(&self, hz: f64) -> Option<f64> {
        let (slope, _) = self.line()?;
        let period = slope / hz;
        ((period / WINDOW_S - 1.0).abs() < MAX_OFFSET).then_some(period)
    }

    /// Slope (ticks per window) and the rise the line gives at window 0.
    fn line(&self) -> Option<(f64, f64)> {
        let den = self.n * self.xx - self.x * self.x;
        if self.n < 2 || den == 0 {
            return None;
        }
        let num = self.n * self.xy - self.x * self.y;
        let slope = num as f64 / den as f64;
        // Intercept from the means, in exact integers as far as they go.
        let icpt = (self.y as f64 - slope * self.x as f64) / self.n as f64;
        Some((slope, icpt))
    }

    /// How far `rise` at `number` is from the line, ticks (`None` without a line).
    pub fn residual(&self, number: u64, rise: f64) -> Option<f64> {
        let (slope, icpt) = self.line()?;
        Some(rise - (icpt + slope * number as f64))
    }
}

/// The period of the line through `points` = (window number, flash rise in ticks).
pub fn fit(points: &[(u64, f64)], hz: f64) -> Option<f64> {
    let mut s = Sums::default();
    for &(n, t) in points {
        s.add(n, t, 1);
    }
    s.period(hz)
}

/// The period at every flash of one station, from the flashes within [`HALF_SPAN`] on each
/// side (`points` in time order); nominal where no line can be fitted.
///
/// Two passes: flashes more than [`OUTLIER_S`] off the line of their range are left out of the
/// second (a damaged pulse that passed for a sync pulse would otherwise tilt ~4 s of lines).
pub fn centred(points: &[(u64, f64)], hz: f64) -> Vec<f64> {
    let ranges = |prefix: &[Sums]| -> Vec<Sums> {
        (0..points.len())
            .map(|k| {
                let lo = k.saturating_sub(HALF_SPAN);
                let hi = (k + HALF_SPAN + 1).min(points.len());
                prefix[hi].minus(&prefix[lo])
            })
            .collect()
    };
    let prefix_of = |keep: &dyn Fn(usize) -> bool| -> Vec<Sums> {
        let mut prefix = Vec::with_capacity(points.len() + 1);
        let mut s = Sums::default();
        prefix.push(s);
        for (k, &(n, t)) in points.iter().enumerate() {
            if keep(k) {
                s.add(n, t, 1);
            }
            prefix.push(s);
        }
        prefix
    };
    let first = ranges(&prefix_of(&|_| true));
    let tol = OUTLIER_S * hz;
    let inlier: Vec<bool> = points
        .iter()
        .zip(&first)
        .map(|(&(n, t), s)| s.residual(n, t).is_none_or(|r| r.abs() <= tol))
        .collect();
    let second = ranges(&prefix_of(&|k| inlier[k]));
    second.iter().map(|s| s.period(hz).unwrap_or(WINDOW_S)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const HZ: f64 = 48e6;

    #[test]
    fn the_line_averages_real_jitter_away() {
        // 24 ppm off nominal, rises jittered by up to ±5 µs (a real station's scatter), tick
        // quantised, some flashes lost, at ticks far from zero.
        let w = WINDOW_S * (1.0 + 24e-6) * HZ;
        let mut seed = 7u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 10e-6 * HZ
        };
        let base = 3e12;
        let points: Vec<(u64, f64)> = (0..2000u64)
            .filter(|k| k % 17 != 3)
            .map(|k| (k + 50_000, (base + k as f64 * w + jitter()).round()))
            .collect();
        let p = centred(&points, HZ);
        let mut worst = 0.0f64;
        for x in p.iter().skip(HALF_SPAN).take(points.len() - 2 * HALF_SPAN) {
            worst = worst.max((x * HZ / w - 1.0).abs());
        }
        // σ of the slope: 2.9 µs / sqrt(Σ(n − n̄)²) ≈ 0.95 ns a window, 1.1e-7 of it.
        assert!(worst < 5e-7, "{worst:e}");
        // The same as a plain fit of each range.
        let k = 700;
        let direct = fit(&points[k - HALF_SPAN..=k + HALF_SPAN], HZ).unwrap();
        assert_eq!(p[k], direct);
        assert_eq!(fit(&points[..1], HZ), None);
        // A stray flash half a window off (a damaged pulse) does not tilt the lines around it.
        let mut bad = points.clone();
        bad[700].1 += 0.45 * w;
        let q = centred(&bad, HZ);
        assert!(
            (q[700] - p[700]).abs() / p[700] < 1e-9,
            "{:e}",
            (q[700] - p[700]) / p[700]
        );
    }
}
