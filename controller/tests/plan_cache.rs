//! control/plan_cache.rs: a plan is shared by inputs that are equal in
//! every field (the preview's identity included), and by nothing else.
mod common;

use std::sync::Arc;

use common::model;
use rns_controller::control::holonomy_plan::{self, PlanInput};
use rns_controller::control::{plan_cache, Preview};
use rns_controller::partition::Partition;

#[test]
fn a_plan_is_shared_by_equal_inputs_only() {
    let m = model("ets7-redundant");
    let q0 = m.pose("ready").unwrap().as_slice().to_vec();
    let p = Partition::new(&m, &["arm_wrist"], &["arm_proximal"]).unwrap();
    let (q5, q6) = (q0[p.r[0]], q0[p.r[1]]);
    // Joint 5 by 20° in 0.3 s from t = 0.05 (cubic), joint 6 at rest.
    let reference = common::cubic_then_hold(q5, q6, (0.05, 0.3, 20f64.to_radians()));
    let identity = format!("cubic 20 deg from {q5:?}, hold {q6:?} (plan_cache test)");
    let preview = Preview { period: 1e-3, ticks: 500, reference: &reference, identity: Some(&identity) };
    let anonymous = Preview { identity: None, ..preview };
    let rows = [3, 4, 5];
    let input = |preview, q0| PlanInput {
        model: &m,
        partition: &p,
        rows: &rows,
        q0,
        preview,
        basis: 2,
        starts: 1,
        seed: 11,
        speed_weight: 1e-3,
    };
    let first = plan_cache::plan(&input(&preview, &q0)).unwrap();
    let again = plan_cache::plan(&input(&preview, &q0)).unwrap();
    assert!(Arc::ptr_eq(&first, &again), "an equal input shares the plan");
    // The shared plan is the planner's own, bit for bit.
    let direct = holonomy_plan::plan(&input(&preview, &q0)).unwrap();
    assert_eq!((first.q.clone(), first.qd.clone(), first.qdd.clone()), (direct.q, direct.qd, direct.qdd));
    // One bit of one start coordinate is another input.
    let mut nudged = q0.clone();
    nudged[p.c[0]] = f64::from_bits(nudged[p.c[0]].to_bits() + 1);
    let other = plan_cache::plan(&input(&preview, &nudged)).unwrap();
    assert!(!Arc::ptr_eq(&first, &other));
    // Without an identity nothing is shared.
    let a = plan_cache::plan(&input(&anonymous, &q0)).unwrap();
    let b = plan_cache::plan(&input(&anonymous, &q0)).unwrap();
    assert!(!Arc::ptr_eq(&a, &b) && !Arc::ptr_eq(&a, &first));
    assert_eq!(a.q, first.q, "the same plan, computed again");
}
