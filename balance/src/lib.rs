//! capstep-balance: the closed-form balance controller of paper §VI–VII.
//!
//! Pure core: [`Balance::step`] maps the CoM state c relative to the support
//! foot, the support sign λ and the velocity command V to the step
//! parameters s, z, T, F, f_θ, τ. Two laws ([`Law`]): the paper's equations
//! literally, and capstep's improved default.
//!
//! [`pendulum_world`] closes the loop around the ideal 3D LIP (eq. 9) for
//! tests and examples; [`push`] runs push-recovery trials in it; [`eval`] is
//! the line protocol of `capstep balance-eval`.

pub mod controller;
pub mod eval;
pub mod lateral;
pub mod layer;
pub mod node;
pub mod nominal;
pub mod params;
pub mod pendulum_world;
pub mod push;
pub mod sagittal;
pub mod turn;

pub use controller::{Balance, BalanceInput, BalanceOutput};
pub use params::{Law, ParamError, Params};
