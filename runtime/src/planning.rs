//! planning (TN 1255 servo level).
