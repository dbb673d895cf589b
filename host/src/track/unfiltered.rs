//! `--filter none`: a pose per θ/φ window pair of each station, and with several stations the
//! joint pose of a cycle, each solved on its own with no memory but the start value.
//!
//! **Pairing.** A station sweeps θ in one window and φ in the next; the pair becomes one sample
//! at the φ time, each sensor's θ interpolated linearly between that θ window and the station's
//! next one to the sensor's φ time (as `validate` and `decode`'s samples pair them,
//! `Pairing::InterpolateTheta`); the last pair of a run, or one whose next θ window was lost
//! (more than four windows on), keeps θ as measured. Sensors with both angles enter the sample;
//! a sample needs [`super::object::MIN_SENSORS`]. So a pose waits for the station's next θ
//! window: one cycle of latency, the price of not treating angles 8 ms apart as simultaneous.
//!
//! **Solve.** `joint_pose` (Gauss–Newton on SO(3), the factory calibration forward, Huber then
//! rejection of gross outliers; its a-priori σ, which sets the Huber knee, each station's
//! robust scale of its recent post-fit residuals unless `--angle-sigma` fixes it — on the real
//! tracker 40 µrad for a station whose residuals are 90 µrad down-weighted good angles and
//! scattered the still pose by 0.88 mm instead of ~0.7) from the station's previous pose when it is recent, else the
//! closed-form pose. With one station that is the single-station pose; with a stations file and
//! two stations, a station's sample is held until the other station's next one (at most
//! [`JOINT_SPAN`] apart) and both solve together as one pose in W (`stations` = `0+1`); a
//! sample with no partner is solved alone, in W. The joint pose treats the two samples (16 ms
//! apart) as simultaneous; that blur is what the filter avoids.

use super::stats::{NoiseScale, Stats};
use super::TrackedPose;
use lighthouse_geometry::frames::{BToW, Point, B};
use lighthouse_geometry::track::joint::{closed_form_pose, joint_pose, JointOptions};
use lighthouse_geometry::track::model::predict_angle;
use lighthouse_geometry::track::{Observation, Station};
use lighthouse_lh1::{Axis, WINDOW_S};

/// Two stations' samples at most this far apart make one joint pose: within one A/B cycle.
pub const JOINT_SPAN: f64 = 3.0 * WINDOW_S;
/// The previous pose starts the next solve if it is at most this old; else the closed form.
const WARM_START: f64 = 0.1;

#[derive(Debug, Clone)]
struct Win {
    num: u64,
    obs: Vec<Observation>,
}

#[derive(Debug, Clone)]
struct Sample {
    time: f64,
    station: usize,
    obs: Vec<Observation>,
}

#[derive(Debug, Clone, Default)]
struct PerStation {
    last_theta: Option<Win>,
    pending: Option<(Win, Win)>,
    held: Option<Sample>,
}

impl PerStation {
    /// A later part of a window held here (a live tracker takes a window early, and hits that
    /// come later follow as a part of their own) joins it; `false` if no held window is its.
    fn join(&mut self, part: &[Observation]) -> bool {
        let num = part[0].window;
        let (theta, phi) = match self.pending.as_mut() {
            Some((t, p)) => (Some(t), Some(p)),
            None => (None, None),
        };
        let held = [self.last_theta.as_mut(), theta, phi];
        match held.into_iter().flatten().find(|w| w.num == num) {
            Some(w) => {
                w.obs.extend_from_slice(part);
                w.obs.sort_by(|a, b| a.time.total_cmp(&b.time));
                true
            }
            None => false,
        }
    }
}

/// The unfiltered estimator (module doc).
#[derive(Debug, Clone)]
pub struct Unfiltered {
    object: Vec<Point<B>>,
    stations: Vec<Station>,
    joint: bool,
    options: JointOptions,
    per: Vec<PerStation>,
    last: Option<(f64, BToW)>,
    last_per: Vec<Option<(f64, BToW)>>,
    pub stats: Stats,
    /// `None`: each station's σ learnt from its post-fit residuals.
    fixed_sigma: Option<f64>,
    noise: Vec<NoiseScale>,
}

