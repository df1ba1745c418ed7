//! capstep-model
