//! MCAP read-back: a synthetic two-mode trace of the planar2 scenario is
//! written and read again: topics per mode, JSON schemas, log times equal to
//! simulation time, values, FrameTransforms per URDF link, and the metadata.

use std::collections::BTreeMap;
use std::path::Path;

use rns_harness::trace::{PoseSample, Trace};

#[test]
fn mcap_round_trip() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/planar2-reactionless.toml");
    let sc = rns_harness::validate::load(&spec, &[]).unwrap().remove(0);
    let names = sc.layout.signal_names();
    let mut traces = Vec::new();
    for (m, scale) in [("off", 1.0), ("rns", 0.5)] {
        let mut tr = Trace::new(names.clone(), 10);
        for k in 0..10 {
            let row: Vec<f64> = (0..names.len()).map(|i| scale * (k * 100 + i) as f64).collect();
            tr.push(k as f64 * 1e-3, &row);
        }
        tr.links = vec!["base_link".into(), "link1".into()];
        tr.poses.push(PoseSample { t: 0.0, poses: vec![([0.0, 0.0, 0.1], [0.0, 0.0, 0.0, 1.0]); 2] });
        traces.push((m, tr));
    }
    let refs: Vec<(&str, &Trace)> = traces.iter().map(|(m, t)| (*m, t)).collect();
    let mut buf = std::io::Cursor::new(Vec::new());
    rns_harness::record::write(&mut buf, &sc, &refs, "abc123").unwrap();
    let bytes = buf.into_inner();

    let mut count: BTreeMap<String, usize> = BTreeMap::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let topic = msg.channel.topic.clone();
        let schema = msg.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(msg.channel.message_encoding, "json");
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        if topic == "/rns/base" && msg.log_time == 3_000_000 {
            // Row 3 of the rns trace: base_torque is column 0 → 0.5 · 300.
            assert_eq!(v["base_torque"], 150.0);
        }
        if topic == "/off/joints" && msg.log_time == 0 {
            let i = names.iter().position(|n| n == "tau[joint2]").unwrap();
            assert_eq!(v["tau"]["joint2"], i as f64);
        }
        if topic.ends_with("/tf") {
            assert_eq!(schema.name, "foxglove.FrameTransforms");
            assert_eq!(v["transforms"][1]["child_frame_id"], "link1");
            assert_eq!(v["transforms"][0]["parent_frame_id"], "world");
        }
        *count.entry(topic).or_default() += 1;
    }
    for m in ["off", "rns"] {
        for (t, n) in [("base", 10), ("joints", 10), ("diagnostics", 10), ("tf", 1)] {
            assert_eq!(count.get(&format!("/{m}/{t}")), Some(&n), "{count:?}");
        }
    }
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "scenario");
    assert_eq!(meta.metadata["git_revision"], "abc123");
    assert_eq!(meta.metadata["name"], "planar2-reactionless");
    assert!(meta.metadata["spec"].contains("planar2"));
}
