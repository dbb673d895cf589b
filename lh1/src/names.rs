//! The two small vocabularies every layer shares: which rotor swept (`Axis`) and which base
//! station's flash it was (`Slot`). As enums rather than `u8`, a θ can never be passed where a
//! slot is meant, and the files keep writing them as the 0 and 1 the specs use.

use serde::{Deserialize, Serialize};

/// Which rotor sweeps in a window: the sync code's `axis` bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(into = "u8", try_from = "u8")]
pub enum Axis {
    /// Axis 0: the rotor that turns about the base station's vertical axis; the hit gives the
    /// horizontal angle θ = atan2(x, z).
    #[default]
    Theta = 0,
    /// Axis 1: the other rotor; the hit gives the vertical angle φ = atan2(y, z).
    Phi = 1,
}

impl Axis {
    /// Both axes, θ first.
    pub const BOTH: [Axis; 2] = [Axis::Theta, Axis::Phi];

    /// 0 for θ, 1 for φ: the index of this axis in `[θ, φ]` pairs and in the files.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The axis of a sync code's `axis` bit.
    pub fn from_bit(bit: bool) -> Axis {
        if bit {
            Axis::Phi
        } else {
            Axis::Theta
        }
    }

    /// The other rotor.
    pub fn other(self) -> Axis {
        match self {
            Axis::Theta => Axis::Phi,
            Axis::Phi => Axis::Theta,
        }
    }
}

impl From<Axis> for u8 {
    fn from(a: Axis) -> u8 {
        a as u8
    }
}

impl TryFrom<u8> for Axis {
    type Error = String;
    fn try_from(v: u8) -> Result<Axis, String> {
        match v {
            0 => Ok(Axis::Theta),
            1 => Ok(Axis::Phi),
            _ => Err(format!("axis {v}: must be 0 (θ) or 1 (φ)")),
        }
    }
}

impl std::str::FromStr for Axis {
    type Err = String;
    fn from_str(s: &str) -> Result<Axis, String> {
        let v: u8 = s
            .trim()
            .parse()
            .map_err(|_| format!("axis `{s}`: must be 0 (θ) or 1 (φ)"))?;
        Axis::try_from(v)
    }
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", *self as u8)
    }
}

/// A base station's place in a window (`shared/spec/lighthouse-v1.md`, "Two base stations"):
/// the station whose flash comes first is slot 0, the other slot 1. One base station (mode A)
/// is always slot 0. A station is named by its OOTX id once that is known; the slot is what the
/// light says before then.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(into = "u8", try_from = "u8")]
pub enum Slot {
    /// Slot 0: the first flash of a window.
    #[default]
    First = 0,
    /// Slot 1: the flash about 20,000 ticks (417 µs) after the first.
    Second = 1,
}

impl Slot {
    /// Both slots, in flash order.
    pub const BOTH: [Slot; 2] = [Slot::First, Slot::Second];

    /// 0 or 1, as in the files.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The slot with this index.
    pub fn from_index(i: usize) -> Option<Slot> {
        match i {
            0 => Some(Slot::First),
            1 => Some(Slot::Second),
            _ => None,
        }
    }

    /// The other base station of a two-station session.
    pub fn other(self) -> Slot {
        match self {
            Slot::First => Slot::Second,
            Slot::Second => Slot::First,
        }
    }
}

impl From<Slot> for u8 {
    fn from(s: Slot) -> u8 {
        s as u8
    }
}

impl TryFrom<u8> for Slot {
    type Error = String;
    fn try_from(v: u8) -> Result<Slot, String> {
        Slot::from_index(v as usize).ok_or_else(|| format!("slot {v}: must be 0 or 1"))
    }
}

impl std::fmt::Display for Slot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", *self as u8)
    }
}

impl std::str::FromStr for Slot {
    type Err = String;
    fn from_str(s: &str) -> Result<Slot, String> {
        let v: u8 = s
            .trim()
            .parse()
            .map_err(|_| format!("slot `{s}`: must be 0 or 1"))?;
        Slot::try_from(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_see_the_numbers_of_the_specs() {
        assert_eq!(serde_json::to_string(&[Axis::Theta, Axis::Phi]).unwrap(), "[0,1]");
        assert_eq!(serde_json::to_string(&Slot::Second).unwrap(), "1");
        assert_eq!(serde_json::from_str::<Slot>("0").unwrap(), Slot::First);
        assert!(serde_json::from_str::<Axis>("2").is_err());
        assert_eq!("1".parse::<Slot>().unwrap(), Slot::Second);
        assert!("2".parse::<Slot>().is_err());
        assert_eq!("1".parse::<Axis>().unwrap(), Axis::Phi);
        assert!("x".parse::<Axis>().is_err());
        assert_eq!(Axis::from_bit(true), Axis::Phi);
        assert_eq!(Axis::Phi.other().index(), 0);
        assert_eq!(Slot::First.other(), Slot::Second);
        assert_eq!(format!("{} {}", Axis::Phi, Slot::First), "1 0");
    }
}
