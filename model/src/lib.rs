//! capstep-model

pub mod robot;
