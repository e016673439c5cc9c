//! job_assignment (TN 1255 servo level).
