//! One run: the world in motion → light on the gateware's pins, with the truth of every sync
//! flash and sweep hit.
//!
//! Per window of the master's clock: every station flashes (its code carries the axis bit, an
//! OOTX data bit and the skip bit of the station that does not sweep), each sensor that
//! catches a flash sees a sync pulse (`crate::light`: weakly lit sensors rise late or miss it),
//! and the sweeping station's rotor crosses each sensor it faces. Windows follow the real
//! sequence A-axis0, A-axis1, B-axis0, B-axis1 (A-axis0, A-axis1 with one station). A
//! station's flashes and its sweeps move together (`crate::rotor`).

use lighthouse_geometry::frames::{Point, C};
use lighthouse_lh1::{sweep_time, Axis, Slot, SyncCode, FIELD_OF_VIEW};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::body::Body;
use crate::bytes::PinPulse;
use crate::light;
use crate::motion::Motion;
use crate::rng::{normal, stream, Stream};
use crate::rotor::Timing;
use crate::scene::Scene;
use crate::station::Station;

/// Speed of light, m/s: flashes and sweeps reach each sensor a few ns late.
const LIGHT_SPEED: f64 = 299_792_458.0;
/// Sync flashes light the front of the station this far off its axis (per axis).
const FLASH_FIELD: f64 = 70.0 * std::f64::consts::PI / 180.0;
/// First flash no earlier than this after gateware reset (the STATUS frame at reset goes first).
const LEAD_IN: f64 = 1e-3;

/// A sweep hit as it happened.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Hit {
    /// Window index of the run (0 = the first window with a flash).
    pub window: usize,
    /// Index of the station that swept (0, the master, flashes first: slot 0).
    pub station: usize,
    pub axis: Axis,
    pub channel: u8,
    /// World time (s from gateware reset, in the base station's clock) at which the light
    /// plane crossed the sensor's optical centre.
    pub time: f64,
    /// World time of the sweeping station's flash that opened the window.
    pub sync_time: f64,
    /// Ideal angles [θ, φ] of the optical centre in frame C at `time`: the truth before the
    /// factory calibration.
    pub ideal: [f64; 2],
    /// `Fcal::distort(ideal)` on this axis: the truth after the factory calibration.
    pub distorted: f64,
    /// The sensor's constant bias from this station on this axis (`sensors.bias`).
    pub bias: f64,
    /// This window's common-mode sweep jitter against its flash (`sweep_jitter`), radians.
    pub jitter: f64,
    /// The angle a perfect decoder reads: `distorted + bias + jitter`.
    pub angle: f64,
    /// Optical centre in frame C at `time`.
    pub position_c: Point<C>,
}

impl Hit {
    /// The slot of the station that swept.
    pub fn slot(&self) -> Slot {
        if self.station == 0 {
            Slot::First
        } else {
            Slot::Second
        }
    }
}

/// The state of the world in one window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowTruth {
    pub index: usize,
    /// World time of the master's flash.
    pub time: f64,
    /// The station that sweeps in this window and its axis.
    pub station: usize,
    pub axis: Axis,
    /// The code each station flashed (index = station).
    pub codes: Vec<SyncCode>,
    /// World time at which each station flashed (index = station; wander included).
    pub flash_times: Vec<f64>,
    /// How many sensors caught each station's flash (0: the flash is lost to the recording).
    pub caught: Vec<usize>,
    /// The sweep's common-mode angle against its own flash, radians.
    pub sweep_jitter: f64,
    /// Heading of the frame at mid-window (radians; 0 for a free object).
    pub heading: f64,
    /// At mid-window, in the master station's frame C: the true swivel point (leg tip), or a
    /// free object's origin.
    pub swivel_c: Point<C>,
}

/// World time → the recording's time, as a decoder reads it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TimeBase {
    pub clock_hz: f64,
    /// Gateware tick = world time × (1 + clock_ppm·1e-6) × clock_hz.
    pub clock_ppm: f64,
    /// Tick of the recording's first frame (a decoder's time zero), once the bytes are made.
    pub origin: u64,
}

impl TimeBase {
    /// The gateware tick (real-valued) at world time `t`.
    pub fn tick(&self, t: f64) -> f64 {
        t * (1.0 + self.clock_ppm * 1e-6) * self.clock_hz
    }

