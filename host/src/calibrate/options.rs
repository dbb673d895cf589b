//! The settings of a calibration, with the defaults the figures in the README were made with.

use lighthouse_decode::SampleOptions;
use lighthouse_geometry::conic::RobustOptions;

/// Settings of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// How the runs' samples are made. With `slot: None` each run uses its busiest station; in a
    /// two-station session the stations see the frame from different places, and one
    /// calibration uses one station's view throughout.
    pub samples: SampleOptions,
    pub robust: RobustOptions,
    /// A sensor needs at least this many samples on a leg for its ellipse to count.
    pub min_samples: usize,
    /// Ellipses with a smaller semi-major axis (image units ≈ rad) are too small to give a
    /// ratio: the sensor sits almost on that leg's axis (0.2 mrad ≈ 0.2 mm at 1 m).
    pub min_semi_axis: f64,
    /// Adjust legs and sensors together from the distances and the ratios
    /// (`swivel::solve_joint`); otherwise legs from distances, then sensors (the paper's order).
    pub joint: bool,
    /// Uncertainty of a hand-measured leg distance, metres (weights the joint adjustment).
    pub sigma_distance: f64,
    /// Uncertainty of a radius residual, metres (weights the joint adjustment).
    pub sigma_radius: f64,
    /// After the ratio solution, adjust everything by the bundle adjustment of the swivel runs
    /// (`lighthouse_geometry::bundle`), which uses every image point and not only the ellipses.
    pub bundle: bool,
    /// Samples per run the bundle adjustment uses at most (evenly spaced over the run).
    pub bundle_samples: usize,
    /// Uncertainty of an image coordinate in the bundle adjustment (tangent units ≈ rad); it
    /// only weighs the images against the hand-measured distances.
    pub sigma_image: f64,
    /// The bundle adjustment is kept only if its RMS image residual ends below this (rad):
    /// above it the model does not describe the frame and would bend the positions.
    pub bundle_max_rms: f64,
    /// Let the bundle adjustment also estimate a tilt of B on the table (the swivel axis not
    /// B's z, as when B is the plate's frame and the legs differ in length); the sensors'
    /// heights then keep the frame file's common slope, since the images cannot tell the two.
    pub bundle_frame_tilt: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            samples: SampleOptions::default(),
            robust: RobustOptions::default(),
            min_samples: 20,
            min_semi_axis: 2e-4,
            joint: true,
            sigma_distance: 2e-4,
            sigma_radius: 2e-5,
            bundle: true,
            bundle_samples: 300,
            sigma_image: 2e-5,
            bundle_max_rms: 1e-4,
            bundle_frame_tilt: false,
        }
    }
}
