//! What a run counts while it tracks: per station, sensor and axis the angles used and gated
//! and the sum of squared residuals of those used. The estimators feed it; the summary table
//! and the JSON summary read it.
//!
//! "Residual" is the estimator's own: for `--filter none` measured minus predicted at the
//! solved pose (post-fit); for the filter the innovation of each accepted angle (measured minus
//! predicted before that angle's update). The innovation includes the state's uncertainty, so it
//! is a little larger than a post-fit residual of the same angles.

/// One (station, sensor, axis) cell.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Cell {
    pub used: u64,
    pub gated: u64,
    pub sum_sq: f64,
}

impl Cell {
    pub fn rms(&self) -> Option<f64> {
        (self.used > 0).then(|| (self.sum_sq / self.used as f64).sqrt())
    }

    pub fn gated_fraction(&self) -> f64 {
        let n = self.used + self.gated;
        if n == 0 {
            0.0
        } else {
            self.gated as f64 / n as f64
        }
    }

    pub fn add(&mut self, other: &Cell) {
        self.used += other.used;
        self.gated += other.gated;
        self.sum_sq += other.sum_sq;
    }
}

/// The counts of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    sensors: usize,
    /// `[station][sensor][axis]`, flattened.
    cells: Vec<Cell>,
    /// Times the track was lost and started again (the filter).
    pub restarts: u64,
    /// θ/φ pairs or windows that gave no pose (too few sensors, a solve that failed).
    pub unsolved: u64,
}

impl Stats {
    pub fn new(stations: usize, sensors: usize) -> Stats {
        Stats {
            sensors,
            cells: vec![Cell::default(); stations * sensors * 2],
            restarts: 0,
            unsolved: 0,
        }
    }

    fn at(&mut self, station: usize, sensor: usize, axis: usize) -> Option<&mut Cell> {
        self.cells.get_mut((station * self.sensors + sensor) * 2 + axis)
    }

    pub fn used(&mut self, station: usize, sensor: usize, axis: usize, residual: f64) {
        if let Some(c) = self.at(station, sensor, axis) {
            c.used += 1;
            c.sum_sq += residual * residual;
        }
    }

    pub fn gated(&mut self, station: usize, sensor: usize, axis: usize) {
        if let Some(c) = self.at(station, sensor, axis) {
            c.gated += 1;
        }
    }

    pub fn cell(&self, station: usize, sensor: usize, axis: usize) -> Cell {
        self.cells
            .get((station * self.sensors + sensor) * 2 + axis)
            .copied()
            .unwrap_or_default()
    }

    /// Both axes of one sensor and station.
    pub fn sensor(&self, station: usize, sensor: usize) -> Cell {
        let mut c = self.cell(station, sensor, 0);
        c.add(&self.cell(station, sensor, 1));
        c
    }

    /// Every sensor of one station.
    pub fn station(&self, station: usize) -> Cell {
        let mut c = Cell::default();
        for j in 0..self.sensors {
            c.add(&self.sensor(station, j));
        }
        c
    }
}

/// A station's angle noise learnt from its recent residuals: `1.4826 × median |r|` of the
/// last [`NoiseScale::MEMORY`] (a robust σ, blind to the few angles of a bad sensor).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NoiseScale {
    ring: Vec<f64>,
    next: usize,
}

impl NoiseScale {
    /// Residuals remembered (about a second of one station's angles).
    pub const MEMORY: usize = 501;
    /// Residuals before [`NoiseScale::sigma`] says anything.
    pub const MIN: usize = 50;
    /// The σ is never below this (radians).
    pub const FLOOR: f64 = 10e-6;

    pub fn push(&mut self, r: f64) {
        if self.ring.len() < Self::MEMORY {
            self.ring.push(r.abs());
        } else {
            self.ring[self.next] = r.abs();
        }
        self.next = (self.next + 1) % Self::MEMORY;
    }

    /// Whether [`NoiseScale::sigma`] says something yet (without computing it).
    pub fn ready(&self) -> bool {
        self.ring.len() >= Self::MIN
    }

    pub fn sigma(&self) -> Option<f64> {
        if !self.ready() {
            return None;
        }
        let mut v = self.ring.clone();
        let mid = v.len() / 2;
        let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
        Some((1.4826 * *m).max(Self::FLOOR))
    }
}
