//! Scene files: everything the simulator needs to know about one experiment, in TOML.
//!
//! A scene is the *truth* a user never sees: the design of the frame plus how it came out of
//! the workshop, where the base station stands, how the hand pushes the frame. Every section
//! but `[frame]` has defaults, so a scene can be as short as a frame description. Unknown keys
//! are refused everywhere (a typo would otherwise silently leave a default in force), and every
//! error names its line and key path (`lighthouse_toml`).
//!
//! Schema (lengths in metres, times in seconds, angles in degrees where the key says `_deg`):
//!
//! ```toml
//! name = "paper"                      # free text
//! seed = 1                            # default seed (the --seed flag overrides it)
//!
//! [frame]                             # the design, as the user's frame file will show it
//! name = "paper frame"
//! [[frame.sensor]]
//! channel = 0
//! name = "s1"                         # optional
//! position = [0.0415, 0.0415, 0.035]  # design position in frame B
//! normal = [0.0, 0.0, 1.0]            # optional, frame B, default +z
//! [[frame.leg]]
//! name = "l1"
//! position = [0.0, 0.0, 0.0]          # design swivel point (z = 0)
//!
//! [manufacturing]                     # how the real frame differs from the design
//! sensor_sigma = 0.001                # RMS error of each sensor's x and y
//! sensor_height_sigma = 0.0           # RMS error of each sensor's z (unequal heights)
//! leg_sigma = 0.001                   # RMS error of each leg's x and y
//! tilt_deg = 0.0                      # legs of unequal length: tips on a plane this far off B's xy plane
//! optical_depth = 0.0                 # optical centre this far below the design point, along the normal
//!
//! [sensors]                           # optics shared by all sensors
//! cone_half_angle_deg = 80.0          # not seen when the station is farther off the normal
//! sweep_width_1m = 5e-6               # sweep-pulse width at 1 m …
//! sweep_width_exponent = 1.0          # … scaled by (1 m / d)^exponent
//! sweep_width_min = 1.5e-6
//! sweep_width_max = 40e-6
//! sync_stretch_1m = 1e-6              # sync pulses end this much late at 1 m, scaled by (1 m / d)^2 …
//! sync_stretch_max = 4e-6             # … up to this (half a code step is 5.2 µs)
//! edge_jitter = 0.0                   # RMS Gaussian jitter of every edge
//! # Real light (see "Real light" below; every default leaves it out):
//! light_noise = 0.0                   # flicker of each sensor's light in each flash, decades RMS
//! sync_threshold = 0.0                # light L below which a sensor misses a flash (1: facing a station at 1 m)
//! sync_rise_time = 0.0                # τ: a sensor lit at L triggers −τ·ln(1 − threshold/L) into the flash
//! sync_rise_max = 62.5e-6             # a sensor that would rise later than this after the best-lit one misses it
//! window_loss = 0.0                   # probability that no sensor sees any flash of a window
//! [[sensors.bias]]                    # a sensor whose angles are off, seen from one station (optional)
//! channel = 2
//! station = 1                         # index into [[station]]
//! angle = [0.8e-3, -0.6e-3]           # added to the swept angle [θ, φ], radians
//!
//! [[station]]                         # one or two base stations; the first is the master
//! id = 0x12345678                     # OOTX id (optional: drawn from the seed)
//! fw_version = 436
//! hw_version = 9
//! height = 0.5                        # above the table top
//! distance = 0.85                     # horizontal distance from the anchor
//! azimuth_deg = -90.0                 # direction anchor → station in the table frame
//! look_at = [0.0, 0.0, 0.0]           # table point the front face aims at (default: anchor)
//! roll_deg = 0.0                      # rotation about the viewing axis
//! clock_ppm = 0.0                     # rotor clock error (master only; a slave follows the master)
//! sync_delay = 416.7e-6               # flash delay after the master's (slaves only; default 20,000 ticks at 48 MHz)
//! flash_loss = 0.0                    # probability that no sensor sees this station's flash in a window
//! phase_wander = 0.0                  # RMS slow wander of the flash train (and its sweeps), both rotors together, s …
//! phase_wander_period = 10.0          # … over periods of about this long, seconds
//! rotor_wander = 0.0                  # RMS wander of each rotor on its own (the flashes it times, its sweeps), s …
//! rotor_wander_period = 1.5           # … over periods of about this long, seconds
//! sweep_jitter = 0.0                  # RMS common-mode angle of each window's sweep against its flash, radians
//! [station.fcal]                      # lighthouse_lh1::Fcal, radians; optional
//! phase = [0.0, 0.0]
//!
//! [swivel]                            # a swivel experiment (the default); not with [free]
//! legs = ["l1", "l2"]                 # legs to swivel about, one recording each (default: all)
//! anchor = [0.0, 0.0, 0.0]            # the washer in the table frame (table top z = 0)
//! turns = 10                          # full turns per leg, alternately forth and back
//! seconds_per_turn = 16.7
//! turn_time_variation = 0.1           # each turn's duration varies by up to ±10 %
//! speed_variation = 0.2               # hand-speed modulation within a turn (0 … 0.9)
//! ramp = 0.15                         # fraction of a turn spent speeding up (and slowing down)
//! rest = 0.5                          # still time before the first and after the last turn
//! initial_heading_deg = 0.0           # optional: drawn from the seed per run
//! anchor_play = 0.0                   # eccentricity of the cap in the washer
//!
//! [free]                              # instead of [swivel]: a free object on a smooth random path
//! name = "wand"                       # the recording is DIR/<name>.lhs
//! duration = 30.0                     # seconds
//! center = [0.0, 0.0, 1.0]            # mean position of frame B's origin in W
//! face = [2.0, 0.0, 2.0]              # W point B's +z faces on average (default: the stations' mean)
//! speed = 0.5                         # RMS speed of B's origin over the recording, m/s
//! angular_rate_deg = 90.0             # RMS angular rate of B, degrees/s
//! periods = [2.0, 8.0]                # periods of the position harmonics, drawn in this range, s
//! turn_periods = [1.0, 4.0]           # periods of the attitude harmonics, s
//! harmonics = 4                       # sinusoids per coordinate
//! truth_rate = 1000.0                 # rows per second of truth.csv
//!
//! [measurement]                       # the user's hand measurements of leg distances
//! distance_sigma = 0.0002
//! distance_resolution = 1e-5
//!
//! [gateware]
//! clock_hz = 50000000                 # the DE0-Nano's; real trackers count at 48000000
//! clock_ppm = 30.0                    # gateware crystal error (tick = t·(1 + ppm·1e-6)·clock_hz)
//! sensors = 4                         # inputs of the build (default: highest channel + 1)
//! baud = 1000000
//! active_high = false
//! glitch_ticks = 3
//! fifo_depth_log2 = 8
//!
//! [[fault]]                           # an input's fault (optional, any number; `pins`)
//! channels = [2]                      # gateware inputs, sensors of the frame or not
//! kind = "dark"                       # "dark" (dead), "lit" (stuck lit) or "inverted"
//! from = 0.0                          # world seconds from reset at which it begins
//! ```
//!
//! With `[free]`, the frame needs no legs (`[[frame.leg]]` may be left out) and the stations
//! are placed about `free.center` instead of the swivel anchor: `height` above it, `distance`
//! horizontally from it, aiming at it unless `look_at` says otherwise.
//!
//! **Real light.** A real recording (`data/real/libsurvive-lh1`, `shared/spec/lighthouse-v1.md`)
//! differs from the ideal signal in ways a decoder must survive; the keys marked above make
//! them, and every default leaves them out, so the scenes written before them give the same
//! bytes. A sensor's light in a flash is `L = cos(incidence)·(1 m / d)²·10^(light_noise·N(0,1))`
//! (1 facing a station at 1 m). The flash's light rises as `1 − exp(−t/τ)` and a sensor
//! triggers when it reaches `sync_threshold`, at `−τ·ln(1 − sync_threshold/L)`; one lit below
//! the threshold misses the flash (weak light: more often far from the station). The best-lit
//! sensor's rise is the flash start; the others rise later, up to `sync_rise_max` (real: up to
//! ~3,000 ticks at 48 MHz, 62 µs), while every fall stays where it was (real: within ~80
//! ticks), so late pulses are short and round to wrong codes. A sensor that would rise later
//! than `sync_rise_max`, or leave less than 1 µs of pulse, misses the flash; a flash nobody
//! catches is lost. Whole windows (`window_loss`) and single
//! stations' flashes (`flash_loss`) are lost besides. A window's flash is timed by the rotor
//! that sweeps next; each rotor's phase wanders smoothly (`rotor_wander`, each rotor on its
//! own, and `phase_wander`, both together; sums of sinusoids), its flashes and sweeps move with
//! it and its speed with the wander's rate; each window's sweep also jitters against its own
//! flash by `sweep_jitter` (the common-mode noise of a window).
//! `[[sensors.bias]]` makes one sensor's angles from one station off by a constant.

