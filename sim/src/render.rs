//! One swivel run: the world in motion → light on the gateware's pins, with the truth of
//! every sync flash and sweep hit.

use lighthouse_lh1::{sweep_time, Axis, SyncCode, FIELD_OF_VIEW};
use nalgebra::{Rotation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::body::Body;
use crate::bytes::PinPulse;
use crate::motion::Motion;
use crate::rng::{normal, stream, Stream};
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
    pub station: usize,
    pub axis: Axis,
    pub channel: u8,
    /// World time (s from gateware reset, in the base station's clock) at which the light
    /// plane crossed the sensor's optical centre.
    pub time: f64,
    /// World time of the sweeping station's flash that opened the window.
    pub sync_time: f64,
    /// Ideal angles [θ, φ] of the optical centre in frame C at `time`.
    pub ideal: [f64; 2],
    /// The angle the rotor really swept to (`Fcal::distort` of `ideal`, this axis): what a
    /// perfect decoder reads before factory-calibration correction.
    pub angle: f64,
    /// Optical centre in frame C at `time`.
    pub position_c: [f64; 3],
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
    /// Heading of the frame at mid-window (radians).
    pub heading: f64,
    /// The true swivel point (leg tip) in the master station's frame C at mid-window.
    pub swivel_c: [f64; 3],
}

