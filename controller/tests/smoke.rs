use rns_controller::*;
#[test]
fn smoke() {
    for f in ["justin", "planar2", "ets7"] {
        let m = Model::load(format!("../models/{f}.toml")).unwrap_or_else(|e| panic!("{e}"));
        println!("{f}: nq_full {} nq {} nb {} mass {}", m.nq_full(), m.nq(), m.nb(), m.total_mass());
        println!("{:?}", m.joint_names());
        let mut d = Data::new(&m);
        let q = m.pose(if f == "justin" { "arms_extended" } else { "zero" }).unwrap().clone();
        coupling::expand_position(&m, q.as_slice(), &mut d.q_full);
        let qf = d.q_full.clone();
        kinematics::forward_kinematics(&m, &mut d, qf.as_slice());
        println!("com {:?} mass {}", d.com, d.mass);
        for l in ["right_hand", "left_hand", "head", "right_arm_link_1", "left_arm_link_1"] {
            if let Some(fr) = m.frame(l) {
                let (_, p) = kinematics::frame_pose(&m, &d, fr);
                println!("{l}: {:.4?}", p);
            }
        }
        crba::crba(&m, &mut d, qf.as_slice());
        println!("H diag {:.4?}", d.H.diagonal().as_slice());
    }
}
