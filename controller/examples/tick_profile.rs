//! Run many control ticks of one configuration, for a profiler:
//! `valgrind --tool=callgrind --toggle-collect='*Controller::tick*'
//! target/release/examples/tick_profile <constant|predicted|dd|dynamics|crba|velocity> [ticks]`
//! (`predicted`: the constant-Kd tick and its predicted base reaction)
//! (instruction counts are repeatable on a shared machine; divide by the
//! tick count). The states are those of the tick bench: a 3 kHz path.

mod common;

use rns_controller::control::{KdFrom, KdPolicy, Measured, Reference};
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map(String::as_str).unwrap_or("constant");
    let ticks: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let (m, q0) = common::justin();
    let (nb, na) = (m.nb(), q0.len());
    let kd = match what {
        "dd" => KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled },
        _ => KdPolicy::Constant { kd: vec![20.0; na] },
    };
    let mut ctl = common::controller(&m, kd);
    let mut d = rns_controller::Data::new(&m);
    let mut ind = rns_controller::IndependentData::new(&m);
    let (base, qd_r, qdd_r) = (common::BASE, common::QD_R, common::QDD_R);
    // The bench's 3000 states of the 3 kHz path, made before the loop (so
    // that a profile of the whole run sees the ticks, not the path).
    const N: usize = common::N;
    let path = |i: usize| common::state(&q0, i);
    let states: Vec<_> = (0..N.min(ticks)).map(path).collect();
    let (mut qi, mut qdi) = (vec![0.0; nb + na], vec![0.0; nb + na]);
    let mut acc = 0.0;
    for i in 0..ticks {
        let t = i as f64 / 3000.0;
        let (q, qd, q_r) = &states[i % N];
        let (q, qd, q_r) = (q.as_slice(), qd.as_slice(), q_r.as_slice());
        if what == "crba" || what == "velocity" {
            // The dynamics bench's separate full-coordinate passes (for the fused call's ratio).
            let n = m.nq_full();
            let mut qf = vec![0.0; n];
            let mut qdf = vec![0.0; n];
            for k in 0..n.min(na) {
                qf[n - na + k] = q[k];
                qdf[n - na + k] = qd[k];
            }
            if what == "crba" {
                rns_controller::crba::crba(&m, &mut d, black_box(&qf));
                acc += d.H[(0, 0)];
            } else {
                rns_controller::velocity_term::velocity_term(&m, &mut d, black_box(&qf), &qdf, &qdf);
                acc += d.c[0];
            }
        } else if what == "dynamics" {
            // As the tick bench's dynamics-only call: its base state, no allocation.
            let (qi, qdi) = (&mut qi[..], &mut qdi[..]);
            qi[..nb].copy_from_slice(&base);
            qdi[..nb].copy_from_slice(&base);
            qi[nb..].copy_from_slice(q);
            qdi[nb..].copy_from_slice(qd);
            rns_controller::coupling::dynamics_independent(&m, &mut d, &mut ind, black_box(qi), qdi, qdi);
            acc += ind.c[0];
        } else {
            let meas = Measured { q, qd, base_q: &base, base_qd: &base };
            let r = Reference { q_r, qd_r: &qd_r, qdd_r: &qdd_r };
            acc += ctl.tick(t, black_box(&meas), &r).unwrap().tau[0];
            if what == "predicted" {
                acc += ctl.predict_base_reaction().unwrap().diagnostics.predicted_base_reaction[0];
            }
        }
    }
    println!("{acc}");
}
