//! The simulator's parameters as the launcher passes them (`--params-json`):
//! the `[process.simulator.params]` table of the committed launch.toml must
//! deserialize into `SimConfig`, and unknown keys must be rejected.

use capstep_simulator::SimConfig;

#[test]
fn launch_toml_simulator_params_are_a_valid_sim_config() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../launch.toml");
    let text = std::fs::read_to_string(path).expect("launch.toml");
    let doc: serde_json::Value = toml::from_str(&text).expect("launch.toml parses");
    let params = doc["process"]["simulator"]["params"].clone();
    assert!(
        params.is_object(),
        "launch.toml has [process.simulator.params]"
    );
    let cfg: SimConfig = serde_json::from_value(params.clone()).expect("known keys only");
    cfg.validate().expect("values in range");
    // Every key given in the file took effect.
    if let Some(kp) = params["kp"].as_f64() {
        assert_eq!(cfg.kp, kp);
    }
    if let Some(n) = params["solver_iterations"].as_u64() {
        assert_eq!(cfg.solver_iterations as u64, n);
    }
}

#[test]
fn unknown_parameters_are_rejected_by_name() {
    let e = serde_json::from_str::<SimConfig>(r#"{"kp": 300, "kq": 1}"#).unwrap_err();
    assert!(e.to_string().contains("kq"), "{e}");
    let e = serde_json::from_str::<SimConfig>(r#"{"noise": {"q_sdt": 1}}"#).unwrap_err();
    assert!(e.to_string().contains("q_sdt"), "{e}");
    let cfg: SimConfig = serde_json::from_str(r#"{"kp": 300, "noise": {"seed": 4}}"#).unwrap();
    assert_eq!(
        (cfg.kp, cfg.noise.seed, cfg.kd),
        (300.0, 4, SimConfig::default().kd)
    );
}