impl Unfiltered {
    /// `joint`: combine the stations' samples into joint poses (a stations file with several
    /// stations).
    pub fn new(
        object: &[Point<B>],
        stations: &[Station],
        joint: bool,
        options: JointOptions,
        fixed_sigma: Option<f64>,
    ) -> Self {
        Unfiltered {
            object: object.to_vec(),
            stations: stations.to_vec(),
            joint: joint && stations.len() > 1,
            options,
            per: vec![PerStation::default(); stations.len()],
            last: None,
            last_per: vec![None; stations.len()],
            stats: Stats::new(stations.len(), object.len()),
            fixed_sigma,
            noise: vec![NoiseScale::default(); stations.len()],
        }
    }

    /// Whether [`Unfiltered::sigma`] has a value for the station.
    pub fn sigma_ready(&self, station: usize) -> bool {
        self.noise.get(station).is_some_and(NoiseScale::ready)
    }

    /// The station's learnt angle σ (robust scale of its recent post-fit residuals), once
    /// enough residuals are in.
    pub fn sigma(&self, station: usize) -> Option<f64> {
        self.noise.get(station).and_then(NoiseScale::sigma)
    }

    /// One station's window (one axis), in arrival order.
    pub fn push(&mut self, window: &[Observation], out: &mut Vec<TrackedPose>) {
        let Some(first) = window.first() else { return };
        let s = first.station;
        if s >= self.per.len() {
            return;
        }
        if self.per[s].join(window) {
            return;
        }
        let w = Win {
            num: first.window,
            obs: window.to_vec(),
        };
        match first.axis {
            Axis::Theta => {
                if let Some((th, ph)) = self.per[s].pending.take() {
                    let next = (w.num > th.num && w.num - th.num <= 4).then_some(&w);
                    let sample = pair(&th, &ph, next);
                    self.sample(sample, out);
                }
                self.per[s].last_theta = Some(w);
            }
            Axis::Phi => {
                let Some(th) = self.per[s].last_theta.take() else {
                    return;
                };
                if w.num <= th.num || w.num - th.num >= 4 {
                    return;
                }
                if let Some((t0, p0)) = self.per[s].pending.take() {
                    let sample = pair(&t0, &p0, None);
                    self.sample(sample, out);
                }
                self.per[s].pending = Some((th, w));
            }
        }
    }

    /// The pairs and samples still waiting (end of input).
    pub fn finish(&mut self, out: &mut Vec<TrackedPose>) {
        for s in 0..self.per.len() {
            if let Some((th, ph)) = self.per[s].pending.take() {
                let sample = pair(&th, &ph, None);
                self.sample(sample, out);
            }
        }
        for s in 0..self.per.len() {
            if let Some(h) = self.per[s].held.take() {
                self.solve(&[h], out);
            }
        }
        out.sort_by(|a, b| a.time.total_cmp(&b.time));
    }

    fn sample(&mut self, sample: Option<Sample>, out: &mut Vec<TrackedPose>) {
        let Some(sample) = sample else {
            self.stats.unsolved += 1;
            return;
        };
        if !self.joint {
            self.solve(&[sample], out);
            return;
        }
        let s = sample.station;
        let partner = (0..self.per.len()).find(|&k| {
            k != s
                && self.per[k]
                    .held
                    .as_ref()
                    .is_some_and(|h| (h.time - sample.time).abs() <= JOINT_SPAN)
        });
        if let Some(k) = partner {
            let h = self.per[k].held.take().unwrap();
            self.solve(&[h, sample], out);
            return;
        }
        if let Some(old) = self.per[s].held.replace(sample) {
            self.solve(&[old], out);
        }
        // A held sample of another station too old to pair now never will be: solved alone.
        let now = sample_time(&self.per[s].held);
        for k in (0..self.per.len()).filter(|&k| k != s) {
            if self.per[k]
                .held
                .as_ref()
                .is_some_and(|h| now - h.time > JOINT_SPAN)
            {
                let h = self.per[k].held.take().unwrap();
                self.solve(&[h], out);
            }
        }
    }

