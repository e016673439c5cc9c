//! World Modeling: robot models, kinematics and dynamics (TN 1255 §7.2).
