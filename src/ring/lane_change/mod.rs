//! Lane changes on the ring: the decision models a vehicle uses to pick its lane.
//!
//! [`mobil`] is MOBIL (Kesting, Treiber, Helbing 2007) in its asymmetric form.

pub mod mobil;
