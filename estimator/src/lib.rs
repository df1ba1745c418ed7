//! capstep-estimator
