//! Identifiers shared by every part of the simulator.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Index of a vehicle in a scenario (platoon order V0, V1, ... or ring
/// creation order).
///
/// ```
/// use sim_core::VehicleId;
///
/// let leader = VehicleId(0);
/// let third = VehicleId::from_index(3);
/// assert!(leader < third);
/// assert_eq!(third.index(), 3);
/// assert_eq!(third.to_string(), "V3");
/// ```
#[derive(
    Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct VehicleId(pub u32);

impl VehicleId {
    /// The id as a `usize`, for indexing per-vehicle vectors.
    pub const fn index(self) -> usize {
        // Lossless: the crate only targets platforms whose `usize` has at
        // least 32 bits.
        self.0 as usize
    }

    /// The id of the vehicle at position `i`.
    ///
    /// # Panics
    ///
    /// Panics if `i` does not fit in a `u32` (more than about 4.29 billion
    /// vehicles). Use [`VehicleId::try_from_index`] to handle that case.
    #[inline]
    pub fn from_index(i: usize) -> Self {
        Self::try_from_index(i).expect("vehicle index does not fit in a u32")
    }

    /// The id of the vehicle at position `i`, or `None` if `i` does not fit
    /// in a `u32`.
    #[inline]
    pub fn try_from_index(i: usize) -> Option<Self> {
        u32::try_from(i).ok().map(VehicleId)
    }
}

#[cfg(not(any(target_pointer_width = "32", target_pointer_width = "64")))]
compile_error!("sim-core assumes that `usize` has at least 32 bits");

impl fmt::Display for VehicleId {
    /// `V` followed by the index, e.g. `V3`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "V{}", self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_round_trip_and_display() {
        for i in [0usize, 1, 7, 1_000, u32::MAX as usize] {
            let id = VehicleId::from_index(i);
            assert_eq!(id.index(), i);
        }
        assert_eq!(VehicleId(3).to_string(), "V3");
        assert_eq!(VehicleId::default(), VehicleId(0));
        assert!(VehicleId(1) < VehicleId(2));
    }

    #[test]
    fn try_from_index_rejects_large_indices() {
        assert_eq!(VehicleId::try_from_index(5), Some(VehicleId(5)));
        #[cfg(target_pointer_width = "64")]
        assert_eq!(VehicleId::try_from_index(u32::MAX as usize + 1), None);
    }
}
