//! The static base equilibrium the runs start from.

mod common;

use rns_controller::equilibrium::{base_equilibrium, EquilibriumError};
use rns_controller::{coupling, Data, IndependentData, Model, ModelOverrides};

fn model(name: &str, ov: &ModelOverrides) -> Model {
    Model::load_with(common::model_path(name), ov).unwrap()
}

#[test]
fn springs_balance_gravity_at_the_equilibrium() {
    let m = model("justin", &ModelOverrides::default());
    let q0 = m.pose("arms_extended").unwrap().clone();
    let q = base_equilibrium(&m, q0.as_slice()).unwrap();
    let mut d = Data::new(&m);
    let mut ind = IndependentData::new(&m);
    coupling::gravity_independent(&m, &mut d, &mut ind, &q);
    for (k, b) in m.base.iter().enumerate() {
        let spring = -b.stiffness * (q[k] - b.rest);
        // The spring torque holds the gravity load: residual measured ~1e-12 Nm on ~40 Nm.
        assert!((spring - ind.g[k]).abs() < 1e-8, "{}: spring {spring} vs gravity {}", b.joint, ind.g[k]);
    }
    assert!(q[1].abs() > 1e-5, "the pitch spring should deflect under the forward CoM, got {}", q[1]);
}

#[test]
fn a_free_base_without_gravity_stays_at_rest_and_with_gravity_is_an_error() {
    let m = model("ets7", &ModelOverrides::default());
    let q0 = m.pose("ready").unwrap().clone();
    let q = base_equilibrium(&m, q0.as_slice()).unwrap();
    assert_eq!(&q[..m.nb()], &q0.as_slice()[..m.nb()]);
    let heavy = model("ets7", &ModelOverrides { gravity: Some([0.0, 0.0, -9.81]), ..Default::default() });
    let e = base_equilibrium(&heavy, q0.as_slice()).unwrap_err();
    assert!(matches!(&e, EquilibriumError::Unsprung { joint, .. } if joint == "float_z"), "{e}");
    assert!(e.to_string().contains("no spring"), "{e}");
}
