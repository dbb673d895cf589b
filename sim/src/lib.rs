//! The lighthouse world simulator: how users rehearse an experiment without hardware, and
//! how every layer of the toolkit is tested.
//!
//! The world is an LH1 base station (or two) in a table frame, a mobile frame with legs and
//! light sensors that differ from their design, and a hand that swivels the frame about one
//! leg at a time (the seed paper, section 6.2). A run turns that world into light intervals on
//! the gateware's input pins ([`PinPulse`]); the gateware crate turns those into wire bytes.
//!
//! * [`scene`]: the scene file (TOML; schema in the module docs) and the shipped scenes.
//! * [`body`], [`station`], [`motion`]: the frame as built, the base stations, how the frame
//!   moves (a hand swivelling it about a leg, or a free object on a random path).
//! * [`light`], [`rotor`]: the light as a real recording shows it — weakly lit sensors rising
//!   late or missing flashes, stations whose flash trains wander and whose sweeps jitter.
//! * [`render`]: one run → pin pulses plus the truth of every flash and hit.
//! * [`bytes`]: the seam to the gateware (software model or rust-hdl simulation, the latter
//!   optionally with its waveforms: [`simulate_with_waves`], named by [`waves_name`]).
//! * [`experiment`]: [`simulate`] a scene and [`Experiment::write`] its files.
//! * [`link`]: a lossy serial link (changed bytes, lost runs) between the board and the host.
//! * [`uart_line`]: the UART line itself, read by a receiver set to another baud rate.
//! * [`pins`]: faults between a sensor and its input pin (dead, stuck, inverted).
//!
//! Conventions (`shared/spec/lighthouse-v1.md`): table frame W with the table top at z = 0 and
//! z up; frame C of a station with +z out of its front face and +y up when it stands upright;
//! frame B of the mobile frame with the leg tips at z = 0 (a free object's frame B is its own).
//! World time is the master station's clock; the gateware's tick is `t·(1 + ppm·1e-6)·clock_hz`,
//! counted from its reset at t = 0.

pub mod body;
pub mod bytes;
mod error;
pub mod experiment;
pub mod light;
pub mod link;
pub mod motion;
pub mod pins;
pub mod render;
mod rng;
pub mod rotor;
pub mod scene;
pub mod station;
pub mod uart_line;
mod waves;

pub use bytes::{Backend, PinPulse};
pub use error::SimError;
pub use experiment::{
    hits_name, pin_pulses, recording_name, simulate, simulate_with_waves, stations_spec, trajectory_csv,
    Experiment, SimOptions, Truth, STATIONS_FILE, TRACK_CSV_HEADER, TRAJECTORY_FILE,
};
pub use link::{damage, Damaged, LinkFaults};
pub use render::{Hit, Run, TimeBase, WindowTruth};
pub use scene::Scene;
pub use waves::waves_name;
