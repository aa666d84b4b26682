//! Configuration errors are `ControlError::Config` naming the field, never a
//! panic; runtime input errors are `ControlError::Runtime`.

mod common;

use common::*;
use rns_controller::control::{ControlError, Controller, ControllerConfig, KdFrom, KdPolicy, Measured, Reference};

type Mutation = Box<dyn Fn(&mut ControllerConfig)>;

fn field_of(m: &rns_controller::Model, cfg: ControllerConfig) -> (String, String) {
    let v = Controller::validate(m, &cfg);
    match Controller::new(m.clone(), cfg) {
        Err(ControlError::Config(errs)) => {
            assert!(matches!(v, Err(ControlError::Config(_))), "validate and new agree");
            assert_eq!(errs.len(), 1, "one mutation, one error: {errs:?}");
            (errs[0].field.clone(), errs[0].to_string())
        }
        Err(e) => panic!("expected a Config error, got {e}"),
        Ok(_) => panic!("expected a Config error, got a controller"),
    }
}

#[test]
fn config_errors_name_the_field() {
    let m = justin();
    let ok = justin_config(&m, "rns", &["right_arm"], &["left_arm"]);
    assert!(Controller::validate(&m, &ok).is_ok());
    let cases: Vec<(&str, Mutation, &str)> = vec![
        ("kp", Box::new(|c| c.kp.pop().map(|_| ()).unwrap()), "16 values"),
        ("kp[3]", Box::new(|c| c.kp[3] = f64::NAN), "finite"),
        ("kp[0]", Box::new(|c| c.kp[0] = -1.0), "≥ 0"),
        ("kd.kd", Box::new(|c| c.kd = KdPolicy::Constant { kd: vec![1.0; 3] }), "3 values"),
        (
            "kd.kd[16]",
            Box::new(|c| c.kd = KdPolicy::Constant { kd: [vec![1.0; 16], vec![f64::INFINITY]].concat() }),
            "finite",
        ),
        ("kd.zeta", Box::new(|c| c.kd = KdPolicy::DoubleDiagonalization { zeta: 0.0, from: KdFrom::Scaled }), "> 0"),
        (
            "kd.zeta",
            Box::new(|c| c.kd = KdPolicy::DoubleDiagonalization { zeta: f64::NAN, from: KdFrom::Scaled }),
            "> 0",
        ),
        ("driven[0]", Box::new(|c| c.driven = vec!["rigth_arm".into()]), "did you mean `right_arm`"),
        ("compensating[1]", Box::new(|c| c.compensating.push("lef_arm".into())), "did you mean `left_arm`"),
        ("compensating[0]", Box::new(|c| c.compensating = vec!["right_arm".into()]), "both driven and compensating"),
        ("compensating[1]", Box::new(|c| c.compensating.push("left_arm".into())), "named twice"),
        ("compensating", Box::new(|c| c.compensating.clear()), "names no group"),
        ("driven", Box::new(|c| c.driven.clear()), "no group"),
        ("sigma_threshold", Box::new(|c| c.sigma_threshold = -1.0), "≥ 0"),
        ("period", Box::new(|c| c.period = 0.0), "> 0"),
        ("law", Box::new(|c| c.law = "rsn".into()), "did you mean `rns`"),
        (
            "law.rns_feedback.range_return_omega",
            Box::new(|c| {
                c.law = "rns_feedback".into();
                c.params = feedback_params(f64::NAN, 0.0);
            }),
            "finite",
        ),
        (
            "law.rns_feedback.momentum_gain",
            Box::new(|c| {
                c.law = "rns_feedback".into();
                c.params = feedback_params(1.0, -2.0);
            }),
            "≥ 0",
        ),
        (
            "law.rns_feedback",
            Box::new(|c| {
                c.law = "rns_feedback".into();
                c.params.insert("range_return_omegaa".into(), toml::Value::Float(1.0));
            }),
            "unknown field `range_return_omegaa`",
        ),
        ("nulled_base[0]", Box::new(|c| c.nulled_base = vec!["base_rol".into()]), "did you mean `base_roll`"),
    ];
    for (field, mutate, needle) in cases {
        let mut cfg = ok.clone();
        mutate(&mut cfg);
        let (f, msg) = field_of(&m, cfg);
        println!("{f}: {msg}");
        assert_eq!(f, field);
        assert!(msg.contains(needle), "{f}: message `{msg}` lacks `{needle}`");
    }
}

#[test]
fn runtime_input_errors_are_reported_not_panicked() {
    let m = justin();
    let mut ctl = Controller::new(m.clone(), justin_config(&m, "rns", &["right_arm"], &["left_arm"])).unwrap();
    let q = vec![0.0; 17];
    let r7 = [0.0; 7];
    let good_ref = Reference { q_r: &r7, qd_r: &r7, qdd_r: &r7 };
    let short = Measured { q: &q[..16], qd: &q, base_q: &[0.0; 2], base_qd: &[0.0; 2] };
    let nan = [f64::NAN, 0.0];
    let bad_base = Measured { q: &q, qd: &q, base_q: &nan, base_qd: &[0.0; 2] };
    let good = Measured { q: &q, qd: &q, base_q: &[0.0; 2], base_qd: &[0.0; 2] };
    for (meas, r, needle) in [
        (&short, &good_ref, "measured.q has length 16"),
        (&bad_base, &good_ref, "measured.base_q[0] is not finite"),
        (&good, &Reference { q_r: &r7[..6], qd_r: &r7, qdd_r: &r7 }, "reference.q_r has length 6"),
    ] {
        match ctl.tick(0.5, meas, r) {
            Err(ControlError::Runtime { t, message }) => {
                assert_eq!(t, 0.5);
                assert!(message.contains(needle), "`{message}` lacks `{needle}`");
            }
            other => panic!("expected a runtime error, got {:?}", other.map(|o| o.tau.clone())),
        }
    }
    assert!(ctl.tick(0.5, &good, &good_ref).is_ok());
}
