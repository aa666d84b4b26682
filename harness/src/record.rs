#![allow(non_snake_case)]
//! MCAP logs for Foxglove: one file per scenario with every mode under
//! `/<mode>/…`, so that Foxglove overlays the modes in one plot and shows
//! their robots side by side as ghosts in one 3D scene.
//!
//! **Channels** (JSON messages with JSON schemas; log_time = publish_time =
//! simulation time in ns), per mode:
//! - `/<mode>/base`: per sprung base coordinate `<joint>_torque` and
//!   `_dynamic_torque` at **every control tick** (the base reaction is what
//!   the scenarios are about); the torque change and the predicted reaction
//!   go with the diagnostics.
//! - `/<mode>/joints`: `q`, `qd`, `q_des`, `qd_des`, `tau`, `tau_ff`,
//!   `tau_fb`, each an object keyed by joint name, and
//!   `/<mode>/diagnostics` (the scalar signals, and per base coordinate
//!   `<joint>_deflection`, `_rate`, `_torque_change` and
//!   `_predicted_reaction`): at [`LogOptions::rate`]
//!   (default [`DEFAULT_LOG_RATE`] Hz, every tick with `--log-rate full`).
//! - `/<mode>/tf` (`foxglove.FrameTransforms`, at most [`TF_RATE`] Hz): every URDF
//!   link's pose, frame id `<mode>/<link>`, parent `world`: the modes share
//!   one world and never a frame, and no frame is its own parent.
//! - `/<mode>/robot_description` (`std_msgs/String`, once at t = 0): the
//!   robot's URDF with every link renamed `<mode>/<link>`, the same text as
//!   the attachment `<mode>/robot.urdf`. Foxglove's URDF layer applies no
//!   frame prefix, so one URDF per mode is what lets it draw each mode's
//!   robot on that mode's frames.
//!
//! Metadata `scenario`: name, spec hash, overrides, git revision, the
//! resolved spec as TOML, the modes and the logging rates.
//!
//! **Size.** Chunks are zstd-compressed. A float64 in JSON text costs about
//! as much after compression as its 8 raw bytes, so the size is set by the
//! number of values: at 1 kHz the joints (7 families × every actuated joint)
//! dominate, hence their lower default rate. Measured on the full verify
//! (72 cases): with joints at 100 Hz, tf at 50 Hz and the whole base state
//! at 1 kHz the logs took 59.6 MB, about a third each base, joints and tf
//! (uncompressed JSON of paper-set2-left-arm: 1.60, 1.54 and 1.47 MB);
//! halving the joints' and tf's rates left 45.5 MB; the base deflection and
//! rate at the log rate, see docs/spec-format.md. With the reactionless-return
//! modes and specs (101 cases) the whole verify wrote 86.2 MB, most of it the
//! base channel at 1 kHz (paper-set3-settle: 6.4 MB at the default rate,
//! 4.6 MB with joints at 10 Hz); the base channel now carries the two torques
//! only (the torque change is the torque minus a constant, and the predicted
//! reaction is the controller's), the other two at the log rate; the
//! default joints/diagnostics rate is 25 Hz and tf 10 Hz, and numbers are
//! logged to 6 significant digits ([`push_number`]): 55.5 MB in all
//! (MCAP 38.5, figures 6.7, index.html 7.0, the rest 3.4), under the 60 MB
//! bound. At 113 cases it reached 61.3 MB (MCAP 42.1); the message index
//! records (16 bytes per message, outside the compressed chunks: 102 of a
//! 242 kB two-mode ETS-VII log) are now left out, which gave 51.1 MB (MCAP
//! 31.8, figures 7.6, index.html 7.9, the rest 3.7).
//!
//! **Incremental.** [`Recorder`] is fed as a run goes: [`Recorder::begin_mode`],
//! then [`Recorder::sample`] per control tick (the row in the layout's signal
//! order) and [`Recorder::poses`] per pose sample, [`Recorder::end_mode`];
//! [`Recorder::finish`] writes the summary. It holds one mode's channel ids
//! and counters, never the samples. [`write()`] feeds it whole traces.
//! The file is deterministic: the same runs give the same bytes.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use serde_json::{json, Map, Value};

