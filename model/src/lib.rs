//! capstep-model

pub mod lip;
pub mod robot;
