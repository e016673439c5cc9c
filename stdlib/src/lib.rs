//! The standard library of servolaw, written in the law language (`stdlib/*.law`).
