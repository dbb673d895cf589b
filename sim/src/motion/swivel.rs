//! The hand that swivels the frame: full turns about the anchor, alternately forth and back
//! (so the sensor cable does not wind up), each turn speeding up, wavering and slowing down.

use nalgebra::{Rotation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

use super::Pose;
use crate::scene::Swivel;

/// Segments of the tabulated turn profile: ψ is piecewise linear between them, 4 ms apart
/// on a 16.7 s turn, far finer than the hand's own wavering.
const PROFILE_STEPS: usize = 4096;

/// One full turn.
#[derive(Clone, Debug)]
struct Turn {
    start: f64,
    duration: f64,
    /// +1 forth, −1 back.
    direction: f64,
    /// Fraction of the turn done at `u = k / PROFILE_STEPS` of its duration; 0 … 1.
    done: Vec<f64>,
}

/// Heading ψ(t) of the frame about the swivel axis, for one run.
#[derive(Clone, Debug)]
pub struct Turns {
    /// Heading at rest before the first turn (radians, about the table's up axis).
    pub heading0: f64,
    turns: Vec<Turn>,
    /// Time at which the last turn ends.
    pub end_of_turns: f64,
    /// Natural length of the run: rest, turns, rest.
    pub natural_duration: f64,
}

impl Turns {
    /// Draws a run's turns from `rng`.
    pub fn draw(sw: &Swivel, turns: u32, rng: &mut ChaCha8Rng) -> Turns {
        let heading0 = match sw.initial_heading_deg {
            Some(h) => h.to_radians(),
            None => rng.gen_range(0.0..TAU),
        };
        let mut t = sw.rest;
        let mut out = Vec::with_capacity(turns as usize);
        for i in 0..turns {
            let scale = 1.0 + sw.turn_time_variation * rng.gen_range(-1.0..=1.0);
            let duration = sw.seconds_per_turn * scale;
            // Hand-speed wavering: three random harmonics, normalised so |m(u)| ≤ 1.
            let harmonics: Vec<(f64, f64, f64)> = (0..3)
                .map(|k| {
                    (
                        rng.gen_range(0.0..1.0),
                        (k + 1) as f64 + rng.gen_range(0.0..1.0),
                        rng.gen_range(0.0..TAU),
                    )
                })
                .collect();
            let norm: f64 = harmonics.iter().map(|h| h.0).sum::<f64>().max(1e-9);
            let speed = |u: f64| {
                let m: f64 = harmonics
                    .iter()
                    .map(|&(a, f, p)| a * (TAU * f * u + p).sin())
                    .sum::<f64>()
                    / norm;
                ramp(u, sw.ramp) * (1.0 + sw.speed_variation * m)
            };
            // Cumulative trapezoid integral of the speed, normalised to one turn.
            let mut done = Vec::with_capacity(PROFILE_STEPS + 1);
            done.push(0.0);
            let h = 1.0 / PROFILE_STEPS as f64;
            let mut acc = 0.0;
            let mut prev = speed(0.0);
            for k in 1..=PROFILE_STEPS {
                let s = speed(k as f64 * h);
                acc += 0.5 * (prev + s) * h;
                prev = s;
                done.push(acc);
            }
            let total = acc.max(1e-300);
            done.iter_mut().for_each(|d| *d /= total);
            let direction = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
            out.push(Turn {
                start: t,
                duration,
                direction,
                done,
            });
            t += duration;
        }
        Turns {
            heading0,
            turns: out,
            end_of_turns: t,
            natural_duration: t + sw.rest,
        }
    }

    /// Heading at world time `t` (seconds from the start of the run).
    pub fn heading(&self, t: f64) -> f64 {
        // Before turn i the frame has gone forth and back i/2 times: it is at 0 after an even
        // number of turns and at one full turn after an odd number.
        let offset = |i: usize| if i.is_multiple_of(2) { 0.0 } else { TAU };
        let i = self.turns.partition_point(|tr| tr.start <= t);
        if i == 0 {
            return self.heading0;
        }
        let tr = &self.turns[i - 1];
        let u = (t - tr.start) / tr.duration;
        if u >= 1.0 {
            return self.heading0 + offset(i);
        }
        let x = u * PROFILE_STEPS as f64;
        let k = (x.floor() as usize).min(PROFILE_STEPS - 1);
        let f = tr.done[k] + (tr.done[k + 1] - tr.done[k]) * (x - k as f64);
        self.heading0 + offset(i - 1) + tr.direction * TAU * f
    }

    /// Number of turns drawn.
    pub fn turns(&self) -> usize {
        self.turns.len()
    }

    /// Number of turns finished by time `t`.
    pub fn turns_done_by(&self, t: f64) -> usize {
        self.turns.iter().filter(|tr| tr.start + tr.duration <= t).count()
    }
}

/// A frame swivelled about one leg: its turns, and where it stands.
#[derive(Clone, Debug)]
pub struct SwivelMotion {
    pub turns: Turns,
    /// The washer in the table frame.
    pub anchor: Vector3<f64>,
    /// Eccentricity of the cap in the washer.
    pub anchor_play: f64,
    /// The leg tip it turns on, frame B.
    pub leg: Vector3<f64>,
    /// Attitude of frame B relative to level when it stands on the table.
    pub tilt: Rotation3<f64>,
}

impl SwivelMotion {
    /// The pose at world time `t`: `p_W = anchor + R (p_B − leg)`, R the heading about the
    /// table's vertical times the frame's tilt; with play, the cap runs on a circle about the
    /// anchor in step with the heading.
    pub fn pose(&self, t: f64) -> Pose {
        let psi = self.turns.heading(t);
        let (s, c) = psi.sin_cos();
        let anchor = self.anchor + Vector3::new(c, s, 0.0) * self.anchor_play;
        Pose::Swivel {
            rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), psi) * self.tilt,
            anchor,
            leg: self.leg,
        }
    }
}

/// Speed envelope: smooth start and stop over `r` of the turn (a hand speeding up from rest).
fn ramp(u: f64, r: f64) -> f64 {
    if r <= 0.0 {
        return 1.0;
    }
    let x = (u.min(1.0 - u) / r).clamp(0.0, 1.0);
    // Never exactly zero inside the turn, so ψ is strictly monotonic.
    (x * x * (3.0 - 2.0 * x)).max(1e-3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Stream};

    #[test]
    fn turns_go_forth_and_back_through_full_circles_monotonically() {
        let sw = Swivel {
            turns: 4,
            seconds_per_turn: 2.0,
            speed_variation: 0.5,
            ..Swivel::default()
        };
        let m = Turns::draw(&sw, 4, &mut stream(7, Stream::Motion, 0));
        let h0 = m.heading0;
        assert_eq!(m.heading(0.0), h0);
        assert!((m.natural_duration - m.end_of_turns - sw.rest).abs() < 1e-12);
        let mut t = sw.rest;
        for (i, tr) in m.turns.iter().enumerate() {
            let end = m.heading(tr.start + tr.duration - 1e-9);
            let want = if i.is_multiple_of(2) { h0 + TAU } else { h0 };
            assert!((end - want).abs() < 1e-6, "turn {i}: {end} vs {want}");
            // Strictly monotonic in the turn's direction.
            let mut prev = m.heading(tr.start);
            for k in 1..200 {
                let h = m.heading(tr.start + tr.duration * k as f64 / 200.0);
                assert!((h - prev) * tr.direction > 0.0);
                prev = h;
            }
            assert!((tr.start - t).abs() < 1e-12);
            t += tr.duration;
        }
        assert_eq!(m.heading(m.natural_duration + 1.0), h0);
    }
}
