//! The mobile frame as it really came out of the workshop, and the user's hand measurements.

use lighthouse_geometry::frames::Direction;
use lighthouse_geometry::rig::{DistanceSpec, FrameSpec, LegSpec, SensorSpec};
use nalgebra::{Rotation3, Unit, Vector3};
use rand::Rng;

use crate::rng::{normal, stream, Stream};
use crate::scene::Scene;

/// One sensor: the design value and where its optical centre really is, in frame B.
#[derive(Clone, Debug)]
pub struct TrueSensor {
    pub channel: u8,
    pub name: Option<String>,
    pub design: Vector3<f64>,
    /// The optical centre: the point whose angles the base station measures.
    pub position: Vector3<f64>,
    /// Unit normal in frame B.
    pub normal: Vector3<f64>,
    /// The normal as designed (normalised; the real one is the same).
    pub design_normal: Vector3<f64>,
}

/// One leg tip (swivel point).
#[derive(Clone, Debug)]
pub struct TrueLeg {
    pub name: String,
    pub design: Vector3<f64>,
    pub position: Vector3<f64>,
}

/// The real frame.
///
/// Gauge: the first leg is taken as built exactly at its design position and every other
/// error is relative to it, so the truth is in the frame the design describes. A calibration
/// that fixes a different gauge (the seed paper fixes p1 and p4's y) needs a rigid alignment
/// before comparing.
#[derive(Clone, Debug)]
pub struct Body {
    pub sensors: Vec<TrueSensor>,
    pub legs: Vec<TrueLeg>,
    /// Attitude of frame B relative to a level frame when it stands on the table. A frame
    /// stands on its leg tips, so it can only be tilted if the tips are not in B's xy plane
    /// (legs of unequal length): the tips are built on the plane this rotation levels, which
    /// keeps every tip on the table while the frame swivels.
    pub tilt: Rotation3<f64>,
}

/// Moves the leg tips along B's z onto the plane through the first tip that `tilt` makes level.
///
/// Why: a tilt with every tip still in B's xy plane would hold all but the pivot leg off the
/// table; a real frame is tilted because its legs differ in length, and the truth must say so.
fn level_tips_on(legs: &mut [TrueLeg], tilt: &Rotation3<f64>) {
    let Some(first) = legs.first().map(|l| l.position) else {
        return;
    };
    // The table's normal seen from B.
    let n = tilt.inverse() * Vector3::z();
    for leg in legs.iter_mut().skip(1) {
        let d = leg.position - first;
        leg.position.z = first.z - (n.x * d.x + n.y * d.y) / n.z;
    }
}

impl Body {
    /// The real frame of a scene, drawn from the seed's manufacturing stream.
    pub fn build(scene: &Scene, seed: u64) -> Body {
        let mut rng = stream(seed, Stream::Manufacturing, 0);
        let m = &scene.manufacturing;
        let sensors = scene
            .frame
            .sensors
            .iter()
            .map(|s| {
                let design = Vector3::from(s.position);
                let n = Vector3::from(s.normal).normalize();
                let err = Vector3::new(
                    m.sensor_sigma * normal(&mut rng),
                    m.sensor_sigma * normal(&mut rng),
                    m.sensor_height_sigma * normal(&mut rng),
                );
                TrueSensor {
                    channel: s.channel,
                    name: s.name.clone(),
                    design,
                    position: design + err - n * m.optical_depth,
                    normal: n,
                    design_normal: n,
                }
            })
            .collect();
        let mut legs: Vec<TrueLeg> = scene
            .frame
            .legs
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let design = Vector3::from(l.position);
                let (ex, ey) = (m.leg_sigma * normal(&mut rng), m.leg_sigma * normal(&mut rng));
                let err = if i == 0 {
                    Vector3::zeros()
                } else {
                    Vector3::new(ex, ey, 0.0)
                };
                TrueLeg {
                    name: l.name.clone(),
                    design,
                    position: design + err,
                }
            })
            .collect();
        let az: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let axis = Unit::new_normalize(Vector3::new(az.cos(), az.sin(), 0.0));
        let tilt = Rotation3::from_axis_angle(&axis, m.tilt_deg.to_radians());
        level_tips_on(&mut legs, &tilt);
        Body { sensors, legs, tilt }
    }

    pub fn leg(&self, name: &str) -> Option<&TrueLeg> {
        self.legs.iter().find(|l| l.name == name)
    }

    /// The frame file the user writes: design positions and hand-measured distances between
    /// every pair of legs (true distance + Gaussian noise, rounded to the tape's resolution).
    /// A free object's file also carries each sensor's design normal (a tracker skips sensors
    /// facing away); a swivel frame's does not, as the user's frame files never did.
    pub fn frame_spec(&self, scene: &Scene, seed: u64) -> FrameSpec {
        let mut rng = stream(seed, Stream::Measurement, 0);
        let meas = &scene.measurement;
        let mut distances = Vec::new();
        for i in 0..self.legs.len() {
            for j in i + 1..self.legs.len() {
                let (a, b) = (&self.legs[i], &self.legs[j]);
                let mut d = (a.position - b.position).norm() + meas.distance_sigma * normal(&mut rng);
                if meas.distance_resolution > 0.0 {
                    d = (d / meas.distance_resolution).round() * meas.distance_resolution;
                }
                distances.push(DistanceSpec {
                    between: [a.name.clone(), b.name.clone()],
                    length: d,
                });
            }
        }
        FrameSpec {
            name: scene.frame.name.clone(),
            sensors: self
                .sensors
                .iter()
                .map(|s| SensorSpec {
                    channel: s.channel,
                    name: s.name.clone(),
                    position: s.design.into(),
                    design: None,
                    normal: scene
                        .free
                        .as_ref()
                        .map(|_| Direction::new_unchecked(s.design_normal)),
                })
                .collect(),
            legs: self
                .legs
                .iter()
                .map(|l| LegSpec {
                    name: l.name.clone(),
                    position: l.design.into(),
                    design: None,
                })
                .collect(),
            distances,
        }
    }
}
