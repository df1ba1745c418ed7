//! capstep-balance