    /// Seconds from the recording's first frame, in the gateware's clock (the decoder's times).
    pub fn seconds(&self, t: f64) -> f64 {
        (self.tick(t) - self.origin as f64) / self.clock_hz
    }
}

/// Everything one run produced before the gateware.
#[derive(Clone, Debug)]
pub struct Run {
    /// The leg swivelled about, or a free path's name.
    pub leg: String,
    /// File name of the recording.
    pub file: String,
    /// Sorted by (start, channel); the pulses of one channel never overlap.
    pub pulses: Vec<PinPulse>,
    pub hits: Vec<Hit>,
    pub windows: Vec<WindowTruth>,
    /// Length of the recording, world seconds.
    pub duration: f64,
    /// Gateware tick at which the recording ends.
    pub until: u64,
    /// The anchor (centre of the swivel; the swivel point itself unless the cap has play) in
    /// the master station's frame C; `None` for a free object.
    pub anchor_c: Option<Point<C>>,
    pub motion: Motion,
    pub time_base: TimeBase,
}

/// Moves the end of a recording out of the STATUS frame that leaves after each rollover of the
/// low 23 tick bits (18 bytes, 180 µs at 1 Mbaud; 20 ms covers 9,600 baud), so that the
/// recording never ends in the middle of a frame.
fn clear_of_status(until: u64) -> u64 {
    const GUARD: u64 = 1_000_000;
    let period = 1u64 << lighthouse_wire::STATUS_PERIOD_BITS;
    let r = until % period;
    if r < GUARD {
        until + GUARD - r
    } else {
        until
    }
}

/// The fixed parts of the world a run moves in.
pub struct World<'a> {
    pub scene: &'a Scene,
    pub body: &'a Body,
    pub stations: &'a [Station],
}

/// One run to make.
pub struct RunSpec {
    /// The leg or the free path's name.
    pub label: String,
    pub file: String,
    /// Index of the run in the experiment (selects its random streams).
    pub index: usize,
    pub motion: Motion,
    /// The recording's length; `None` for the motion's natural length.
    pub duration: Option<f64>,
    pub seed: u64,
}

/// A sensor's view of one station's flash.
struct Lit {
    sensor: usize,
    arrive: f64,
    length: f64,
    light: f64,
}