use lighthouse_geometry::frames::{Direction, Point, B, W};
use serde::{Deserialize, Serialize};

use crate::bytes;
use crate::error::SimError;

mod validate;

/// The shipped paper scene (seed paper, section 6).
pub const PAPER_TOML: &str = include_str!("../../scenes/paper.toml");
/// A frame twice as wide as the paper's.
pub const WIDE_TOML: &str = include_str!("../../scenes/wide.toml");
/// Six sensors, not all at one height.
pub const SIX_TOML: &str = include_str!("../../scenes/six.toml");
/// Two base stations in A/B mode with real light (windows A-axis0, A-axis1, B-axis0, B-axis1).
pub const TWO_STATIONS_TOML: &str = include_str!("../../scenes/two-stations.toml");
/// A hand-held object with eight sensors waved in front of two stations.
pub const WAND_TOML: &str = include_str!("../../scenes/wand.toml");

/// A whole scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default)]
    pub name: String,
    #[serde(default = "default_seed")]
    pub seed: u64,
    pub frame: FrameDesign,
    #[serde(default)]
    pub manufacturing: Manufacturing,
    #[serde(default)]
    pub sensors: SensorOptics,
    #[serde(rename = "station")]
    pub stations: Vec<StationSpec>,
    #[serde(default)]
    pub swivel: Swivel,
    /// A free object on a random path instead of a swivel experiment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free: Option<FreeSpec>,
    #[serde(default)]
    pub measurement: Measurement,
    #[serde(default)]
    pub gateware: GatewareSpec,
    /// Faults of the inputs (a dead, stuck or inverted sensor), for bring-up checks.
    #[serde(default, rename = "fault", skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<crate::pins::PinFault>,
}

