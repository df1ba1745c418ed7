//! capstep-motion