use crate::spool::Log;
use crate::trace::{Channel, PoseSample, SignalKind};
use crate::validate::Scenario;

/// Default rate of the joints and diagnostics channels, Hz.
pub const DEFAULT_LOG_RATE: f64 = 25.0;

/// Highest rate of the `tf` channel unless the log is at full rate, Hz
/// (Foxglove interpolates transforms between messages).
pub const TF_RATE: f64 = 10.0;

/// What the log holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogOptions {
    /// Rate of the joints and diagnostics channels, Hz; `None`: every control
    /// tick. Rates at or above the control rate log every tick.
    pub rate: Option<f64>,
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions { rate: Some(DEFAULT_LOG_RATE) }
    }
}

impl LogOptions {
    /// `full` or a rate in Hz (> 0, finite), as `--log-rate` takes it.
    pub fn parse_rate(s: &str) -> Result<LogOptions, String> {
        if s.trim() == "full" {
            return Ok(LogOptions { rate: None });
        }
        match s.trim().parse::<f64>() {
            Ok(r) if r.is_finite() && r > 0.0 => Ok(LogOptions { rate: Some(r) }),
            _ => Err(format!("`{s}`: expected a rate in Hz (> 0) or `full`")),
        }
    }

    /// Control ticks between two joints/diagnostics messages.
    pub fn every(&self, period: f64) -> usize {
        match self.rate {
            None => 1,
            Some(r) => ((1.0 / (r * period)).round() as usize).max(1),
        }
    }

