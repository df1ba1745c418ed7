//! The documented exit codes of every `capstep` command.

/// The run completed and the robot did not fall; a verification found no difference.
pub const OK: u8 = 0;
/// The robot fell, or `replay --verify` found a difference.
pub const FAILED: u8 = 1;
/// Bad input (a file, a flag, a log), or a process failed to start.
pub const BAD_INPUT: u8 = 2;