    fn solve(&mut self, samples: &[Sample], out: &mut Vec<TrackedPose>) {
        let obs: Vec<Observation> = samples.iter().flat_map(|s| s.obs.iter().copied()).collect();
        let time = samples.iter().map(|s| s.time).sum::<f64>() / samples.len() as f64;
        let recent =
            |p: &Option<(f64, BToW)>| p.filter(|(t, _)| (time - t).abs() < WARM_START).map(|(_, p)| p);
        let start = if samples.len() == 1 {
            recent(&self.last_per[samples[0].station]).or_else(|| recent(&self.last))
        } else {
            recent(&self.last)
        }
        .or_else(|| {
            samples
                .iter()
                .find_map(|s| closed_form_pose(&self.object, &self.stations, s.station, &obs))
        });
        let Some(start) = start else {
            self.stats.unsolved += 1;
            return;
        };
        let options = match self.fixed_sigma {
            Some(_) => self.options,
            None => JointOptions {
                sigma: samples
                    .iter()
                    .map(|s| self.noise[s.station].sigma().unwrap_or(self.options.sigma))
                    .fold(0.0, f64::max),
                ..self.options
            },
        };
        let Ok(sol) = joint_pose(&self.object, &self.stations, &obs, &start, &options) else {
            self.stats.unsolved += 1;
            return;
        };
        let mut rejected = vec![false; obs.len()];
        for &i in &sol.rejected {
            rejected[i] = true;
        }
        // Post-fit residuals, not scaled up for the six degrees of freedom the pose took: the
        // σ sets the Huber knee, and a larger one let the real tracker's sensor that is
        // 0.3 mrad off in θ back in (static σ 0.65 mm instead of 0.54).
        for (o, &r) in obs.iter().zip(&rejected) {
            if r {
                self.stats.gated(o.station, o.sensor, o.axis.index());
            } else if let Some(p) = predict_angle(
                &self.stations[o.station],
                &sol.pose,
                &self.object[o.sensor],
                o.axis,
            ) {
                self.stats.used(o.station, o.sensor, o.axis.index(), o.angle - p);
                self.noise[o.station].push(o.angle - p);
            }
        }
        self.last = Some((time, sol.pose));
        if samples.len() == 1 {
            self.last_per[samples[0].station] = Some((time, sol.pose));
        }
        let mut stations: Vec<usize> = samples.iter().map(|s| s.station).collect();
        stations.sort_unstable();
        out.push(TrackedPose {
            time,
            pose: sol.pose,
            covariance: sol.covariance,
            stations,
            sensors: sol.used,
            rms: sol.rms,
        });
    }
}

fn sample_time(s: &Option<Sample>) -> f64 {
    s.as_ref().map_or(f64::NEG_INFINITY, |s| s.time)
}

/// One sample from a θ window, the φ window after it and (to interpolate θ) the station's next
/// θ window; `None` with fewer than four sensors seen on both axes.
fn pair(theta: &Win, phi: &Win, next: Option<&Win>) -> Option<Sample> {
    let mut obs = Vec::with_capacity(2 * phi.obs.len());
    let mut times = 0.0;
    let mut n = 0;
    for p in &phi.obs {
        let Some(t) = theta.obs.iter().find(|o| o.sensor == p.sensor) else {
            continue;
        };
        let mut th = *t;
        if let Some(t2) = next.and_then(|w| w.obs.iter().find(|o| o.sensor == p.sensor)) {
            if t2.time > t.time {
                let f = (p.time - t.time) / (t2.time - t.time);
                th.angle = t.angle + (t2.angle - t.angle) * f;
                th.time = p.time;
            }
        }
        obs.push(th);
        obs.push(*p);
        times += p.time;
        n += 1;
    }
    (n >= super::object::MIN_SENSORS).then(|| Sample {
        time: times / n as f64,
        station: phi.obs[0].station,
        obs,
    })
}
