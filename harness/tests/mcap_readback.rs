//! MCAP read-back with the mcap crate's reader, on real runs: zstd chunks,
//! topics and schemas per mode, log times equal to simulation time, values
//! at 6 significant digits, the joints at the log rate and the base at every
//! tick, one URDF per mode (attachment and `/<mode>/robot_description`) whose
//! link names are exactly that mode's frame ids, no frame shared between
//! modes and no self-transform, the metadata, byte-for-byte determinism, and
//! a size bound on a Justin scenario.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use rns_harness::record::LogOptions;
use rns_harness::validate::Scenario;

fn load(spec: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs").join(spec);
    rns_harness::validate::load(&path, &[]).unwrap().remove(0)
}

fn record(sc: &Scenario, log: &LogOptions) -> (Vec<rns_harness::runner::Run>, Vec<u8>) {
    let reg = rns_controller::control::Registry::builtin();
    let watch = rns_harness::runner::Watch { log: Some(*log), ..rns_harness::runner::Watch::quiet() };
    let runs = rns_harness::runner::run_all_watched(std::slice::from_ref(sc), 0, &reg, &watch).remove(0);
    let logs: Vec<(&str, &rns_harness::spool::Log)> =
        runs.iter().map(|r| (r.mode.as_str(), r.log.as_ref().unwrap())).collect();
    let buf = rns_harness::record::write(std::io::Cursor::new(Vec::new()), sc, &logs, "abc123", log).unwrap();
    (runs, buf.into_inner())
}

/// The link names of a URDF.
fn urdf_links(urdf: &str) -> BTreeSet<String> {
    let doc = roxmltree::Document::parse(urdf).unwrap();
    doc.root_element()
        .children()
        .filter(|n| n.has_tag_name("link"))
        .map(|n| n.attribute("name").unwrap().to_string())
        .collect()
}

#[test]
fn planar2_log_reads_back() {
    let sc = load("planar2-reactionless.toml");
    let (runs, bytes) = record(&sc, &LogOptions::default());
    let ticks = runs[0].trace.as_ref().unwrap().len();
    let every = LogOptions::default().every(sc.period);
    assert_eq!(every, 40, "25 Hz at a 1 kHz control rate");

    // Compression: every chunk is zstd.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    assert!(!summary.chunk_indexes.is_empty());
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
        assert!(c.compressed_size < c.uncompressed_size, "{c:?}");
    }

    // One URDF per mode, its links prefixed with the mode.
    let mut attached: BTreeMap<String, String> = BTreeMap::new();
    for a in &summary.attachment_indexes {
        let att = mcap::read::attachment(&bytes, a).unwrap();
        assert_eq!(att.media_type, "application/xml");
        attached.insert(att.name.clone(), String::from_utf8(att.data.into_owned()).unwrap());
    }
    assert_eq!(attached.keys().map(String::as_str).collect::<Vec<_>>(), ["off/robot.urdf", "rns/robot.urdf"]);
    let original = urdf_links(&std::fs::read_to_string(&sc.truth.urdf_path).unwrap());
    for m in ["off", "rns"] {
        let links = urdf_links(&attached[&format!("{m}/robot.urdf")]);
        let expected: BTreeSet<String> = original.iter().map(|l| format!("{m}/{l}")).collect();
        assert_eq!(links, expected);
    }

    let names = sc.layout.signal_names();
    let col = |mode: usize, name: &str| runs[mode].trace.as_ref().unwrap().signal(name).unwrap().to_vec();
    let mut count: BTreeMap<String, usize> = BTreeMap::new();
    let mut frames: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut checked_values = 0;
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let topic = msg.channel.topic.clone();
        let (mode, channel) = topic[1..].split_once('/').unwrap();
        let schema = msg.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(msg.channel.message_encoding, "json");
        assert_eq!(msg.log_time, msg.publish_time);
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        let m = ["off", "rns"].iter().position(|x| *x == mode).unwrap();
        let k = (msg.log_time as f64 * 1e-6).round() as usize; // tick index at 1 kHz
        match channel {
            "base" => {
                let want = col(m, "base_torque")[k];
                let got = v["base_torque"].as_f64().unwrap();
                assert!(v.get("base_deflection").is_none() && v.get("base_torque_change").is_none());
                // 6 significant digits: rounding at the sixth digit, ≤ 5e-6 relative.
                assert!((got - want).abs() <= 5e-6 * want.abs(), "{got} vs {want}");
                checked_values += 1;
            }
            "joints" => {
                assert_eq!(k % every, 0, "joints at the log rate");
                let want = col(m, "tau[joint2]")[k];
                let got = v["tau"]["joint2"].as_f64().unwrap();
                assert!((got - want).abs() <= 5e-6 * want.abs(), "{got} vs {want}");
                assert!(names.iter().any(|n| n == "q_des[joint1]") && v["q_des"]["joint1"].is_number());
            }
            "diagnostics" => {
                assert_eq!(k % every, 0, "diagnostics at the log rate");
                assert!(
                    v["hbc_sigma_min"].is_number()
                        && v["base_deflection"].is_number()
                        && v["base_rate"].is_number()
                        && v["base_torque_change"].is_number()
                        && v["base_predicted_reaction"].is_number()
                );
            }
            "robot_description" => {
                assert_eq!(schema.name, "std_msgs/String");
                assert_eq!(v["data"].as_str().unwrap(), attached[&format!("{mode}/robot.urdf")]);
            }
            "tf" => {
                assert_eq!(schema.name, "foxglove.FrameTransforms");
                for tf in v["transforms"].as_array().unwrap() {
                    let (parent, child) =
                        (tf["parent_frame_id"].as_str().unwrap(), tf["child_frame_id"].as_str().unwrap());
                    assert_eq!(parent, "world");
                    assert_ne!(parent, child, "a self-transform");
                    frames.entry(mode.to_string()).or_default().insert(child.to_string());
                }
            }
            other => panic!("unexpected channel {other}"),
        }
        *count.entry(topic).or_default() += 1;
    }
    assert_eq!(checked_values, 2 * ticks);
    let tf_every = LogOptions::default().tf_every(rns_harness::trace::POSE_PERIOD);
    assert_eq!(tf_every, 10, "tf at 10 Hz from poses every 10 ms");
    let tf_messages = runs[0].log.as_ref().unwrap().pose_samples.div_ceil(tf_every);
    for m in ["off", "rns"] {
        let want = [
            ("base", ticks),
            ("joints", ticks.div_ceil(every)),
            ("diagnostics", ticks.div_ceil(every)),
            ("tf", tf_messages),
            ("robot_description", 1),
        ];
        for (t, n) in want {
            assert_eq!(count.get(&format!("/{m}/{t}")), Some(&n), "{m}/{t}: {count:?}");
        }
        // The mode's frames are exactly its URDF's links.
        assert_eq!(frames[m], urdf_links(&attached[&format!("{m}/robot.urdf")]), "{m}");
    }
    assert!(frames["off"].is_disjoint(&frames["rns"]), "modes share a frame id");

    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "scenario");
    assert_eq!(meta.metadata["git_revision"], "abc123");
    assert_eq!(meta.metadata["name"], "planar2-reactionless");
    assert_eq!(meta.metadata["modes"], "off,rns");
    assert_eq!(meta.metadata["joints_rate_hz"], "25");
    assert!(meta.metadata["spec"].contains("planar2"));
}