    /// Pose samples (one every `pose_period` s) between two `tf` messages:
    /// at most [`TF_RATE`] (or the log rate, if lower), every sample at full rate.
    pub fn tf_every(&self, pose_period: f64) -> usize {
        match self.rate {
            None => 1,
            Some(r) => ((1.0 / (r.min(TF_RATE) * pose_period)).round() as usize).max(1),
        }
    }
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

const STRING_SCHEMA: &str =
    r#"{"title": "std_msgs/String", "type": "object", "properties": {"data": {"type": "string"}}}"#;

/// The world frame every mode's frames hang from.
pub const WORLD: &str = "world";

fn ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn number_object(keys: &[String]) -> Value {
    let props: Map<String, Value> = keys.iter().map(|k| (k.clone(), json!({"type": "number"}))).collect();
    json!({"type": "object", "properties": props})
}

/// Append `v` as a JSON number rounded to [`LOG_DIGITS`] significant digits
/// (relative error ≤ 5e-6), `null` when not finite. The plants agree with
/// the converged reference to about 1e-3 of a peak (harness/src/plant/mod.rs),
/// so the log loses nothing the physics knows; the goldens keep full
/// precision. Six digits instead of float32's shortest text (up to nine)
/// cut the whole verify's logs from 44.0 to 38.5 MB (record.rs module doc).
pub fn push_number(out: &mut String, v: f64) {
    use std::fmt::Write as _;
    let _ = if !v.is_finite() {
        write!(out, "null")
    } else if v == 0.0 {
        write!(out, "0")
    } else {
        let r: f64 = format!("{v:.*e}", LOG_DIGITS - 1).parse().unwrap_or(v);
        if (1e-4..1e7).contains(&r.abs()) {
            write!(out, "{r}")
        } else {
            write!(out, "{r:e}")
        }
    };
}

/// Significant digits of a logged number.
pub const LOG_DIGITS: usize = 6;

/// A JSON object of numbers, keys already JSON-quoted.
fn push_object(out: &mut String, keys: &[(String, usize)], row: &[f64]) {
    out.push('{');
    for (n, (key, i)) in keys.iter().enumerate() {
        if n > 0 {
            out.push(',');
        }
        out.push_str(key);
        out.push(':');
        push_number(out, row[*i]);
    }
    out.push('}');
}

fn quoted(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

fn mcap_err(e: mcap::McapError) -> String {
    format!("MCAP: {e}")
}

/// The frame id of a link in a mode: `<mode>/<link>`.
pub fn frame_id(mode: &str, link: &str) -> String {
    format!("{mode}/{link}")
}

/// The URDF with every link renamed `<prefix><link>` (the `name` of each
/// `<link>`, the `link` of each joint's `<parent>` and `<child>`); the rest
/// of the text is kept byte for byte.
pub fn prefixed_urdf(urdf: &str, prefix: &str) -> Result<String, String> {
    let doc = roxmltree::Document::parse(urdf).map_err(|e| format!("URDF: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(format!("URDF: the root element is <{}>, expected <robot>", root.tag_name().name()));
    }
    let mut at: Vec<usize> = Vec::new();
    for el in root.children().filter(|n| n.is_element()) {
        match el.tag_name().name() {
            "link" => at.extend(el.attribute_node("name").map(|a| a.range_value().start)),
            "joint" => {
                for end in el.children().filter(|n| n.is_element() && matches!(n.tag_name().name(), "parent" | "child"))
                {
                    at.extend(end.attribute_node("link").map(|a| a.range_value().start));
                }
            }
            _ => {}
        }
    }
    at.sort_unstable();
    let mut out = String::with_capacity(urdf.len() + at.len() * prefix.len());
    let mut from = 0;
    for i in at {
        out.push_str(&urdf[from..i]);
        out.push_str(prefix);
        from = i;
    }
    out.push_str(&urdf[from..]);
    Ok(out)
}

/// Which columns of a tick's row go into which message: (key, column).
struct Columns {
    base: Vec<(String, usize)>,
    diagnostics: Vec<(String, usize)>,
    /// Per family (`q`, `tau`, ...), keyed by joint.
    joints: Vec<(&'static str, Vec<(String, usize)>)>,
    width: usize,
}

impl Columns {
    fn of(sc: &Scenario) -> Columns {
        let signals = sc.layout.signals();
        let on = |c: Channel| -> Vec<(String, usize)> {
            signals
                .iter()
                .enumerate()
                .filter(|(_, s)| s.kind.channel() == c)
                .map(|(i, s)| (s.name.clone(), i))
                .collect()
        };
        let joints = SignalKind::ALL
            .iter()
            .filter(|k| k.channel() == Channel::Joints)
            .map(|&k| {
                let cols =
                    signals.iter().enumerate().filter(|(_, s)| s.kind == k).map(|(i, s)| (s.of.clone(), i)).collect();
                (k.short(), cols)
            })
            .collect();
        Columns { base: on(Channel::Base), diagnostics: on(Channel::Diagnostics), joints, width: signals.len() }
    }

    /// The same with every key JSON-quoted, for writing messages.
    fn quoted(&self) -> Columns {
        let q = |v: &[(String, usize)]| v.iter().map(|(k, i)| (quoted(k), *i)).collect();
        Columns {
            base: q(&self.base),
            diagnostics: q(&self.diagnostics),
            joints: self.joints.iter().map(|(f, c)| (*f, q(c))).collect(),
            width: self.width,
        }
    }
}

struct Schemas {
    base: u16,
    joints: u16,
    diagnostics: u16,
    tf: u16,
    string: u16,
}

/// The channels and counters of the mode being written.
struct ModeLog {
    name: String,
    base: u16,
    joints: u16,
    diagnostics: u16,
    tf: u16,
    /// Control ticks and pose samples seen.
    ticks: usize,
    pose_samples: usize,
    /// Per channel message sequence numbers.
    seq: BTreeMap<u16, u32>,
}

/// An MCAP log being written; see the module doc for the order of calls.
pub struct Recorder<W: Write + Seek> {
    w: mcap::Writer<W>,
    columns: Columns,
    links: Vec<String>,
    urdf: String,
    schemas: Schemas,
    every: usize,
    tf_every: usize,
    /// Reused message buffer.
    text: String,
    meta: BTreeMap<String, String>,
    modes: Vec<String>,
    current: Option<ModeLog>,
}

impl<W: Write + Seek> Recorder<W> {
    /// Start a log of `sc` (reads the scenario's URDF for the robot descriptions).
    pub fn new(out: W, sc: &Scenario, git_revision: &str, opts: &LogOptions) -> Result<Recorder<W>, String> {
        let urdf_path = &sc.truth.urdf_path;
        let urdf = std::fs::read_to_string(urdf_path).map_err(|e| format!("{}: {e}", urdf_path.display()))?;
        prefixed_urdf(&urdf, "")?;
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(9)
            .chunk_size(Some(4 << 20))
            // No message index records (optional in the MCAP format): 16
            // bytes per message outside the compressed chunks, about a third
            // of every log (see **Size**); readers find messages through the
            // chunk indexes and read the chunk.
            .emit_message_indexes(false)
            .library(format!("rns-harness {}", env!("CARGO_PKG_VERSION")));
        let mut w = mcap::Writer::with_options(out, options).map_err(mcap_err)?;
        let columns = Columns::of(sc);
        let keys = |v: &[(String, usize)]| v.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>();
        let joints_schema = json!({
            "type": "object",
            "properties": columns.joints.iter().map(|(f, cols)| (f.to_string(), number_object(&keys(cols)))).collect::<Map<String, Value>>()
        });
        let schema =
            |w: &mut mcap::Writer<W>, name: &str, data: &str| w.add_schema(name, "jsonschema", data.as_bytes());
        let schemas = Schemas {
            base: schema(&mut w, "rns.BaseState", &number_object(&keys(&columns.base)).to_string())
                .map_err(mcap_err)?,
            joints: schema(&mut w, "rns.JointStates", &joints_schema.to_string()).map_err(mcap_err)?,
            diagnostics: schema(&mut w, "rns.Diagnostics", &number_object(&keys(&columns.diagnostics)).to_string())
                .map_err(mcap_err)?,
            tf: schema(&mut w, "foxglove.FrameTransforms", FRAME_TRANSFORMS_SCHEMA).map_err(mcap_err)?,
            string: schema(&mut w, "std_msgs/String", STRING_SCHEMA).map_err(mcap_err)?,
        };
        let every = opts.every(sc.period);
        let tf_every = opts.tf_every(crate::trace::POSE_PERIOD);
        let mut meta = BTreeMap::new();
        meta.insert("name".to_string(), sc.name.clone());
        meta.insert("spec_hash".to_string(), sc.spec_hash.clone());
        meta.insert("overrides".to_string(), sc.sets.join(" "));
        meta.insert("git_revision".to_string(), git_revision.to_string());
        meta.insert("spec".to_string(), toml::to_string(&sc.spec).unwrap_or_default());
        meta.insert("base_rate_hz".to_string(), format!("{}", 1.0 / sc.period));
        meta.insert("joints_rate_hz".to_string(), format!("{}", 1.0 / (every as f64 * sc.period)));
        meta.insert("tf_rate_hz".to_string(), format!("{}", 1.0 / (tf_every as f64 * crate::trace::POSE_PERIOD)));
        meta.insert("precision".to_string(), "6 significant digits".into());
        Ok(Recorder {
            w,
            columns: columns.quoted(),
            links: sc.truth.frames.iter().map(|f| f.link.clone()).collect(),
            urdf,
            schemas,
            every,
            tf_every,
            text: String::new(),
            meta,
            modes: Vec::new(),
            current: None,
        })
    }

    /// The URDF links whose poses [`Recorder::poses`] takes, in order.
    pub fn links(&self) -> &[String] {
        &self.links
    }

    /// Start a mode: its channels, its robot description and URDF attachment.
    pub fn begin_mode(&mut self, mode: &str) -> Result<(), String> {
        if let Some(m) = &self.current {
            return Err(format!("MCAP: mode `{}` is still open", m.name));
        }
        if self.modes.iter().any(|m| m == mode) {
            return Err(format!("MCAP: mode `{mode}` was already written"));
        }
        let no_meta = BTreeMap::new();
        let mut channel =
            |schema: u16, topic: &str| self.w.add_channel(schema, &format!("/{mode}/{topic}"), "json", &no_meta);
        let base = channel(self.schemas.base, "base").map_err(mcap_err)?;
        let joints = channel(self.schemas.joints, "joints").map_err(mcap_err)?;
        let diagnostics = channel(self.schemas.diagnostics, "diagnostics").map_err(mcap_err)?;
        let tf = channel(self.schemas.tf, "tf").map_err(mcap_err)?;
        let description = channel(self.schemas.string, "robot_description").map_err(mcap_err)?;
        let urdf = prefixed_urdf(&self.urdf, &frame_id(mode, ""))?;
        self.w
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: format!("{mode}/robot.urdf"),
                media_type: "application/xml".into(),
                data: std::borrow::Cow::Borrowed(urdf.as_bytes()),
            })
            .map_err(mcap_err)?;
        self.current = Some(ModeLog {
            name: mode.to_string(),
            base,
            joints,
            diagnostics,
            tf,
            ticks: 0,
            pose_samples: 0,
            seq: BTreeMap::new(),
        });
        self.put(description, 0.0, &json!({ "data": urdf }))?;
        self.modes.push(mode.to_string());
        Ok(())
    }

    fn put(&mut self, channel: u16, t: f64, v: &Value) -> Result<(), String> {
        self.text.clear();
        self.text.push_str(&v.to_string());
        self.put_text(channel, t)
    }

    /// Write `self.text` as one message.
    fn put_text(&mut self, channel: u16, t: f64) -> Result<(), String> {
        let m = self.current.as_mut().ok_or("MCAP: no mode is open (begin_mode first)")?;
        let seq = m.seq.entry(channel).or_insert(0);
        *seq += 1;
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: *seq, log_time: ns(t), publish_time: ns(t) };
        self.w.write_to_known_channel(&header, self.text.as_bytes()).map_err(mcap_err)
    }

    /// One control tick: `row` holds every signal in the layout's order
    /// ([`crate::trace::Layout::signals`]). The base message is written every
    /// tick, joints and diagnostics every [`LogOptions::every`] ticks.
    pub fn sample(&mut self, t: f64, row: &[f64]) -> Result<(), String> {
        if row.len() != self.columns.width {
            return Err(format!("MCAP: a row of {} values, the layout has {} signals", row.len(), self.columns.width));
        }
        let m = self.current.as_mut().ok_or("MCAP: no mode is open (begin_mode first)")?;
        let (k, base, joints, diagnostics) = (m.ticks, m.base, m.joints, m.diagnostics);
        m.ticks += 1;
        self.text.clear();
        push_object(&mut self.text, &self.columns.base, row);
        self.put_text(base, t)?;
        if k % self.every == 0 {
            self.text.clear();
            push_object(&mut self.text, &self.columns.diagnostics, row);
            self.put_text(diagnostics, t)?;
            self.text.clear();
            self.text.push('{');
            for (n, (family, cols)) in self.columns.joints.iter().enumerate() {
                if n > 0 {
                    self.text.push(',');
                }
                self.text.push_str(&quoted(family));
                self.text.push(':');
                push_object(&mut self.text, cols, row);
            }
            self.text.push('}');
            self.put_text(joints, t)?;
        }
        Ok(())
    }

    /// Every link's pose at one time (in [`Recorder::links`] order).
    pub fn poses(&mut self, p: &PoseSample) -> Result<(), String> {
        if p.poses.len() != self.links.len() {
            return Err(format!("MCAP: {} poses, the robot has {} links", p.poses.len(), self.links.len()));
        }
        let m = self.current.as_mut().ok_or("MCAP: no mode is open (begin_mode first)")?;
        let (mode, tf, k) = (m.name.clone(), m.tf, m.pose_samples);
        m.pose_samples += 1;
        if k % self.tf_every != 0 {
            return Ok(());
        }
        let stamp = ns(p.t);
        let (sec, nsec) = (stamp / 1_000_000_000, stamp % 1_000_000_000);
        let t = &mut self.text;
        t.clear();
        t.push_str("{\"transforms\":[");
        for (n, (link, (x, q))) in self.links.iter().zip(&p.poses).enumerate() {
            if n > 0 {
                t.push(',');
            }
            t.push_str(&format!(
                "{{\"timestamp\":{{\"sec\":{sec},\"nsec\":{nsec}}},\"parent_frame_id\":{},\"child_frame_id\":{},\"translation\":",
                quoted(WORLD),
                quoted(&frame_id(&mode, link))
            ));
            let cols = [("\"x\"".to_string(), 0), ("\"y\"".to_string(), 1), ("\"z\"".to_string(), 2)];
            push_object(t, &cols, x);
            t.push_str(",\"rotation\":");
            let cols = [
                ("\"x\"".to_string(), 0),
                ("\"y\"".to_string(), 1),
                ("\"z\"".to_string(), 2),
                ("\"w\"".to_string(), 3),
            ];
            push_object(t, &cols, q);
            t.push('}');
        }
        t.push_str("]}");
        self.put_text(tf, p.t)
    }

    /// Close the current mode.
    pub fn end_mode(&mut self) -> Result<(), String> {
        self.current.take().map(|_| ()).ok_or_else(|| "MCAP: no mode is open".to_string())
    }

    /// Write the metadata and the summary; returns the output.
    pub fn finish(mut self) -> Result<W, String> {
        if let Some(m) = &self.current {
            return Err(format!("MCAP: mode `{}` was not ended", m.name));
        }
        self.meta.insert("modes".to_string(), self.modes.join(","));
        self.w
            .write_metadata(&mcap::records::Metadata { name: "scenario".into(), metadata: self.meta.clone() })
            .map_err(mcap_err)?;
        self.w.finish().map_err(mcap_err)?;
        Ok(self.w.into_inner())
    }
}

/// Write the MCAP of one scenario's runs from their spooled logs (modes that
/// failed are left out by the caller), mode after mode.
pub fn write<W: Write + Seek>(
    out: W,
    sc: &Scenario,
    runs: &[(&str, &Log)],
    git_revision: &str,
    opts: &LogOptions,
) -> Result<W, String> {
    let mut rec = Recorder::new(out, sc, git_revision, opts)?;
    for (mode, log) in runs {
        if log.every() != rec.every {
            return Err(format!(
                "MCAP: mode `{mode}` was spooled with joints every {} ticks, the log wants every {}",
                log.every(),
                rec.every
            ));
        }
        rec.begin_mode(mode)?;
        log.rows(|t, row| rec.sample(t, row))?;
        log.poses(|p| rec.poses(p))?;
        rec.end_mode()?;
    }
    rec.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urdf_links_are_prefixed_and_the_rest_kept() {
        let urdf = "<robot name=\"r\">\n  <link name=\"world\"/>\n  <link name='a'><visual/></link>\n  <joint name=\"j\" type=\"revolute\">\n    <parent link=\"world\"/>\n    <child  link = 'a'/>\n  </joint>\n</robot>\n";
        let p = prefixed_urdf(urdf, "off/").unwrap();
        assert_eq!(p, "<robot name=\"r\">\n  <link name=\"off/world\"/>\n  <link name='off/a'><visual/></link>\n  <joint name=\"j\" type=\"revolute\">\n    <parent link=\"off/world\"/>\n    <child  link = 'off/a'/>\n  </joint>\n</robot>\n");
        assert!(prefixed_urdf("<robot", "x/").is_err());
        assert!(prefixed_urdf("<model/>", "x/").is_err());
    }

    #[test]
    fn log_rates() {
        assert_eq!(LogOptions::parse_rate("full").unwrap().every(1e-3), 1);
        assert_eq!(LogOptions::parse_rate("250").unwrap().every(1e-3), 4);
        assert_eq!(LogOptions::parse_rate("4000").unwrap().every(1e-3), 1);
        // 25 Hz at a 4 kHz control rate; tf at 10 Hz from 100 Hz pose samples.
        assert_eq!(LogOptions::default().every(2.5e-4), 160);
        assert_eq!(LogOptions::default().tf_every(0.01), 10);
        assert_eq!(LogOptions::parse_rate("full").unwrap().tf_every(0.01), 1);
        assert_eq!(LogOptions::parse_rate("10").unwrap().tf_every(0.01), 10);
        for bad in ["0", "-1", "nan", "inf", "fast"] {
            assert!(LogOptions::parse_rate(bad).is_err(), "{bad}");
        }
    }
}