fn default_seed() -> u64 {
    1
}

/// The frame as designed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameDesign {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(rename = "sensor")]
    pub sensors: Vec<SensorDesign>,
    /// Needed by swivel scenes only.
    #[serde(rename = "leg", default)]
    pub legs: Vec<LegDesign>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorDesign {
    pub channel: u8,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub position: Point<B>,
    #[serde(default = "Direction::z_axis")]
    pub normal: Direction<B>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegDesign {
    pub name: String,
    pub position: Point<B>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Manufacturing {
    pub sensor_sigma: f64,
    pub sensor_height_sigma: f64,
    pub leg_sigma: f64,
    pub tilt_deg: f64,
    pub optical_depth: f64,
}

impl Default for Manufacturing {
    fn default() -> Self {
        Manufacturing {
            sensor_sigma: 0.001,
            sensor_height_sigma: 0.0,
            leg_sigma: 0.001,
            tilt_deg: 0.0,
            optical_depth: 0.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorOptics {
    pub cone_half_angle_deg: f64,
    pub sweep_width_1m: f64,
    pub sweep_width_exponent: f64,
    pub sweep_width_min: f64,
    pub sweep_width_max: f64,
    pub sync_stretch_1m: f64,
    pub sync_stretch_max: f64,
    pub edge_jitter: f64,
    /// Flicker of each sensor's light in each flash, decades RMS.
    pub light_noise: f64,
    /// Light below which a sensor misses a flash (0: every sensor in view catches it).
    pub sync_threshold: f64,
    /// Rise time τ of a flash's light, seconds: a sensor lit at L triggers at
    /// `−τ·ln(1 − sync_threshold/L)` (0: every sensor at once).
    pub sync_rise_time: f64,
    /// A sensor that would rise later than this after the flash start misses the flash.
    pub sync_rise_max: f64,
    /// Probability that no sensor sees any flash of a window.
    pub window_loss: f64,
    /// Sensors whose angles from one station are off by a constant.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub bias: Vec<BiasSpec>,
}

/// A constant angle error of one sensor seen from one station (a damaged or shadowed sensor;
/// the real tracker's channel 9 is ~1 mrad off from one of its two stations).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BiasSpec {
    pub channel: u8,
    /// Index into the scene's `[[station]]` list.
    pub station: usize,
    /// Added to the swept angle, [θ, φ], radians.
    pub angle: [f64; 2],
}

impl Default for SensorOptics {
    fn default() -> Self {
        SensorOptics {
            cone_half_angle_deg: 80.0,
            sweep_width_1m: 5e-6,
            sweep_width_exponent: 1.0,
            sweep_width_min: 1.5e-6,
            sweep_width_max: 40e-6,
            sync_stretch_1m: 1e-6,
            sync_stretch_max: 4e-6,
            edge_jitter: 0.0,
            light_noise: 0.0,
            sync_threshold: 0.0,
            sync_rise_time: 0.0,
            sync_rise_max: 3000.0 / lighthouse_lh1::SYNC_CLOCK_HZ,
            window_loss: 0.0,
            bias: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u32>,
    #[serde(default = "default_fw")]
    pub fw_version: u16,
    #[serde(default = "default_hw")]
    pub hw_version: u8,
    pub height: f64,
    pub distance: f64,
    #[serde(default)]
    pub azimuth_deg: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub look_at: Option<Point<W>>,
    #[serde(default)]
    pub roll_deg: f64,
    #[serde(default)]
    pub clock_ppm: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sync_delay: Option<f64>,
    /// Probability that no sensor sees this station's flash in a window.
    #[serde(default)]
    pub flash_loss: f64,
    /// RMS slow wander of the flash train and its sweeps, seconds.
    #[serde(default)]
    pub phase_wander: f64,
    /// Typical period of the wander, seconds.
    #[serde(default = "default_wander_period")]
    pub phase_wander_period: f64,
    /// RMS slow wander of each rotor on its own (and of the flashes it times), seconds.
    #[serde(default)]
    pub rotor_wander: f64,
    /// Typical period of a rotor's own wander, seconds.
    #[serde(default = "default_rotor_wander_period")]
    pub rotor_wander_period: f64,
    /// RMS common-mode angle of each window's sweep against its own flash, radians.
    #[serde(default)]
    pub sweep_jitter: f64,
    #[serde(default)]
    pub fcal: FcalSpec,
}

fn default_wander_period() -> f64 {
    10.0
}

fn default_rotor_wander_period() -> f64 {
    1.5
}

fn default_fw() -> u16 {
    436
}
fn default_hw() -> u8 {
    9
}

/// The factory-calibration values of one station (radians), as [`lighthouse_lh1::Fcal`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FcalSpec {
    pub phase: [f32; 2],
    pub tilt: [f32; 2],
    pub curve: [f32; 2],
    pub gibphase: [f32; 2],
    pub gibmag: [f32; 2],
}

impl From<FcalSpec> for lighthouse_lh1::Fcal {
    fn from(f: FcalSpec) -> Self {
        lighthouse_lh1::Fcal {
            phase: f.phase,
            tilt: f.tilt,
            curve: f.curve,
            gibphase: f.gibphase,
            gibmag: f.gibmag,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Swivel {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub legs: Option<Vec<String>>,
    pub anchor: Point<W>,
    pub turns: u32,
    pub seconds_per_turn: f64,
    pub turn_time_variation: f64,
    pub speed_variation: f64,
    pub ramp: f64,
    pub rest: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_heading_deg: Option<f64>,
    pub anchor_play: f64,
}

impl Default for Swivel {
    fn default() -> Self {
        Swivel {
            legs: None,
            anchor: Point::origin(),
            turns: 10,
            seconds_per_turn: 16.7,
            turn_time_variation: 0.1,
            speed_variation: 0.2,
            ramp: 0.15,
            rest: 0.5,
            initial_heading_deg: None,
            anchor_play: 0.0,
        }
    }
}

/// A free object's path (`[free]`): see [`crate::motion::free`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FreeSpec {
    /// File stem of the recording.
    pub name: String,
    pub duration: f64,
    /// Mean position of frame B's origin in W.
    pub center: Point<W>,
    /// The W point B's +z faces on average (default: the stations' mean position).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub face: Option<Point<W>>,
    /// RMS speed of B's origin, m/s.
    pub speed: f64,
    /// RMS angular rate of B, degrees per second.
    pub angular_rate_deg: f64,
    /// Range of the periods of the position harmonics, seconds.
    pub periods: [f64; 2],
    /// Range of the periods of the attitude harmonics, seconds.
    pub turn_periods: [f64; 2],
    /// Sinusoids per coordinate.
    pub harmonics: usize,
    /// Rows per second of `truth.csv`.
    pub truth_rate: f64,
}

impl Default for FreeSpec {
    fn default() -> Self {
        FreeSpec {
            name: "free".into(),
            duration: 30.0,
            center: Point::new(0.0, 0.0, 1.0),
            face: None,
            speed: 0.5,
            angular_rate_deg: 90.0,
            periods: [2.0, 8.0],
            turn_periods: [1.0, 4.0],
            harmonics: 4,
            truth_rate: 1000.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Measurement {
    pub distance_sigma: f64,
    pub distance_resolution: f64,
}

impl Default for Measurement {
    fn default() -> Self {
        Measurement {
            distance_sigma: 0.0002,
            distance_resolution: 1e-5,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GatewareSpec {
    pub clock_hz: u32,
    pub clock_ppm: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensors: Option<usize>,
    pub baud: u32,
    pub active_high: bool,
    pub glitch_ticks: u32,
    pub fifo_depth_log2: usize,
}

impl Default for GatewareSpec {
    fn default() -> Self {
        GatewareSpec {
            clock_hz: lighthouse_wire::DE0_NANO_CLOCK_HZ,
            clock_ppm: 0.0,
            sensors: None,
            baud: 1_000_000,
            active_high: false,
            glitch_ticks: 3,
            fifo_depth_log2: 8,
        }
    }
}

impl Scene {
    /// Parses and checks a scene file.
    pub fn from_toml_str(text: &str) -> Result<Scene, SimError> {
        // One line naming the line and key path: `line 12: key `frame.sensor[2].position`: …`.
        let scene: Scene = lighthouse_toml::from_str(text).map_err(|e| SimError::Scene(e.to_string()))?;
        scene.validate()?;
        Ok(scene)
    }

    /// The paper's set-up (`sim/scenes/paper.toml`, embedded).
    pub fn paper() -> Scene {
        Scene::from_toml_str(PAPER_TOML).expect("the shipped paper scene is valid")
    }

    /// Every shipped scene, by file stem.
    pub fn shipped() -> Vec<(&'static str, &'static str)> {
        vec![
            ("paper", PAPER_TOML),
            ("wide", WIDE_TOML),
            ("six", SIX_TOML),
            ("two-stations", TWO_STATIONS_TOML),
            ("wand", WAND_TOML),
        ]
    }

    /// The shipped scene called `name`, if any.
    pub fn shipped_named(name: &str) -> Option<Scene> {
        Scene::shipped()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, text)| Scene::from_toml_str(text).expect("shipped scenes are valid"))
    }

    /// This scene with the real light of the recording switched off (every "Real light" key
    /// at its default, edge jitter kept): the ideal signal the older scenes had, for tests that
    /// read it with a plain decoder.
    pub fn ideal_light(&self) -> Scene {
        let mut s = self.clone();
        let d = SensorOptics::default();
        let o = &mut s.sensors;
        o.light_noise = d.light_noise;
        o.sync_threshold = d.sync_threshold;
        o.sync_rise_time = d.sync_rise_time;
        o.sync_rise_max = d.sync_rise_max;
        o.window_loss = d.window_loss;
        o.bias.clear();
        for st in &mut s.stations {
            st.flash_loss = 0.0;
            st.phase_wander = 0.0;
            st.rotor_wander = 0.0;
            st.sweep_jitter = 0.0;
        }
        s
    }

    /// The point the stations are placed about: the swivel anchor, or a free path's centre.
    pub fn reference_point(&self) -> Point<W> {
        match &self.free {
            Some(f) => f.center,
            None => self.swivel.anchor,
        }
    }

    /// The legs swivelled about, in order (none in a free scene).
    pub fn swivel_legs(&self) -> Vec<String> {
        if self.free.is_some() {
            return Vec::new();
        }
        match &self.swivel.legs {
            Some(l) => l.clone(),
            None => self.frame.legs.iter().map(|l| l.name.clone()).collect(),
        }
    }

    /// Number of gateware inputs.
    pub fn gateware_sensors(&self) -> usize {
        self.gateware.sensors.unwrap_or_else(|| {
            self.frame
                .sensors
                .iter()
                .map(|s| s.channel as usize + 1)
                .max()
                .unwrap_or(1)
        })
    }

    /// The gateware build this scene's `[gateware]` section describes.
    pub fn gateware_params(&self) -> bytes::Params {
        let g = &self.gateware;
        bytes::Params {
            sensors: self.gateware_sensors(),
            baud: g.baud,
            active_high: g.active_high,
            fifo_depth_log2: g.fifo_depth_log2,
            glitch_ticks: g.glitch_ticks,
            clock_hz: g.clock_hz,
            ..bytes::Params::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_scene_parses_and_validates() {
        for (name, text) in Scene::shipped() {
            let s = Scene::from_toml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.swivel_legs().is_empty(), s.free.is_some(), "{name}");
        }
        assert_eq!(Scene::paper().stations.len(), 1);
        assert_eq!(Scene::from_toml_str(TWO_STATIONS_TOML).unwrap().stations.len(), 2);
        assert_eq!(Scene::from_toml_str(SIX_TOML).unwrap().gateware_sensors(), 6);
    }

    #[test]
    fn unknown_keys_are_refused_in_every_section() {
        for (section, key) in [
            ("", "bogus = 1"),
            ("[manufacturing]", "sensor_sigmaa = 0.1"),
            ("[sensors]", "jitter = 0.1"),
            ("[swivel]", "turn = 3"),
            ("[measurement]", "sigma = 0.1"),
            ("[gateware]", "clock = 1"),
        ] {
            let text = format!("{PAPER_TOML}\n{section}\n{key}\n");
            // A section that already exists cannot be opened twice in TOML; put the key into
            // the existing one by editing the text instead.
            let text = if section.is_empty() {
                format!("{key}\n{PAPER_TOML}")
            } else if PAPER_TOML.contains(&format!("\n{section}\n")) {
                PAPER_TOML.replacen(&format!("\n{section}\n"), &format!("\n{section}\n{key}\n"), 1)
            } else {
                text
            };
            let err = Scene::from_toml_str(&text).unwrap_err().to_string();
            assert!(err.contains("unknown field"), "{section} {key}: {err}");
        }
        let text = PAPER_TOML.replacen("[[frame.sensor]]\n", "[[frame.sensor]]\nheight = 1\n", 1);
        assert!(Scene::from_toml_str(&text)
            .unwrap_err()
            .to_string()
            .contains("unknown field"));
    }

    #[test]
    fn bad_values_are_clear_errors() {
        let bad = |from: &str, to: &str| {
            let text = PAPER_TOML.replacen(from, to, 1);
            assert_ne!(text, PAPER_TOML, "{from} not in the paper scene");
            Scene::from_toml_str(&text).unwrap_err().to_string()
        };
        assert!(bad("channel = 1\n", "channel = 0\n").contains("channel 0 appears more than once"));
        assert!(bad("speed_variation = 0.2", "speed_variation = 1.5").contains("speed_variation"));
        assert!(bad("seconds_per_turn = 16.7", "seconds_per_turn = -1").contains("seconds_per_turn"));
        assert!(bad("edge_jitter = 10e-9", "edge_jitter = 1.0").contains("edge_jitter"));
        assert!(bad("baud = 1000000", "baud = 0").contains("baud"));
        assert!(bad("anchor = [0.0, 0.0, 0.0]", "anchor = [0.0, 0.0, nan]").contains("swivel.anchor"));
        assert!(bad("[swivel]\n", "[swivel]\nlegs = [\"l9\"]\n").contains("l9"));
        assert!(bad("distance = 0.85", "distance = 0.0").contains("distance"));
        assert!(bad("turns = 10", "turns = 0").contains("swivel.turns must be at least 1"));
    }

    #[test]
    fn real_light_and_free_motion_keys_are_checked() {
        let bad = |base: &str, from: &str, to: &str| {
            let text = base.replacen(from, to, 1);
            assert_ne!(text, base, "{from} not in the scene");
            let e = Scene::from_toml_str(&text).unwrap_err().to_string();
            assert!(!e.contains('\n'), "{e}");
            e
        };
        let two = TWO_STATIONS_TOML;
        assert!(bad(two, "light_noise = 0.15", "light_noise = -1").contains("sensors.light_noise"));
        assert!(bad(two, "sync_rise_time = 10e-6", "sync_rise_time = 1.0").contains("sensors.sync_rise_time"));
        assert!(bad(two, "window_loss = 0.002", "window_loss = 0.9").contains("sensors.window_loss"));
        assert!(bad(two, "flash_loss = 0.005", "flash_loss = 2").contains("station 0 flash_loss"));
        assert!(bad(two, "rotor_wander = 1.9e-6", "rotor_wander = 1e-3").contains("station 0 rotor_wander"));
        assert!(
            bad(two, "[[station]]\n", "[[station]]\nphase_wander_period = 0.0\n")
                .contains("phase_wander_period")
        );
        assert!(bad(two, "sweep_jitter = 30e-6", "sweep_jitter = nan").contains("station 0 sweep_jitter"));
        assert!(bad(two, "channel = 2\nstation = 1", "channel = 9\nstation = 1")
            .contains("channel 9 is not a sensor"));
        assert!(bad(two, "channel = 2\nstation = 1", "channel = 2\nstation = 2")
            .contains("station 2 does not exist"));
        assert!(bad(two, "angle = [0.8e-3, 0.6e-3]", "angle = [0.8, 0.6]").contains("within ±0.05 rad"));
        assert!(bad(two, "[[sensors.bias]]\n", "[[sensors.bias]]\nchannnel = 1\n").contains("unknown field"));
        let wand = WAND_TOML;
        assert!(bad(wand, "name = \"wand\"\nduration", "name = \"../x\"\nduration").contains("free.name"));
        assert!(bad(wand, "duration = 30.0", "duration = 0.0").contains("free.duration"));
        assert!(bad(wand, "speed = 0.5", "speed = -0.5").contains("free.speed"));
        assert!(bad(wand, "periods = [2.0, 8.0]", "periods = [8.0, 2.0]").contains("free.periods"));
        assert!(bad(wand, "harmonics = 4", "harmonics = 0").contains("free.harmonics"));
        assert!(bad(wand, "truth_rate = 1000.0", "truth_rate = 0.0").contains("free.truth_rate"));
        assert!(bad(wand, "[free]\n", "[swivel]\nturns = 3\n[free]\n").contains("no [swivel] section"));
        assert!(bad(wand, "[free]\n", "[free]\nspeeed = 1\n").contains("unknown field"));
        // A free object needs no legs; a swivel frame does.
        let w = Scene::from_toml_str(wand).unwrap();
        assert!(w.frame.legs.is_empty() && w.swivel_legs().is_empty());
        let legless = wand.replacen("[free]\n", "[freee]\n", 1);
        assert!(Scene::from_toml_str(&legless).is_err());
        let mut s = w.clone();
        s.free = None;
        assert!(s
            .validate()
            .unwrap_err()
            .to_string()
            .contains("legs; at least 3 are needed"));
        assert_eq!(w.reference_point(), Point::new(0.0, 0.0, 1.0));
    }

    #[test]
    fn type_errors_name_the_line_and_key_path() {
        let line = PAPER_TOML
            .lines()
            .position(|l| l.starts_with("position = [0.2725, 0.2725"))
            .unwrap()
            + 1;
        let text = PAPER_TOML.replacen("position = [0.2725, 0.2725, 0.035]", "position = \"a\"", 1);
        let err = Scene::from_toml_str(&text).unwrap_err().to_string();
        assert!(
            err.contains(&format!(
                "line {line}: key `frame.sensor[2].position`: invalid type: string \"a\""
            )),
            "{err}"
        );
        assert!(!err.contains('\n'), "{err}");
        let err = Scene::from_toml_str("name = [").unwrap_err().to_string();
        assert!(
            err.starts_with("bad scene: line 1, column 9: not valid TOML"),
            "{err}"
        );
    }
}
