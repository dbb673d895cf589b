//! How the mobile frame moves: its pose in the table (world) frame W at every instant.
//!
//! Two motions, one interface ([`Motion::pose`]), so the renderer does not care which: the
//! seed paper's swivel (a hand turning the frame about one leg on the table, [`swivel`]) and a
//! free object carried on a smooth random path (a wand or tracker waved in front of the
//! stations, [`free`]). A new kind of motion is one more variant that can say where frame B is.

pub mod free;
pub mod swivel;

pub use free::FreePath;
pub use swivel::{SwivelMotion, Turns};

use nalgebra::{Rotation3, Vector3};

/// Frame B in W at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pose {
    /// `p_W = anchor + R (p_B − leg)`: turning about a leg tip standing on the anchor.
    Swivel {
        rotation: Rotation3<f64>,
        anchor: Vector3<f64>,
        leg: Vector3<f64>,
    },
    /// `p_W = R p_B + origin`.
    Free {
        rotation: Rotation3<f64>,
        origin: Vector3<f64>,
    },
}

impl Pose {
    /// A point of frame B in W.
    pub fn point(&self, p_b: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Pose::Swivel {
                rotation,
                anchor,
                leg,
            } => anchor + rotation * (p_b - leg),
            Pose::Free { rotation, origin } => rotation * p_b + origin,
        }
    }

    /// `R_WB`.
    pub fn rotation(&self) -> &Rotation3<f64> {
        match self {
            Pose::Swivel { rotation, .. } | Pose::Free { rotation, .. } => rotation,
        }
    }

    /// The point the motion is about: the swivel point (the cap on the anchor) or B's origin.
    pub fn centre(&self) -> Vector3<f64> {
        match self {
            Pose::Swivel { anchor, .. } => *anchor,
            Pose::Free { origin, .. } => *origin,
        }
    }

    /// B's origin in W (what a track CSV reports).
    pub fn origin(&self) -> Vector3<f64> {
        self.point(&Vector3::zeros())
    }
}

/// The motion of one run.
#[derive(Clone, Debug)]
pub enum Motion {
    Swivel(SwivelMotion),
    Free(FreePath),
}

impl Motion {
    /// Frame B in W at world time `t` (seconds from the run's gateware reset).
    pub fn pose(&self, t: f64) -> Pose {
        match self {
            Motion::Swivel(m) => m.pose(t),
            Motion::Free(m) => m.pose(t),
        }
    }

    /// The heading about the swivel axis (radians; 0 for a free object).
    pub fn heading(&self, t: f64) -> f64 {
        match self {
            Motion::Swivel(m) => m.turns.heading(t),
            Motion::Free(_) => 0.0,
        }
    }

    /// The run's length when nothing overrides it.
    pub fn natural_duration(&self) -> f64 {
        match self {
            Motion::Swivel(m) => m.turns.natural_duration,
            Motion::Free(m) => m.duration,
        }
    }

    /// Full swivel turns finished by `t` (0 for a free object).
    pub fn turns_done_by(&self, t: f64) -> usize {
        match self {
            Motion::Swivel(m) => m.turns.turns_done_by(t),
            Motion::Free(_) => 0,
        }
    }
}
