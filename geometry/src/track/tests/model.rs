use crate::bench_inputs::Lcg;
use crate::frames::{BToW, Direction, Point, Pose, Rotation, B};
use crate::track::model::*;
use crate::track::synthetic::{self, fcal_a, looking_at};
use crate::track::Station;
use lighthouse_lh1::Axis;
use nalgebra::{Rotation3, Vector3};

fn random_rotation(rng: &mut Lcg) -> Rotation3<f64> {
    Rotation3::new(Vector3::new(
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
    ))
}

/// A station at a random place looking at the origin region, with the real station's
/// calibration, and an object pose 1–3 m in front of it.
fn case(rng: &mut Lcg) -> (Station, BToW, Point<B>) {
    let target = Point::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), rng.range(-0.3, 0.3));
    let dir = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize();
    let station = looking_at(target + dir * rng.range(1.0, 3.0), target, Some(fcal_a()));
    // Turn the station about its own axis too, so its y is not W's.
    let station = Station::new(
        Pose::new(
            station.pose.rotation
                * Rotation::from(Rotation3::new(Vector3::new(0.0, 0.0, rng.range(-1.0, 1.0)))),
            station.pose.translation,
        ),
        station.fcal,
    );
    let pose = Pose::new(
        random_rotation(rng).into(),
        target.coords + Vector3::new(0.01, -0.02, 0.03),
    );
    let sensor = Point::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), rng.range(-0.1, 0.1));
    (station, pose, sensor)
}

fn perturbed(pose: &BToW, dp: Vector3<f64>, dth: Vector3<f64>) -> BToW {
    Pose::new(
        pose.rotation * Rotation::from(Rotation3::new(dth)),
        pose.translation + dp,
    )
}

/// The analytic gradient by the object's error state against central differences, with a
/// real station's calibration (every term, including the tilt and curve cross-axis terms).
#[test]
fn object_jacobian_matches_finite_differences() {
    let mut rng = Lcg(31);
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let (station, pose, sensor) = case(&mut rng);
        for axis in Axis::BOTH {
            let j = predict_angle_with_jacobian(&station, &pose, &sensor, axis).unwrap();
            assert_eq!(Some(j.angle), predict_angle(&station, &pose, &sensor, axis));
            for k in 0..6 {
                let mut e = Vector3::zeros();
                e[k % 3] = h;
                let (plus, minus) = if k < 3 {
                    (
                        perturbed(&pose, e, Vector3::zeros()),
                        perturbed(&pose, -e, Vector3::zeros()),
                    )
                } else {
                    (
                        perturbed(&pose, Vector3::zeros(), e),
                        perturbed(&pose, Vector3::zeros(), -e),
                    )
                };
                let fd = (predict_angle(&station, &plus, &sensor, axis).unwrap()
                    - predict_angle(&station, &minus, &sensor, axis).unwrap())
                    / (2.0 * h);
                let an = if k < 3 {
                    j.d_position[k]
                } else {
                    j.d_rotation[k - 3]
                };
                let err = (fd - an).abs();
                worst = worst.max(err);
                assert!(
                    err < 1e-7 * (1.0 + an.abs()),
                    "{axis:?} k {k}: fd {fd} analytic {an}"
                );
            }
        }
    }
    println!("object Jacobian: worst |analytic − finite difference| {worst:.1e}");
}

