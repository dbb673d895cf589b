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
//!
//! **Each rotor on its own** ([`Rotor`]). A window's flash is timed by the rotor that sweeps next
//! (its `axis` bit), and each rotor's phase wanders on its own: on the real recording successive
//! flashes of a station (of its two rotors) jump by 200–270 ticks at 48 MHz, while one rotor's
//! flashes two windows apart differ by ~10. So a window's period is the momentary speed of its
//! own rotor — the slope of a quadratic through that rotor's flashes within ±0.1 s — and a lost
//! flash is that rotor's curve at the window, never the other rotor's flash plus a period. The
//! station's line over ~4 s is the fallback where a rotor has too few flashes nearby.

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
    // Prefix sums of the kept points: the sums over flashes `lo..hi` are `prefix[hi] − prefix[lo]`
    // (one buffer for both passes, each window's sums made where they are used).
    let mut prefix: Vec<Sums> = Vec::with_capacity(points.len() + 1);
    let fill = |prefix: &mut Vec<Sums>, keep: &dyn Fn(usize) -> bool| {
        prefix.clear();
        let mut s = Sums::default();
        prefix.push(s);
        for (k, &(n, t)) in points.iter().enumerate() {
            if keep(k) {
                s.add(n, t, 1);
            }
            prefix.push(s);
        }
    };
    let range = |prefix: &[Sums], k: usize| {
        let lo = k.saturating_sub(HALF_SPAN);
        let hi = (k + HALF_SPAN + 1).min(points.len());
        prefix[hi].minus(&prefix[lo])
    };
    fill(&mut prefix, &|_| true);
    let tol = OUTLIER_S * hz;
    let inlier: Vec<bool> = points
        .iter()
        .enumerate()
        .map(|(k, &(n, t))| range(&prefix, k).residual(n, t).is_none_or(|r| r.abs() <= tol))
        .collect();
    fill(&mut prefix, &|k| inlier[k]);
    (0..points.len())
        .map(|k| range(&prefix, k).period(hz).unwrap_or(WINDOW_S))
        .collect()
}

/// Windows on each side of a flash over which its rotor's curve is fitted (±0.1 s): long
/// enough to average the flash jitter (~10 ticks at 48 MHz), short enough to follow a rotor's
/// wander (µs over ~1.5 s on the real recording).
pub const ROTOR_HALF_SPAN: u64 = 12;
/// Fewest flashes of a rotor within the span for its own curve.
const ROTOR_MIN_POINTS: usize = 5;
/// A flash farther than this from its rotor's first curve is left out of the second (seconds).
const ROTOR_OUTLIER_S: f64 = 20e-6;

/// One rotor's flash times near a window: `rise ≈ c0 + c1·d + c2·d²` with `d = n − centre`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotor {
    pub centre: u64,
    pub c0: f64,
    pub c1: f64,
    pub c2: f64,
}

impl Rotor {
    /// The rotor's flash time at window `n`, ticks.
    pub fn rise_at(&self, n: u64) -> f64 {
        let d = n as f64 - self.centre as f64;
        self.c0 + self.c1 * d + self.c2 * d * d
    }

    /// The rotor's period at window `n` (ticks per window).
    pub fn slope_at(&self, n: u64) -> f64 {
        let d = n as f64 - self.centre as f64;
        self.c1 + 2.0 * self.c2 * d
    }

    /// The least-squares quadratic through `points` (window number, rise), centred on
    /// `centre`; a line with fewer than four points; `None` with fewer than two. One pass drops
    /// points more than [`ROTOR_OUTLIER_S`] off the first fit.
    pub fn fit(points: &[(u64, f64)], centre: (u64, f64), hz: f64) -> Option<Rotor> {
        Self::fit_with(points, centre, hz, true)
    }

    /// [`Rotor::fit`] with a straight line: for a curve that must be extrapolated to its end (a
    /// live decoder has no flashes after the latest), where a quadratic's slope is noisy.
    pub fn fit_line(points: &[(u64, f64)], centre: (u64, f64), hz: f64) -> Option<Rotor> {
        Self::fit_with(points, centre, hz, false)
    }

