//! Checking a scene before it is simulated: every number a simulation relies on is in range,
//! so that `simulate` itself cannot fail on the scene's account and a user's typo is named.

use super::{FreeSpec, Scene, Swivel};
use crate::bytes;
use crate::error::SimError;

impl Scene {
    /// Checks everything a simulation relies on, so that `simulate` itself cannot fail on the
    /// scene's account.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Scene(m));
        let f = &self.frame;
        if f.sensors.len() < 3 {
            return bad(format!(
                "the frame has {} sensors; at least 3 are needed",
                f.sensors.len()
            ));
        }
        if f.legs.len() < 3 && self.free.is_none() {
            return bad(format!(
                "the frame has {} legs; at least 3 are needed",
                f.legs.len()
            ));
        }
        let mut names = std::collections::BTreeSet::new();
        let mut channels = std::collections::BTreeSet::new();
        for s in &f.sensors {
            if !channels.insert(s.channel) {
                return bad(format!("sensor channel {} appears more than once", s.channel));
            }
            if let Some(n) = &s.name {
                if !names.insert(n.clone()) {
                    return bad(format!("name \"{n}\" appears more than once"));
                }
            }
            finite3(&format!("sensor {} position", s.channel), s.position)?;
            finite3(&format!("sensor {} normal", s.channel), s.normal)?;
            if s.normal.coords.norm_squared() < 1e-12 {
                return bad(format!("sensor {} normal is zero", s.channel));
            }
        }
        for l in &f.legs {
            if !names.insert(l.name.clone()) {
                return bad(format!("name \"{}\" appears more than once", l.name));
            }
            finite3(&format!("leg {} position", l.name), l.position)?;
        }
        for leg in self.swivel_legs() {
            if !f.legs.iter().any(|l| l.name == leg) {
                return bad(format!("swivel leg \"{leg}\" is not a leg of the frame"));
            }
        }
        let m = &self.manufacturing;
        nonneg("manufacturing.sensor_sigma", m.sensor_sigma)?;
        nonneg("manufacturing.sensor_height_sigma", m.sensor_height_sigma)?;
        nonneg("manufacturing.leg_sigma", m.leg_sigma)?;
        finite("manufacturing.tilt_deg", m.tilt_deg)?;
        finite("manufacturing.optical_depth", m.optical_depth)?;
        let o = &self.sensors;
        if !(o.cone_half_angle_deg.is_finite()
            && o.cone_half_angle_deg > 0.0
            && o.cone_half_angle_deg <= 180.0)
        {
            return bad(format!(
                "sensors.cone_half_angle_deg {} is outside (0, 180]",
                o.cone_half_angle_deg
            ));
        }
        positive("sensors.sweep_width_1m", o.sweep_width_1m)?;
        finite("sensors.sweep_width_exponent", o.sweep_width_exponent)?;
        positive("sensors.sweep_width_min", o.sweep_width_min)?;
        positive("sensors.sweep_width_max", o.sweep_width_max)?;
        if o.sweep_width_max < o.sweep_width_min || o.sweep_width_max > 500e-6 {
            return bad("sensors.sweep_width_max must be ≥ sweep_width_min and ≤ 500 µs".into());
        }
        if !(0.0..=20e-6).contains(&o.sync_stretch_1m) {
            return bad(format!(
                "sensors.sync_stretch_1m {} is outside 0 … 20 µs",
                o.sync_stretch_1m
            ));
        }
        if !(0.0..=20e-6).contains(&o.sync_stretch_max) {
            return bad(format!(
                "sensors.sync_stretch_max {} is outside 0 … 20 µs",
                o.sync_stretch_max
            ));
        }
        if !(0.0..=1e-6).contains(&o.edge_jitter) {
            return bad(format!(
                "sensors.edge_jitter {} is outside 0 … 1 µs",
                o.edge_jitter
            ));
        }
        within("sensors.light_noise", o.light_noise, 0.0, 1.0, "decades")?;
        within("sensors.sync_threshold", o.sync_threshold, 0.0, 10.0, "")?;
        within("sensors.sync_rise_time", o.sync_rise_time, 0.0, 100e-6, "s")?;
        if !(o.sync_rise_max.is_finite() && o.sync_rise_max > 0.0 && o.sync_rise_max <= 150e-6) {
            return bad(format!(
                "sensors.sync_rise_max {} is outside (0, 150 µs]",
                o.sync_rise_max
            ));
        }
        within("sensors.window_loss", o.window_loss, 0.0, 0.5, "")?;
        for (k, b) in o.bias.iter().enumerate() {
            if !f.sensors.iter().any(|s| s.channel == b.channel) {
                return bad(format!(
                    "sensors.bias[{k}]: channel {} is not a sensor of the frame",
                    b.channel
                ));
            }
            if b.station >= self.stations.len() {
                return bad(format!(
                    "sensors.bias[{k}]: station {} does not exist (the scene has {})",
                    b.station,
                    self.stations.len()
                ));
            }
            if !b.angle.iter().all(|a| a.is_finite() && a.abs() <= 0.05) {
                return bad(format!(
                    "sensors.bias[{k}]: angle {:?} must be finite and within ±0.05 rad",
                    b.angle
                ));
            }
            if o.bias[..k]
                .iter()
                .any(|c| (c.channel, c.station) == (b.channel, b.station))
            {
                return bad(format!(
                    "sensors.bias[{k}]: channel {} from station {} is biased twice",
                    b.channel, b.station
                ));
            }
        }
        if self.stations.is_empty() || self.stations.len() > 2 {
            return bad(format!(
                "{} stations; the simulator handles one or two",
                self.stations.len()
            ));
        }
        for (i, s) in self.stations.iter().enumerate() {
            positive(&format!("station {i} distance"), s.distance)?;
            finite(&format!("station {i} height"), s.height)?;
            finite(&format!("station {i} azimuth_deg"), s.azimuth_deg)?;
            finite(&format!("station {i} roll_deg"), s.roll_deg)?;
            if let Some(p) = &s.look_at {
                finite3(&format!("station {i} look_at"), *p)?;
            }
            if !s.clock_ppm.is_finite() || s.clock_ppm.abs() > 1000.0 {
                return bad(format!("station {i} clock_ppm {} is beyond ±1000", s.clock_ppm));
            }
            if let Some(d) = s.sync_delay {
                if !(50e-6..=2e-3).contains(&d) {
                    return bad(format!("station {i} sync_delay {d} is outside 50 µs … 2 ms"));
                }
            }
            within(&format!("station {i} flash_loss"), s.flash_loss, 0.0, 0.5, "")?;
            within(
                &format!("station {i} phase_wander"),
                s.phase_wander,
                0.0,
                100e-6,
                "s",
            )?;
            if !(s.phase_wander_period.is_finite() && (0.1..=1000.0).contains(&s.phase_wander_period)) {
                return bad(format!(
                    "station {i} phase_wander_period {} is outside 0.1 … 1000 s",
                    s.phase_wander_period
                ));
            }
            within(
                &format!("station {i} rotor_wander"),
                s.rotor_wander,
                0.0,
                100e-6,
                "s",
            )?;
            if !(s.rotor_wander_period.is_finite() && (0.1..=1000.0).contains(&s.rotor_wander_period)) {
                return bad(format!(
                    "station {i} rotor_wander_period {} is outside 0.1 … 1000 s",
                    s.rotor_wander_period
                ));
            }
            within(
                &format!("station {i} sweep_jitter"),
                s.sweep_jitter,
                0.0,
                1e-3,
                "rad",
            )?;
            let fc = &s.fcal;
            for v in fc.phase.iter().chain(&fc.tilt).chain(&fc.curve).chain(&fc.gibmag) {
                if !(v.is_finite() && v.abs() < 0.5) {
                    return bad(format!("station {i} fcal value {v} is not a small finite angle"));
                }
            }
            if fc.gibphase.iter().any(|v| !(v.is_finite() && v.abs() <= 7.0)) {
                return bad(format!(
                    "station {i} fcal gibphase {:?} must be finite angles within ±7 rad",
                    fc.gibphase
                ));
            }
        }
        if let Some(fr) = &self.free {
            if self.swivel != Swivel::default() {
                return bad("a scene with [free] takes no [swivel] section".into());
            }
            fr.validate()?;
        }
        let w = &self.swivel;
        finite3("swivel.anchor", w.anchor)?;
        positive("swivel.seconds_per_turn", w.seconds_per_turn)?;
        if w.turns == 0 {
            return bad("swivel.turns must be at least 1".into());
        }
        if !(0.0..0.9).contains(&w.turn_time_variation) {
            return bad("swivel.turn_time_variation must be in [0, 0.9)".into());
        }
        if !(0.0..=0.9).contains(&w.speed_variation) {
            return bad("swivel.speed_variation must be in [0, 0.9]".into());
        }
        if !(0.0..=0.5).contains(&w.ramp) {
            return bad("swivel.ramp must be in [0, 0.5]".into());
        }
        nonneg("swivel.rest", w.rest)?;
        nonneg("swivel.anchor_play", w.anchor_play)?;
        if let Some(h) = w.initial_heading_deg {
            finite("swivel.initial_heading_deg", h)?;
        }
        nonneg("measurement.distance_sigma", self.measurement.distance_sigma)?;
        nonneg(
            "measurement.distance_resolution",
            self.measurement.distance_resolution,
        )?;
        let g = &self.gateware;
        if !g.clock_ppm.is_finite() || g.clock_ppm.abs() > 1000.0 {
            return bad(format!("gateware.clock_ppm {} is beyond ±1000", g.clock_ppm));
        }
        bytes::validate_params(&self.gateware_params()).map_err(SimError::Scene)?;
        let top = f.sensors.iter().map(|s| s.channel as usize).max().unwrap_or(0);
        if top >= self.gateware_sensors() {
            return bad(format!(
                "sensor channel {top} needs more than the gateware's {} inputs",
                self.gateware_sensors()
            ));
        }
        for (k, fault) in self.faults.iter().enumerate() {
            if fault.channels.is_empty() {
                return bad(format!("fault[{k}]: channels is empty"));
            }
            if let Some(c) = fault
                .channels
                .iter()
                .find(|&&c| c as usize >= self.gateware_sensors())
            {
                return bad(format!(
                    "fault[{k}]: channel {c} is not an input of the gateware ({} inputs)",
                    self.gateware_sensors()
                ));
            }
            if !(fault.from.is_finite() && fault.from >= 0.0) {
                return bad(format!(
                    "fault[{k}]: from {} must be a time from reset, ≥ 0 s",
                    fault.from
                ));
            }
        }
        Ok(())
    }
}