impl World<'_> {
    fn time_base(&self) -> TimeBase {
        let g = &self.scene.gateware;
        TimeBase {
            clock_hz: g.clock_hz as f64,
            clock_ppm: g.clock_ppm,
            origin: 0,
        }
    }

    /// Simulates one run.
    pub fn run(&self, spec: RunSpec) -> Run {
        let scene = self.scene;
        let RunSpec {
            label,
            file,
            index: run,
            motion,
            duration,
            seed,
        } = spec;
        let duration = duration.unwrap_or(motion.natural_duration());
        let mut timing = stream(seed, Stream::Timing, run);
        let mut jitter = stream(seed, Stream::Jitter, run);
        let mut lights = stream(seed, Stream::Light, run);
        let mut rotor = stream(seed, Stream::Rotor, run);
        let n_st = self.stations.len();
        let master = &self.stations[0];
        let w = master.window;
        let first_flash = LEAD_IN + timing.gen_range(0.0..1.0) * w;
        let sequence0: usize = timing.gen_range(0..2 * n_st);
        let ootx0: Vec<usize> = self
            .stations
            .iter()
            .map(|s| timing.gen_range(0..s.ootx_bits.len()))
            .collect();
        // Each station's two rotors wander, together and each on its own; a window's flash is
        // timed by the rotor that sweeps next (the axis it announces).
        let timing_of: Vec<Timing> = scene
            .stations
            .iter()
            .map(|s| Timing::draw(s, &mut rotor))
            .collect();
        // The last window must end, and its pulses leave the link, before the recording ends:
        // 5 ms, or twice the time to send one window's frames at the scene's baud rate.
        let frames = self.body.sensors.len() * (n_st + 1) + 1;
        let tail = (2.0 * (frames * lighthouse_wire::STATUS_WIRE_LEN * 10) as f64
            / scene.gateware.baud as f64)
            .max(5e-3);
        let tail = tail + timing_of.iter().map(Timing::bound).fold(0.0, f64::max);
        let n_windows = if duration > first_flash + w + tail {
            ((duration - tail - first_flash) / w).floor() as usize
        } else {
            0
        };
        let mut per_channel: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 256];
        let mut hits = Vec::with_capacity(n_windows * self.body.sensors.len());
        let mut windows = Vec::with_capacity(n_windows);
        let optics = &scene.sensors;
        let flash_light = light::Flash { optics };
        let cone = optics.cone_half_angle_deg.to_radians().cos();
        let sigma = optics.edge_jitter;
        let edge = |rng: &mut ChaCha8Rng| if sigma > 0.0 { sigma * normal(rng) } else { 0.0 };
        let chance = |p: f64, rng: &mut ChaCha8Rng| p > 0.0 && rng.gen::<f64>() < p;
        let mut lit: Vec<Lit> = Vec::with_capacity(self.body.sensors.len());
        for k in 0..n_windows {
            let t_master = first_flash + k as f64 * w;
            let seq = sequence0 + k;
            // A-axis0, A-axis1, B-axis0, B-axis1: each station sweeps both axes in turn.
            let sweeping = (seq / 2) % n_st;
            let axis = Axis::from_bit(seq % 2 == 1);
            let window_lost = chance(optics.window_loss, &mut lights);
            let mut codes = Vec::with_capacity(n_st);
            let mut flash_times = Vec::with_capacity(n_st);
            let mut caught = Vec::with_capacity(n_st);
            for (si, st) in self.stations.iter().enumerate() {
                let bits = &st.ootx_bits;
                let code = SyncCode {
                    axis,
                    data: bits[(ootx0[si] + k) % bits.len()],
                    skip: si != sweeping,
                };
                codes.push(code);
                let t_flash = t_master + st.delay + timing_of[si].offset(axis.index(), t_master);
                flash_times.push(t_flash);
                let lost = chance(scene.stations[si].flash_loss, &mut lights) || window_lost;
                let pose = motion.pose(t_flash);
                lit.clear();
                for (i, s) in self.body.sensors.iter().enumerate() {
                    let p_c = st.to_c(&pose.point(&s.position));
                    let n_c = st.dir_to_c(&(pose.rotation() * s.normal));
                    let d = p_c.norm();
                    let cos_incidence = -n_c.dot(&p_c) / d;
                    let facing = cos_incidence >= cone;
                    let in_field = p_c.z > 0.0
                        && p_c.x.atan2(p_c.z).abs() <= FLASH_FIELD
                        && p_c.y.atan2(p_c.z).abs() <= FLASH_FIELD;
                    if !(facing && in_field) || lost {
                        continue;
                    }
                    let received = flash_light.received(light::level(cos_incidence, d), &mut lights);
                    if !flash_light.triggers(received) {
                        continue;
                    }
                    lit.push(Lit {
                        sensor: i,
                        arrive: t_flash + d / LIGHT_SPEED,
                        length: code.nominal_length_s()
                            + (optics.sync_stretch_1m / (d * d)).min(optics.sync_stretch_max),
                        light: received,
                    });
                }
                // The best-lit sensor that caught the flash rises at its start.
                let best = lit.iter().map(|l| l.light).fold(0.0, f64::max);
                let mut n_caught = 0;
                for l in &lit {
                    let Some(delay) = flash_light.rise_delay(l.light, best, l.length) else {
                        continue;
                    };
                    let rise = l.arrive + delay + edge(&mut jitter);
                    let fall = l.arrive + l.length + edge(&mut jitter);
                    per_channel[self.body.sensors[l.sensor].channel as usize].push((rise, fall));
                    n_caught += 1;
                }
                caught.push(n_caught);
            }
            // The sweep of the station whose skip bit is clear, timed from its own flash.
            let st = &self.stations[sweeping];
            let st_spec = &scene.stations[sweeping];
            let t_sync = flash_times[sweeping];
            // The rotor runs slow by the rate of its wander: its flashes' spacing says so.
            let rotor_timing = &timing_of[sweeping];
            let period = if rotor_timing.is_none(axis.index()) {
                st.window
            } else {
                st.window * (1.0 + rotor_timing.rate(axis.index(), t_sync))
            };
            let common = if st_spec.sweep_jitter > 0.0 {
                st_spec.sweep_jitter * normal(&mut rotor)
            } else {
                0.0
            };
            let fcal = st.info.fcal;
            for s in &self.body.sensors {
                let bias = optics
                    .bias
                    .iter()
                    .find(|b| b.channel == s.channel && b.station == sweeping)
                    .map_or(0.0, |b| b.angle[axis.index()]);
                // The plane crosses the sensor when the rotor angle equals the angle the
                // sensor reads (distorted, biased, jittered) at that very instant: a fixed
                // point, contracting by the ratio of the sensor's angular speed to the rotor's
                // (~1e-3).
                let mut t = t_sync + w / 2.0;
                let mut geo = None;
                for _ in 0..6 {
                    let pose = motion.pose(t);
                    let p_c = st.to_c(&pose.point(&s.position));
                    let ideal = [p_c.x.atan2(p_c.z), p_c.y.atan2(p_c.z)];
                    let distorted = fcal.distort(ideal)[axis.index()];
                    let read = distorted + bias + common;
                    let t_new = t_sync + sweep_time(read, period);
                    let done = (t_new - t).abs() < 1e-13;
                    t = t_new;
                    geo = Some((pose, p_c, ideal, distorted, read));
                    if done {
                        break;
                    }
                }
                let (pose, p_c, ideal, distorted, read) = geo.expect("at least one iteration");
                let n_c = st.dir_to_c(&(pose.rotation() * s.normal));
                let d = p_c.norm();
                let facing = -n_c.dot(&p_c) / d >= cone;
                let in_field =
                    p_c.z > 0.0 && ideal[0].abs() <= FIELD_OF_VIEW && ideal[1].abs() <= FIELD_OF_VIEW;
                if !(facing && in_field) {
                    continue;
                }
                let width = (optics.sweep_width_1m * d.powf(-optics.sweep_width_exponent))
                    .clamp(optics.sweep_width_min, optics.sweep_width_max);
                let centre = t + d / LIGHT_SPEED;
                let rise = centre - width / 2.0 + edge(&mut jitter);
                let fall = centre + width / 2.0 + edge(&mut jitter);
                per_channel[s.channel as usize].push((rise, fall));
                hits.push(Hit {
                    window: k,
                    station: sweeping,
                    axis,
                    channel: s.channel,
                    time: t,
                    sync_time: t_sync,
                    ideal,
                    distorted,
                    bias,
                    jitter: common,
                    angle: read,
                    position_c: p_c.into(),
                });
            }
            let t_mid = t_master + w / 2.0;
            let heading = motion.heading(t_mid);
            let swivel_c = master.to_c(&motion.pose(t_mid).centre());
            windows.push(WindowTruth {
                index: k,
                time: flash_times[0],
                station: sweeping,
                axis,
                codes,
                flash_times,
                caught,
                sweep_jitter: common,
                heading,
                swivel_c: swivel_c.into(),
            });
        }
        let anchor_c = match &motion {
            Motion::Swivel(m) => Some(master.to_c(&m.anchor).into()),
            Motion::Free(_) => None,
        };
        let time_base = self.time_base();
        let until = clear_of_status(time_base.tick(duration).floor() as u64);
        let pulses = crate::pins::apply(
            &scene.faults,
            self.to_pins(&time_base, per_channel),
            |t| time_base.tick(t).ceil().max(0.0) as u64,
            until,
        );
        Run {
            leg: label,
            file,
            pulses,
            hits,
            windows,
            duration,
            until,
            anchor_c,
            motion,
            time_base,
        }
    }

    /// Light intervals in world seconds → pin intervals in ticks. The input is sampled at
    /// every clock edge `k` (time `k / f`), so light from `rise` to `fall` is seen on edges
    /// `ceil(f·rise) … ceil(f·fall) − 1`. Overlapping light on one input merges, as it would on
    /// the pin.
    fn to_pins(&self, tb: &TimeBase, per_channel: Vec<Vec<(f64, f64)>>) -> Vec<PinPulse> {
        let mut out = Vec::new();
        for (ch, mut v) in per_channel.into_iter().enumerate() {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut cur: Option<PinPulse> = None;
            for (rise, fall) in v {
                let start = tb.tick(rise).ceil().max(0.0) as u64;
                let end = tb.tick(fall).ceil().max(0.0) as u64;
                if end <= start {
                    continue;
                }
                match &mut cur {
                    Some(c) if start <= c.end => c.end = c.end.max(end),
                    _ => {
                        if let Some(c) = cur.take() {
                            out.push(c);
                        }
                        cur = Some(PinPulse {
                            channel: ch as u8,
                            start,
                            end,
                        });
                    }
                }
            }
            out.extend(cur);
        }
        out.sort_by_key(|p| (p.start, p.channel));
        out
    }
}
