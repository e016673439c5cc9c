//! The simulated plant: forward dynamics by the articulated-body algorithm.