/// The gradient by the station's pose (origin in W, rotation in C) likewise.
#[test]
fn station_jacobian_matches_finite_differences() {
    let mut rng = Lcg(37);
    let h = 1e-6;
    for _ in 0..300 {
        let (station, pose, sensor) = case(&mut rng);
        for axis in Axis::BOTH {
            let j = predict_angle_with_station_jacobian(&station, &pose, &sensor, axis).unwrap();
            for k in 0..6 {
                let mut e = Vector3::zeros();
                e[k % 3] = h;
                let moved = |sign: f64| {
                    if k < 3 {
                        Station::new(
                            Pose::new(station.pose.rotation, station.pose.translation + e * sign),
                            station.fcal,
                        )
                    } else {
                        Station::new(
                            Pose::new(
                                station.pose.rotation * Rotation::from(Rotation3::new(e * sign)),
                                station.pose.translation,
                            ),
                            station.fcal,
                        )
                    }
                };
                let fd = (predict_angle(&moved(1.0), &pose, &sensor, axis).unwrap()
                    - predict_angle(&moved(-1.0), &pose, &sensor, axis).unwrap())
                    / (2.0 * h);
                let an = if k < 3 {
                    j.d_origin[k]
                } else {
                    j.d_station_rotation[k - 3]
                };
                assert!(
                    (fd - an).abs() < 1e-7 * (1.0 + an.abs()),
                    "{axis:?} k {k}: fd {fd} analytic {an}"
                );
            }
        }
    }
}

/// Without calibration the model is the plain angle of the spec's frame C; with it, it is
/// `Fcal::distort` of those angles; behind the station there is none.
#[test]
fn ideal_angles_distortion_and_behind() {
    let station = Station::reference(None);
    let pose = BToW::new(Rotation::identity(), Vector3::new(0.3, -0.2, 2.0));
    let s = Point::new(0.01, 0.02, -0.03);
    let x = pose.transform(&s).coords;
    assert_eq!(
        predict_angle(&station, &pose, &s, Axis::Theta),
        Some(x.x.atan2(x.z))
    );
    assert_eq!(
        predict_angle(&station, &pose, &s, Axis::Phi),
        Some(x.y.atan2(x.z))
    );
    let calibrated = Station::reference(Some(fcal_a()));
    let m = fcal_a().distort([x.x.atan2(x.z), x.y.atan2(x.z)]);
    assert_eq!(predict_angle(&calibrated, &pose, &s, Axis::Theta), Some(m[0]));
    assert_eq!(predict_angle(&calibrated, &pose, &s, Axis::Phi), Some(m[1]));
    let behind = BToW::new(Rotation::identity(), Vector3::new(0.0, 0.0, -2.0));
    assert_eq!(predict_angle(&station, &behind, &s, Axis::Theta), None);
}

/// A sensor whose normal points at the station sees it, one pointing away does not; and in
/// the synthetic recording, sensors turned away from a station have no angles of it.
#[test]
fn sensors_facing_away_see_nothing() {
    let station = Station::reference(None);
    let pose = BToW::new(Rotation::identity(), Vector3::new(0.0, 0.0, 2.0));
    let s = Point::origin();
    let towards = Direction::new_unchecked(Vector3::new(0.0, 0.0, -1.0));
    assert!((facing_cosine(&station, &pose, &s, &towards) - 1.0).abs() < 1e-15);
    assert!(is_facing(&station, &pose, &s, &towards, DEFAULT_FACING_COSINE));
    assert!(!is_facing(&station, &pose, &s, &-towards, DEFAULT_FACING_COSINE));
    // Sideways: exactly at the half-space's edge, not facing.
    assert!(!is_facing(
        &station,
        &pose,
        &s,
        &Direction::new_unchecked(Vector3::x()),
        DEFAULT_FACING_COSINE
    ));
    // The object turned by 180°: its normals now point away.
    let turned = BToW::new(
        Rotation3::new(Vector3::new(std::f64::consts::PI, 0.0, 0.0)).into(),
        pose.translation,
    );
    assert!(is_facing(&station, &turned, &s, &-towards, DEFAULT_FACING_COSINE));

    let mut scene = synthetic::static_scene();
    let away = 0;
    scene.normals[away] = -scene.normals[away];
    let obs = synthetic::sweep(&scene, &synthetic::Noise::plain(1), 0, 40);
    assert!(obs.iter().all(|o| o.sensor != away));
    assert!(obs.iter().any(|o| o.sensor == 1));
}
