//! What the pendulum-world examples share.

use capstep_balance::Params;

/// `Params::default()` with the overrides of `LIP_PUSH_PARAMS` (JSON, config
/// names); a bad value is reported and exits with code 2.
pub fn params_from_env() -> Params {
    match std::env::var("LIP_PUSH_PARAMS") {
        Ok(json) => match serde_json::from_str(&json) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("LIP_PUSH_PARAMS: {e}");
                std::process::exit(2);
            }
        },
        Err(_) => Params::default(),
    }
}
