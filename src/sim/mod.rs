//! Parts of `servolaw sim` that live in the binary: the plots.

pub mod plot;
