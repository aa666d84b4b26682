//! The models that existed before variant-declared base coordinates, locks
//! and chosen cables load to exactly the same Model: every body, frame,
//! coordinate, coupling, group and pose, and H, c, g (full and independent)
//! at a few states, compared bit for bit (f64 `{:?}` round-trips) with
//! `golden/existing_models.txt`, which was written by the loader before that
//! change (commit d145cff). `RNS_WRITE_GOLDEN=1` rewrites it.

use rand::Rng;
use rns_controller::{coupling, crba, gravity, velocity_term, Data, IndependentData, Model};
use std::fmt::Write;

fn dump(name: &str, out: &mut String) {
    let path = format!("{}/../models/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let m = Model::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let _ = writeln!(out, "model {} root {} gravity {:?}", m.name, m.root_link, m.gravity.as_slice());
    for b in &m.bodies {
        let _ = writeln!(
            out,
            "body {} {} parent {:?} {:?} axis {:?} E {:?} r {:?} m {:?} h {:?} I {:?} limit {:?}",
            b.joint,
            b.link,
            b.parent,
            b.joint_type,
            b.axis.as_slice(),
            b.X_tree.E.as_slice(),
            b.X_tree.r.as_slice(),
            b.inertia.m,
            b.inertia.h.as_slice(),
            b.inertia.I.as_slice(),
            (b.limit.lower, b.limit.upper, b.limit.effort, b.limit.velocity)
        );
    }
    for f in &m.frames {
        let _ =
            writeln!(out, "frame {} {:?} E {:?} r {:?}", f.link, f.body, f.X_body.E.as_slice(), f.X_body.r.as_slice());
    }
    for b in &m.base {
        let _ = writeln!(out, "base {} {} {:?} {:?} {:?}", b.index, b.joint, b.stiffness, b.damping, b.rest);
    }
    for c in &m.couplings {
        let _ = writeln!(out, "coupling {} {:?} {:?} {:?}", c.joint, c.sources, c.offset, c.cable);
    }
    let _ = writeln!(out, "independent {:?}\nS {:?}\nq_offset {:?}", m.independent, m.S_entries, m.q_offset.as_slice());
    for g in &m.groups {
        let _ = writeln!(out, "group {} {:?}", g.name, g.indices);
    }
    for (p, q) in &m.poses {
        let _ = writeln!(out, "pose {p} {:?}", q.as_slice());
    }
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(7);
    let mut d = Data::new(&m);
    let mut ind = IndependentData::new(&m);
    let mut states: Vec<Vec<f64>> = vec![vec![0.0; m.nq()]];
    states.extend(m.poses.values().map(|q| q.as_slice().to_vec()));
    for _ in 0..3 {
        states.push((0..m.nq()).map(|_| rng.random_range(-1.0..1.0)).collect());
    }
    for q in &states {
        let qd: Vec<f64> = (0..m.nq()).map(|_| rng.random_range(-1.0..1.0)).collect();
        coupling::crba_independent(&m, &mut d, &mut ind, q);
        coupling::gravity_independent(&m, &mut d, &mut ind, q);
        coupling::velocity_term_independent(&m, &mut d, &mut ind, q, &qd, &qd);
        let _ = writeln!(
            out,
            "q {q:?}\nH_ind {:?}\nc_ind {:?}\ng_ind {:?}",
            ind.H.as_slice(),
            ind.c.as_slice(),
            ind.g.as_slice()
        );
        let qf = ind.q_full.clone();
        let qdf = &m.S * nalgebra::DVector::from_column_slice(&qd);
        crba::crba(&m, &mut d, qf.as_slice());
        gravity::gravity(&m, &mut d, qf.as_slice());
        velocity_term::velocity_term(&m, &mut d, qf.as_slice(), qdf.as_slice(), qdf.as_slice());
        let _ = writeln!(out, "H {:?}\nc {:?}\ng {:?}", d.H.as_slice(), d.c.as_slice(), d.g.as_slice());
    }
}

#[test]
fn justin_planar2_ets7_load_to_the_same_model_bit_for_bit() {
    let mut out = String::new();
    for name in ["justin", "planar2", "ets7"] {
        dump(name, &mut out);
    }
    let golden = format!("{}/tests/golden/existing_models.txt", env!("CARGO_MANIFEST_DIR"));
    if std::env::var("RNS_WRITE_GOLDEN").is_ok() {
        std::fs::write(&golden, &out).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&golden).unwrap();
    for (k, (a, b)) in out.lines().zip(want.lines()).enumerate() {
        assert_eq!(a, b, "line {} of {golden} differs", k + 1);
    }
    assert_eq!(out.lines().count(), want.lines().count());
}
