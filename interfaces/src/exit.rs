//! The documented exit codes of every `capstep` command.

/// The run completed and the robot did not fall; a verification found no difference.
pub const OK: u8 = 0;
/// The robot fell, or `replay --verify` found a difference.
pub const FAILED: u8 = 1;
/// Bad input (a file, a flag, a log), or a process failed to start.
pub const BAD_INPUT: u8 = 2;
/// `capstep node logger`: the log's file system is full (ENOSPC, or a disk
/// quota). The logger stopped writing at once and exited; the file is
/// readable up to its last complete chunk, and is not finalized.
pub const LOG_DISK_FULL: u8 = 3;