#[test]
fn full_rate_is_one_flag_away_and_the_file_is_deterministic() {
    let sc = load("planar2-reactionless.toml");
    let full = LogOptions::parse_rate("full").unwrap();
    let (runs, a) = record(&sc, &full);
    let (_, b) = record(&sc, &full);
    assert_eq!(a, b, "the same runs give the same bytes (summary order included)");
    let ticks = runs[0].trace.as_ref().unwrap().len();
    let poses = runs[0].log.as_ref().unwrap().pose_samples;
    let summary = mcap::Summary::read(&a).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    let per_channel: BTreeMap<&str, u64> = summary
        .channels
        .values()
        .map(|c| (c.topic.as_str(), stats.channel_message_counts.get(&c.id).copied().unwrap_or(0)))
        .collect();
    assert_eq!(per_channel["/rns/joints"], ticks as u64);
    assert_eq!(per_channel["/rns/tf"], poses as u64);
}

/// Size at the defaults, on a Justin scenario: its modes of 1.5 s each.
/// Measured 0.50 MB with four modes (0.083 MB per simulated mode-second:
/// base torque and dynamic torque at 1 kHz, joints and diagnostics at 25 Hz,
/// tf at 10 Hz, 6 significant digits, zstd level 9; the JSON of 1 kHz float64
/// without compression was 27 MB for three modes).
/// The bound, 0.2 MB per mode-second, is 1.5× the size at the earlier defaults (50 Hz, float32 text); the whole
/// verify output is bounded by `cargo xtask verify` itself (60 MB).
#[test]
fn a_justin_log_stays_small() {
    let sc = load("paper-set2-left-arm.toml");
    let (runs, bytes) = record(&sc, &LogOptions::default());
    let mode_seconds: f64 = runs.iter().map(|r| r.trace.as_ref().unwrap().t.last().unwrap()).sum();
    assert!(mode_seconds > 4.0, "the test is not exercising at least three 1.5 s modes: {mode_seconds}");
    let per = bytes.len() as f64 / mode_seconds;
    println!("{} bytes, {:.0} bytes per mode-second", bytes.len(), per);
    assert!(per < 0.2e6, "{} bytes for {mode_seconds} mode-seconds", bytes.len());
}