/// Everything one run produced before the gateware.
#[derive(Clone, Debug)]
pub struct Run {
    pub leg: String,
    /// Sorted by (start, channel); the pulses of one channel never overlap.
    pub pulses: Vec<PinPulse>,
    pub hits: Vec<Hit>,
    pub windows: Vec<WindowTruth>,
    /// Length of the recording, world seconds.
    pub duration: f64,
    /// Gateware tick at which the recording ends.
    pub until: u64,
    /// The anchor (centre of the swivel; the swivel point itself unless the cap has play) in
    /// the master station's frame C.
    pub anchor_c: [f64; 3],
    pub motion: Motion,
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

/// Pose of the frame in the table frame at one instant: `p_W = anchor + R (p_B − leg)`.
struct Pose {
    rotation: Rotation3<f64>,
    anchor: Vector3<f64>,
    leg: Vector3<f64>,
}

impl Pose {
    fn point(&self, p_b: &Vector3<f64>) -> Vector3<f64> {
        self.anchor + self.rotation * (p_b - self.leg)
    }
}

impl World<'_> {
    fn pose(&self, motion: &Motion, leg: &Vector3<f64>, t: f64) -> Pose {
        let psi = motion.heading(t);
        let sw = &self.scene.swivel;
        let (s, c) = psi.sin_cos();
        let anchor = Vector3::from(sw.anchor) + Vector3::new(c, s, 0.0) * sw.anchor_play;
        Pose {
            rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), psi) * self.body.tilt,
            anchor,
            leg: *leg,
        }
    }

    /// World time → gateware tick (real-valued).
    fn tick(&self, t: f64) -> f64 {
        let g = &self.scene.gateware;
        t * (1.0 + g.clock_ppm * 1e-6) * g.clock_hz as f64
    }

    /// Simulates the run about leg `leg_name` (the `run`-th run of the experiment).
    ///
    /// `duration`: the recording length; `None` for the motion's natural length.
    pub fn run(&self, leg_name: &str, run: usize, turns: u32, duration: Option<f64>, seed: u64) -> Run {
        let scene = self.scene;
        let leg = self
            .body
            .leg(leg_name)
            .expect("validated scene: swivel legs exist")
            .position;
        let motion = Motion::draw(&scene.swivel, turns, &mut stream(seed, Stream::Motion, run));
        let duration = duration.unwrap_or(motion.natural_duration);
        let mut timing = stream(seed, Stream::Timing, run);
        let mut jitter = stream(seed, Stream::Jitter, run);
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
        // The last window must end, and its pulses leave the link, before the recording ends:
        // 5 ms, or twice the time to send one window's frames at the scene's baud rate.
        let frames = self.body.sensors.len() * (n_st + 1) + 1;
        let tail = (2.0 * (frames * lighthouse_wire::STATUS_WIRE_LEN * 10) as f64
            / scene.gateware.baud as f64)
            .max(5e-3);
        let n_windows = if duration > first_flash + w + tail {
            ((duration - tail - first_flash) / w).floor() as usize
        } else {
            0
        };
        let mut per_channel: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 256];
        let mut hits = Vec::with_capacity(n_windows * self.body.sensors.len());
        let mut windows = Vec::with_capacity(n_windows);
        let optics = &scene.sensors;
        let cone = optics.cone_half_angle_deg.to_radians().cos();
        let sigma = optics.edge_jitter;
        let edge = |rng: &mut ChaCha8Rng| if sigma > 0.0 { sigma * normal(rng) } else { 0.0 };
        for k in 0..n_windows {
            let t_master = first_flash + k as f64 * w;
            let seq = sequence0 + k;
            let sweeping = seq % n_st;
            let axis = Axis::from_bit((seq / n_st) % 2 == 1);
            let mut codes = Vec::with_capacity(n_st);
            for (si, st) in self.stations.iter().enumerate() {
                let bits = &st.ootx_bits;
                let code = SyncCode {
                    axis,
                    data: bits[(ootx0[si] + k) % bits.len()],
                    skip: si != sweeping,
                };
                codes.push(code);
                let t_flash = t_master + st.delay;
                let pose = self.pose(&motion, &leg, t_flash);
                for s in &self.body.sensors {
                    let p_c = st.to_c(&pose.point(&s.position));
                    let n_c = st.dir_to_c(&(pose.rotation * s.normal));
                    let d = p_c.norm();
                    let facing = -n_c.dot(&p_c) / d >= cone;
                    let in_field = p_c.z > 0.0
                        && p_c.x.atan2(p_c.z).abs() <= FLASH_FIELD
                        && p_c.y.atan2(p_c.z).abs() <= FLASH_FIELD;
                    if !(facing && in_field) {
                        continue;
                    }
                    let arrive = t_flash + d / LIGHT_SPEED;
                    let length = code.nominal_length_s()
                        + (optics.sync_stretch_1m / (d * d)).min(optics.sync_stretch_max);
                    let rise = arrive + edge(&mut jitter);
                    let fall = arrive + length + edge(&mut jitter);
                    per_channel[s.channel as usize].push((rise, fall));
                }
            }
            // The sweep of the station whose skip bit is clear.
            let st = &self.stations[sweeping];
            let t_sync = t_master + st.delay;
            let fcal = st.info.fcal;
            for s in &self.body.sensors {
                // The plane crosses the sensor when the rotor angle equals the sensor's
                // (distorted) angle at that very instant: a fixed point, contracting by the
                // ratio of the sensor's angular speed to the rotor's (~1e-3).
                let mut t = t_sync + w / 2.0;
                let mut geo = None;
                for _ in 0..6 {
                    let pose = self.pose(&motion, &leg, t);
                    let p_c = st.to_c(&pose.point(&s.position));
                    let ideal = [p_c.x.atan2(p_c.z), p_c.y.atan2(p_c.z)];
                    let swept = fcal.distort(ideal)[axis.index()];
                    let t_new = t_sync + sweep_time(swept, st.window);
                    let done = (t_new - t).abs() < 1e-13;
                    t = t_new;
                    geo = Some((pose, p_c, ideal, swept));
                    if done {
                        break;
                    }
                }
                let (pose, p_c, ideal, swept) = geo.expect("at least one iteration");
                let n_c = st.dir_to_c(&(pose.rotation * s.normal));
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
                    angle: swept,
                    position_c: p_c.into(),
                });
            }
            let t_mid = t_master + w / 2.0;
            let heading = motion.heading(t_mid);
            let swivel_c = master.to_c(&self.pose(&motion, &leg, t_mid).anchor);
            windows.push(WindowTruth {
                index: k,
                time: t_master,
                station: sweeping,
                axis,
                codes,
                heading,
                swivel_c: swivel_c.into(),
            });
        }
        let anchor_c = master.to_c(&Vector3::from(scene.swivel.anchor));
        let pulses = self.to_pins(per_channel);
        Run {
            leg: leg_name.to_string(),
            pulses,
            hits,
            windows,
            duration,
            until: clear_of_status(self.tick(duration).floor() as u64),
            anchor_c: anchor_c.into(),
            motion,
        }
    }

    /// Light intervals in world seconds → pin intervals in ticks. The input is sampled at
    /// every clock edge `k` (time `k / f`), so light from `rise` to `fall` is seen on edges
    /// `ceil(f·rise) … ceil(f·fall) − 1`. Overlapping light on one input merges, as it would on
    /// the pin.
    fn to_pins(&self, per_channel: Vec<Vec<(f64, f64)>>) -> Vec<PinPulse> {
        let mut out = Vec::new();
        for (ch, mut v) in per_channel.into_iter().enumerate() {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut cur: Option<PinPulse> = None;
            for (rise, fall) in v {
                let start = self.tick(rise).ceil().max(0.0) as u64;
                let end = self.tick(fall).ceil().max(0.0) as u64;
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
