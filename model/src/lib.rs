//! capstep-model

pub mod angle;
pub mod lip;
pub mod robot;