impl FreeSpec {
    fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Scene(m));
        let stem_ok = !self.name.is_empty()
            && !self.name.starts_with('.')
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
        if !stem_ok {
            return bad(format!(
                "free.name \"{}\" must be a file stem (letters, digits, - _ .; not starting with .)",
                self.name
            ));
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return bad(format!("free.duration {} s must be in (0, 3600]", self.duration));
        }
        finite3("free.center", self.center)?;
        if let Some(p) = &self.face {
            finite3("free.face", *p)?;
            if p.distance(&self.center) < 1e-3 {
                return bad("free.face must be away from free.center".into());
            }
        }
        within("free.speed", self.speed, 0.0, 10.0, "m/s")?;
        within("free.angular_rate_deg", self.angular_rate_deg, 0.0, 2000.0, "°/s")?;
        for (key, [lo, hi]) in [
            ("free.periods", self.periods),
            ("free.turn_periods", self.turn_periods),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi && hi <= 1000.0) {
                return bad(format!(
                    "{key} [{lo}, {hi}] must be a range of periods 0 < from ≤ to ≤ 1000 s"
                ));
            }
        }
        if !(1..=16).contains(&self.harmonics) {
            return bad(format!("free.harmonics {} is outside 1 … 16", self.harmonics));
        }
        if !(self.truth_rate.is_finite() && (1.0..=100_000.0).contains(&self.truth_rate)) {
            return bad(format!(
                "free.truth_rate {} is outside 1 … 100,000 rows per second",
                self.truth_rate
            ));
        }
        if self.duration * self.truth_rate > 1e7 {
            return bad("free.truth_rate × free.duration is more than 10 million rows".into());
        }
        Ok(())
    }
}

/// `lo ≤ v ≤ hi`, finite.
fn within(what: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), SimError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(SimError::Scene(format!(
            "{what} = {v} is outside {lo} … {hi}{unit}"
        )))
    }
}

fn finite(what: &str, v: f64) -> Result<(), SimError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SimError::Scene(format!("{what} is not a finite number")))
    }
}

/// Any of the coordinate types (a `Point`, a `Direction`'s coordinates) as its three numbers.
fn finite3(what: &str, v: impl Into<[f64; 3]> + Copy) -> Result<(), SimError> {
    v.into().iter().try_for_each(|&x| finite(what, x))
}

fn nonneg(what: &str, v: f64) -> Result<(), SimError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(SimError::Scene(format!(
            "{what} = {v} must be a non-negative number"
        )))
    }
}

fn positive(what: &str, v: f64) -> Result<(), SimError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SimError::Scene(format!("{what} = {v} must be a positive number")))
    }
}
