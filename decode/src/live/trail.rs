//! How fast each rotor turns, as seen so far: the live decoder's stand-in for the batch
//! pipeline's curves centred on a window (it cannot look ahead, so it keeps trailing lines).

use crate::period;
use lighthouse_lh1::WINDOW_S;
use std::collections::VecDeque;

/// One station's recent flash times, and the period of the line through them.
#[derive(Default)]
pub(super) struct Period {
    recent: VecDeque<(u64, f64)>,
    sums: period::Sums,
    current: Option<f64>,
}

impl Period {
    pub(super) fn push(&mut self, number: u64, rise: f64, hz: f64) {
        // A flash far off the line of the last ones is not the station's.
        if self.recent.len() >= 8
            && self
                .sums
                .residual(number, rise)
                .is_some_and(|r| r.abs() > period::OUTLIER_S * hz)
        {
            return;
        }
        if self.recent.len() == 2 * period::HALF_SPAN {
            if let Some((n, t)) = self.recent.pop_front() {
                self.sums.add(n, t, -1);
            }
        }
        self.recent.push_back((number, rise));
        self.sums.add(number, rise, 1);
        if let Some(p) = self.sums.period(hz) {
            self.current = Some(p);
        }
    }

    /// Seconds; nominal until two flashes were seen.
    pub(super) fn get(&self) -> f64 {
        self.current.unwrap_or(WINDOW_S)
    }
}

/// One rotor's recent flashes and its curve through them, centred on the latest.
#[derive(Default)]
pub(super) struct RotorTrail {
    recent: VecDeque<(u64, f64)>,
    curve: Option<period::Rotor>,
}

impl RotorTrail {
    pub(super) fn push(&mut self, number: u64, rise: f64, hz: f64) {
        while self
            .recent
            .front()
            .is_some_and(|&(n, _)| n + 2 * period::ROTOR_HALF_SPAN < number)
        {
            self.recent.pop_front();
        }
        self.recent.push_back((number, rise));
        let v: Vec<(u64, f64)> = self.recent.iter().copied().collect();
        self.curve = (v.len() >= 5)
            .then(|| period::Rotor::fit_line(&v, (number, rise), hz))
            .flatten();
    }

    /// The rotor's (flash time, period in seconds) at window `n`, when its curve is recent.
    pub(super) fn at(&self, n: u64, hz: f64) -> Option<(f64, f64)> {
        let c = self.curve?;
        if n.abs_diff(c.centre) > 2 * period::ROTOR_HALF_SPAN {
            return None;
        }
        let p = c.slope_at(n) / hz;
        ((p / WINDOW_S - 1.0).abs() < 0.01).then(|| (c.rise_at(n), p))
    }
}
