//! capstep-balance: the closed-form balance controller of paper §VI–VII.
//!
//! Pure core: [`Balance::step`] maps the CoM state c relative to the support
//! foot, the support sign λ and the velocity command V to the step
//! parameters s, z, T, F, f_θ, τ. Two laws ([`Law`]): the paper's equations
//! literally, and capstep's improved default.
//!
//! [`pendulum_world`] closes the loop around the ideal 3D LIP (eq. 9) for
//! tests and examples; [`push`] runs push-recovery trials in it; [`eval`] is
//! the line protocol of `capstep balance-eval`; [`capturability`] bounds the
//! lateral pushes any law can capture under the same limits.
//!
//! What capstep's law changes (details in each module):
//! - nominal ([`nominal`]): the sagittal half step is half of the real step
//!   duration τ_δ + τ_ξ, so the nominal is a z = 0 limit cycle for any V_y
//!   (the paper's τ of (15) is not when V_y ≠ 0); ξ is solved so that the
//!   gait's mean lateral speed equals V_y, and the apex speed so that the
//!   mean sagittal speed equals V_x;
//! - lateral ZMP ([`lateral`]): (16) smoothly regularised instead of a hard
//!   inhibition window, and kept where a support exchange exists (below the
//!   lateral capture point, reaching s_y within the step-time budget), else
//!   on the foot's outer edge; a CoM that falls over the support foot (its
//!   capture point beyond that edge) gets the next foot as close as the
//!   separation allows, `step_y[0]` (as the best sequence of
//!   [`capturability`] does);
//! - sagittal ([`sagittal`]): the capture step (deadbeat on the capture
//!   point of the next step) instead of (24), and a step before the capture
//!   step would leave the leg's reach;
//! - turning ([`turn`]): the paper has no formula; the feet open towards the
//!   turn by V_θ times the last two steps' duration.

pub mod capturability;
pub mod controller;
pub mod eval;
pub mod grade;
pub mod lateral;
pub mod layer;
#[cfg(feature = "node")]
pub mod node;
pub mod nominal;
pub mod params;
pub mod pendulum_world;
pub mod push;
pub mod sagittal;
pub mod turn;

pub use controller::{Balance, BalanceInput, BalanceOutput};
pub use params::{Law, ParamError, Params};
