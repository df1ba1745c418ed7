//! capstep-simulator
