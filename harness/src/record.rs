#![allow(non_snake_case)]
//! MCAP logs: one file per scenario with every mode under `/<mode>/…`, so
//! that Foxglove overlays the modes in one plot. Channels are JSON with JSON
//! schemas; log_time = publish_time = simulation time in ns.
//!
//! Topics per mode: `/<mode>/base` (per base coordinate `<joint>_torque`,
//! `_deflection`, `_rate`, `_predicted_reaction`), `/<mode>/joints` (`q`,
//! `qd`, `q_des`, `qd_des`, `tau`, `tau_ff`, `tau_fb`, each an object keyed by
//! joint name), `/<mode>/diagnostics` (the scalar signals), `/<mode>/tf`
//! (`foxglove.FrameTransforms`: every URDF link's pose in `world`, every 10 ms).
//! Metadata `scenario`: name, spec hash, overrides, git revision and the
//! resolved spec as TOML.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use serde_json::{json, Map, Value};

use crate::trace::{Channel, Signal, SignalKind, Trace};
use crate::validate::Scenario;

fn number_object(keys: &[String]) -> Value {
    let props: Map<String, Value> = keys.iter().map(|k| (k.clone(), json!({"type": "number"}))).collect();
    json!({"type": "object", "properties": props})
}

const FRAME_TRANSFORMS_SCHEMA: &str = r#"{
  "title": "foxglove.FrameTransforms",
  "type": "object",
  "properties": {
    "transforms": {
      "type": "array",
      "items": {
        "title": "foxglove.FrameTransform",
        "type": "object",
        "properties": {
          "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
          "parent_frame_id": {"type": "string"},
          "child_frame_id": {"type": "string"},
          "translation": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}},
          "rotation": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}
        }
      }
    }
  }
}"#;

fn ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// Write the MCAP of one scenario's runs (modes that failed are skipped).
pub fn write<W: Write + Seek>(
    out: W,
    sc: &Scenario,
    runs: &[(&str, &Trace)],
    git_revision: &str,
) -> Result<(), String> {
    let e = |e: mcap::McapError| e.to_string();
    let mut w = mcap::Writer::new(out).map_err(e)?;
    let L = &sc.layout;
    let signals = L.signals();
    let of_channel = |c: Channel| -> Vec<&Signal> { signals.iter().filter(|s| s.kind.channel() == c).collect() };
    let (base_sigs, diag_sigs) = (of_channel(Channel::Base), of_channel(Channel::Diagnostics));
    let base_keys: Vec<String> = base_sigs.iter().map(|s| s.name.clone()).collect();
    let diag_keys: Vec<String> = diag_sigs.iter().map(|s| s.name.clone()).collect();
    let families: Vec<SignalKind> =
        SignalKind::ALL.iter().copied().filter(|k| k.channel() == Channel::Joints).collect();
    let joint_obj = number_object(&L.actuated);
    let joints_schema = json!({
        "type": "object",
        "properties": families.iter().map(|f| (f.short().to_string(), joint_obj.clone())).collect::<Map<String, Value>>()
    });
    let s_base =
        w.add_schema("rns.BaseState", "jsonschema", number_object(&base_keys).to_string().as_bytes()).map_err(e)?;
    let s_joints = w.add_schema("rns.JointStates", "jsonschema", joints_schema.to_string().as_bytes()).map_err(e)?;
    let s_diag =
        w.add_schema("rns.Diagnostics", "jsonschema", number_object(&diag_keys).to_string().as_bytes()).map_err(e)?;
    let s_tf = w.add_schema("foxglove.FrameTransforms", "jsonschema", FRAME_TRANSFORMS_SCHEMA.as_bytes()).map_err(e)?;
    let no_meta = BTreeMap::new();

    let mut meta = BTreeMap::new();
    meta.insert("name".to_string(), sc.name.clone());
    meta.insert("spec_hash".to_string(), sc.spec_hash.clone());
    meta.insert("overrides".to_string(), sc.sets.join(" "));
    meta.insert("git_revision".to_string(), git_revision.to_string());
    meta.insert("spec".to_string(), toml::to_string(&sc.spec).unwrap_or_default());
    meta.insert("modes".to_string(), runs.iter().map(|(m, _)| *m).collect::<Vec<_>>().join(","));
    w.write_metadata(&mcap::records::Metadata { name: "scenario".into(), metadata: meta }).map_err(e)?;

    for (m, tr) in runs {
        let c_base = w.add_channel(s_base, &format!("/{m}/base"), "json", &no_meta).map_err(e)?;
        let c_joints = w.add_channel(s_joints, &format!("/{m}/joints"), "json", &no_meta).map_err(e)?;
        let c_diag = w.add_channel(s_diag, &format!("/{m}/diagnostics"), "json", &no_meta).map_err(e)?;
        let c_tf = w.add_channel(s_tf, &format!("/{m}/tf"), "json", &no_meta).map_err(e)?;
        let col = |name: &str| tr.index(name);
        let base_idx: Vec<Option<usize>> = base_keys.iter().map(|k| col(k)).collect();
        let diag_idx: Vec<Option<usize>> = diag_keys.iter().map(|k| col(k)).collect();
        let joint_idx: Vec<Vec<Option<usize>>> =
            families.iter().map(|f| L.actuated.iter().map(|j| col(&format!("{}[{j}]", f.short()))).collect()).collect();
        let value = |i: Option<usize>, k: usize| -> Value {
            i.and_then(|i| serde_json::Number::from_f64(tr.columns[i][k])).map(Value::Number).unwrap_or(Value::Null)
        };
        let mut seq = 0u32;
        let mut put = |w: &mut mcap::Writer<W>, ch: u16, t: f64, v: &Value| -> Result<(), String> {
            seq += 1;
            let hdr =
                mcap::records::MessageHeader { channel_id: ch, sequence: seq, log_time: ns(t), publish_time: ns(t) };
            w.write_to_known_channel(&hdr, v.to_string().as_bytes()).map_err(|x| x.to_string())
        };
        for k in 0..tr.len() {
            let t = tr.t[k];
            let b: Map<String, Value> =
                base_keys.iter().zip(&base_idx).map(|(n, i)| (n.clone(), value(*i, k))).collect();
            put(&mut w, c_base, t, &Value::Object(b))?;
            let d: Map<String, Value> =
                diag_keys.iter().zip(&diag_idx).map(|(n, i)| (n.clone(), value(*i, k))).collect();
            put(&mut w, c_diag, t, &Value::Object(d))?;
            let j: Map<String, Value> = families
                .iter()
                .zip(&joint_idx)
                .map(|(f, idx)| {
                    let o: Map<String, Value> =
                        L.actuated.iter().zip(idx).map(|(n, i)| (n.clone(), value(*i, k))).collect();
                    (f.short().to_string(), Value::Object(o))
                })
                .collect();
            put(&mut w, c_joints, t, &Value::Object(j))?;
        }
        for p in &tr.poses {
            let stamp = ns(p.t);
            let transforms: Vec<Value> = tr
                .links
                .iter()
                .zip(&p.poses)
                .map(|(link, (x, q))| {
                    json!({
                        "timestamp": {"sec": stamp / 1_000_000_000, "nsec": stamp % 1_000_000_000},
                        "parent_frame_id": "world",
                        "child_frame_id": link,
                        "translation": {"x": x[0], "y": x[1], "z": x[2]},
                        "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
                    })
                })
                .collect();
            put(&mut w, c_tf, p.t, &json!({ "transforms": transforms }))?;
        }
    }
    w.finish().map_err(e)?;
    Ok(())
}