    fn fit_with(points: &[(u64, f64)], centre: (u64, f64), hz: f64, quadratic: bool) -> Option<Rotor> {
        let first = Self::solve(points.iter().copied(), centre, quadratic)?;
        let tol = ROTOR_OUTLIER_S * hz;
        let kept = |&(n, t): &(u64, f64)| (t - first.rise_at(n)).abs() <= tol;
        if points.iter().all(kept) {
            // Nothing to drop (nearly always): the second fit would be the first, bit for bit.
            return Some(first);
        }
        let inliers = points.iter().copied().filter(kept);
        Some(Self::solve(inliers, centre, quadratic).unwrap_or(first))
    }

    fn solve(
        points: impl Iterator<Item = (u64, f64)>,
        (cn, ct): (u64, f64),
        quadratic: bool,
    ) -> Option<Rotor> {
        let (mut s, mut t) = ([0.0f64; 5], [0.0f64; 3]);
        for (n, rise) in points {
            let d = n as f64 - cn as f64;
            let y = rise - ct;
            let mut dk = 1.0;
            for sk in &mut s {
                *sk += dk;
                dk *= d;
            }
            t[0] += y;
            t[1] += d * y;
            t[2] += d * d * y;
        }
        let n = s[0] as usize;
        let (c0, c1, c2) = if quadratic && n >= 4 {
            // Symmetric positive definite (a sum of outer products): Cholesky, in closed form
            // for 3×3, where a general LU with pivoting cost several times more per window.
            let m = nalgebra::Matrix3::new(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4]);
            let c = m.cholesky()?.solve(&nalgebra::Vector3::new(t[0], t[1], t[2]));
            (c.x, c.y, c.z)
        } else if n >= 2 {
            let den = s[0] * s[2] - s[1] * s[1];
            if den.abs() < 1e-12 {
                return None;
            }
            let c1 = (s[0] * t[1] - s[1] * t[0]) / den;
            ((t[0] - c1 * s[1]) / s[0], c1, 0.0)
        } else {
            return None;
        };
        (c0.is_finite() && c1.is_finite() && c2.is_finite()).then_some(Rotor {
            centre: cn,
            c0: ct + c0,
            c1,
            c2,
        })
    }
}

/// For every flash of one rotor (`points` in window order): its rotor's curve around it, from
/// the rotor's flashes within [`ROTOR_HALF_SPAN`] windows; `None` where they are too few.
pub fn rotor_curves(points: &[(u64, f64)], hz: f64) -> Vec<Option<Rotor>> {
    let (mut lo, mut hi) = (0usize, 0usize);
    points
        .iter()
        .map(|&(n, t)| {
            while points[lo].0 + ROTOR_HALF_SPAN < n {
                lo += 1;
            }
            while hi < points.len() && points[hi].0 <= n + ROTOR_HALF_SPAN {
                hi += 1;
            }
            let near = &points[lo..hi];
            (near.len() >= ROTOR_MIN_POINTS)
                .then(|| Rotor::fit(near, (n, t), hz))
                .flatten()
        })
        .collect()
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

    #[test]
    fn a_rotors_curve_follows_its_wander_and_bridges_a_lost_flash() {
        // One rotor's flashes (every other window), its phase wandering by 2 µs over 1.5 s.
        let w = WINDOW_S * (1.0 + 24e-6) * HZ;
        let omega = 2.0 * std::f64::consts::PI * WINDOW_S / 1.5;
        let a = 2e-6 * HZ;
        let truth = |n: f64| n * w + a * (omega * n).sin();
        let speed = |n: f64| w + a * omega * (omega * n).cos();
        let points: Vec<(u64, f64)> = (0..400u64)
            .step_by(2)
            .filter(|&n| n != 200)
            .map(|n| (n, truth(n as f64).round()))
            .collect();
        let curves = rotor_curves(&points, HZ);
        let mut worst = 0.0f64;
        for (&(n, _), c) in points.iter().zip(&curves).skip(20).take(150) {
            let c = c.unwrap();
            worst = worst.max((c.slope_at(n) / speed(n as f64) - 1.0).abs());
        }
        // Its momentary period within 0.5 ppm (a line over 4 s misses it by up to ~10 ppm).
        assert!(worst < 5e-7, "{worst:e}");
        // The lost flash of window 200, from the curve of its neighbour at 198.
        let k = points.iter().position(|p| p.0 == 198).unwrap();
        let bridged = curves[k].unwrap().rise_at(200);
        assert!(
            (bridged - truth(200.0)).abs() < 2.0,
            "{} ticks",
            bridged - truth(200.0)
        );
    }
}
