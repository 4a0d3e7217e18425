//! A replay as an MCAP file: the scene of every replayed environment at every control tick as
//! Foxglove's `SceneUpdate` and `FrameTransforms` (protobuf), each environment's joints and
//! sensor readings as JSON, and the run's facts as an MCAP metadata record (docs/replay.md).
//! Log times are the trial's simulated time, so the same replay gives the same bytes.

use super::{Frame, Pick, Recording, Replayed, Trial};
use crate::output::{self, OutputError};
use crate::world::{Part, Placement, Role, Shape};
use foxglove::Encode;
use foxglove::schemas::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate,
    SpherePrimitive, Timestamp, Vector3,
};
use mcap::records::{MessageHeader, Metadata};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Cursor, Seek, Write};
use std::path::Path;
use std::time::Instant;

/// The topics every replay file has, with their schemas (and, per replayed environment `i`,
/// `/env_i/joints` and `/env_i/reading`, schemas `causal_probe.Joints` and `causal_probe.Reading`).
pub const TOPICS: [(&str, &str); 3] = [
    ("/scene", "foxglove.SceneUpdate"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/readings", "foxglove.SceneUpdate"),
];

/// The world frame, and the gap between two replayed environments along y (m).
const WORLD: &str = "world";
const SPACING: f64 = 2.0;

const JOINTS_SCHEMA: &str = r#"{"title":"causal_probe.Joints","type":"object","properties":{"tick":{"type":"integer"},"angles":{"type":"array","items":{"type":"number"},"description":"rad, azimuth shoulder elbow"},"rates":{"type":"array","items":{"type":"number"},"description":"rad/s"},"command":{"type":"array","items":{"type":"number"},"description":"rad"},"torque":{"type":"array","items":{"type":"number"},"description":"N m"},"target":{"type":"array","items":{"type":"number"},"description":"end-effector target, m"},"contacts":{"type":"integer"}}}"#;
const READING_SCHEMA: &str = r#"{"title":"causal_probe.Reading","type":"object","properties":{"sample":{"type":"integer"},"measured":{"type":"array","items":{"type":"number"},"description":"what the learner read, m"},"truth":{"type":"array","items":{"type":"number"},"description":"the cube's true position, m"}}}"#;

/// Why an MCAP file could not be made.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// The MCAP writer refused a record.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be encoded.
    #[error("encoding a message: {0}")]
    Encode(String),
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] OutputError),
}

fn frame_of(trial: &Trial) -> String {
    format!("env_{}", trial.index)
}

fn nanos(tick: u32, dt: f32) -> u64 {
    (f64::from(tick) * f64::from(dt) * 1e9).round() as u64
}

pub(crate) fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn v3(p: [f32; 3]) -> Vector3 {
    Vector3 {
        x: f64::from(p[0]),
        y: f64::from(p[1]),
        z: f64::from(p[2]),
    }
}

fn pose(p: &Placement) -> Pose {
    let [x, y, z, w] = p.rotation.map(f64::from);
    Pose {
        position: Some(v3(p.position)),
        orientation: Some(Quaternion { x, y, z, w }),
    }
}

fn at(p: [f32; 3]) -> Pose {
    pose(&Placement {
        position: p,
        rotation: [0.0, 0.0, 0.0, 1.0],
    })
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// Class 0 blue, class 1 orange (the plots' colours).
fn class_colour(class: u8, a: f64) -> Option<Color> {
    if class == 0 {
        rgba(0.12, 0.47, 0.71, a)
    } else {
        rgba(1.0, 0.5, 0.05, a)
    }
}

fn sphere(p: [f32; 3], d: f64, color: Option<Color>) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(at(p)),
        size: Some(Vector3 { x: d, y: d, z: d }),
        color,
    }
}

/// One environment's entities at one tick: each collider, the target and the contacts.
fn entities(trial: &Trial, frame: &Frame, time: Timestamp) -> Vec<SceneEntity> {
    let frame_id = frame_of(trial);
    let entity = |name: &str| SceneEntity {
        timestamp: Some(time),
        frame_id: frame_id.clone(),
        id: format!("{frame_id}/{name}"),
        ..SceneEntity::default()
    };
    let (mut arm, mut cube, mut fixed) = (entity("arm"), entity("cube"), entity("fixed"));
    cube.metadata = vec![
        KeyValuePair {
            key: "class".into(),
            value: trial.environment.class.to_string(),
        },
        KeyValuePair {
            key: "factor".into(),
            value: trial.environment.factor.to_string(),
        },
    ];
    for Part { role, shape, pose: p } in &frame.parts {
        let color = match role {
            Role::Cube => class_colour(trial.environment.class, 1.0),
            Role::Arm => rgba(0.55, 0.57, 0.6, 1.0),
            Role::Rover => rgba(0.3, 0.3, 0.32, 1.0),
            Role::Ground => rgba(0.72, 0.55, 0.4, 0.35),
        };
        let into = match role {
            Role::Cube => &mut cube,
            Role::Arm => &mut arm,
            Role::Rover | Role::Ground => &mut fixed,
        };
        match *shape {
            Shape::Box(h) => into.cubes.push(CubePrimitive {
                pose: Some(pose(p)),
                size: Some(v3(h.map(|v| 2.0 * v))),
                color,
            }),
            Shape::Ball(r) => into.spheres.push(sphere(p.position, 2.0 * f64::from(r), color)),
            Shape::Other => {}
        }
    }
    let mut target = entity("target");
    target.spheres.push(sphere(frame.target, 0.04, rgba(0.1, 0.8, 0.2, 0.6)));
    let mut contacts = entity("contacts");
    contacts.spheres = frame.contacts.iter().map(|c| sphere(*c, 0.03, rgba(0.9, 0.1, 0.1, 1.0))).collect();
    vec![fixed, arm, cube, target, contacts]
}

/// A frame per moving collider (`env_i/cube`, `env_i/arm_k`) in its environment's frame, so
/// that a viewer without scene primitives (Rerun) shows the bodies moving as frames.
fn body_frames(trial: &Trial, frame: &Frame, time: Timestamp) -> Vec<FrameTransform> {
    let env = frame_of(trial);
    let mut arm = 0;
    let mut out = Vec::new();
    for part in &frame.parts {
        let name = match part.role {
            Role::Cube => "cube".to_string(),
            Role::Arm => {
                arm += 1;
                format!("arm_{}", arm - 1)
            }
            Role::Ground | Role::Rover => continue,
        };
        let Pose { position, orientation } = pose(&part.pose);
        out.push(FrameTransform {
            timestamp: Some(time),
            parent_frame_id: env.clone(),
            child_frame_id: format!("{env}/{name}"),
            translation: position,
            rotation: orientation,
        });
    }
    out
}

/// The readings of one environment up to sample `upto` (inclusive), as a path and a point,
/// coloured by the cluster the run put it in.
fn reading_entity(trial: &Trial, upto: usize, time: Timestamp) -> SceneEntity {
    let frame_id = frame_of(trial);
    let samples = &trial.series.samples()[..=upto];
    let color = class_colour(trial.label.unwrap_or(trial.environment.class), 1.0);
    let points = samples
        .iter()
        .map(|s| Point3 {
            x: f64::from(s[0]),
            y: f64::from(s[1]),
            z: f64::from(s[2]),
        })
        .collect();
    SceneEntity {
        timestamp: Some(time),
        id: format!("{frame_id}/readings"),
        frame_id,
        lines: vec![LinePrimitive {
            r#type: 0, // LINE_STRIP
            pose: Some(at([0.0; 3])),
            thickness: 0.01,
            points,
            color,
            ..LinePrimitive::default()
        }],
        spheres: vec![sphere(samples[upto], 0.03, color)],
        ..SceneEntity::default()
    }
}

/// A typed MCAP writer, one sequence number per channel (the replay's and the plant's
/// flight recorder's).
pub(crate) struct Out<W: Write + Seek> {
    pub(crate) w: mcap::Writer<W>,
    seq: BTreeMap<u16, u32>,
}

impl<W: Write + Seek> Out<W> {
    /// A writer of `opts` over `inner`.
    pub(crate) fn new(inner: W, opts: mcap::WriteOptions) -> Result<Self, mcap::McapError> {
        Ok(Self {
            w: opts.create(inner)?,
            seq: BTreeMap::new(),
        })
    }

    pub(crate) fn channel(&mut self, topic: &str, schema: (&str, &str, &[u8]), encoding: &str) -> Result<u16, McapError> {
        let id = self.w.add_schema(schema.0, schema.1, schema.2)?;
        Ok(self.w.add_channel(id, topic, encoding, &BTreeMap::new())?)
    }

    pub(crate) fn typed<T: Encode>(&mut self, topic: &str) -> Result<u16, McapError> {
        let s = T::get_schema().ok_or_else(|| McapError::Encode(format!("{topic}: no schema")))?;
        self.channel(topic, (&s.name, &s.encoding, &s.data), &T::get_message_encoding())
    }

    fn write(&mut self, channel: u16, ns: u64, data: &[u8]) -> Result<(), McapError> {
        let seq = self.seq.entry(channel).or_insert(0);
        *seq += 1;
        let header = MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: ns,
            publish_time: ns,
        };
        Ok(self.w.write_to_known_channel(&header, data)?)
    }

    pub(crate) fn message<T: Encode>(&mut self, channel: u16, ns: u64, msg: &T) -> Result<(), McapError> {
        let mut buf = Vec::new();
        msg.encode(&mut buf).map_err(|e| McapError::Encode(e.to_string()))?;
        self.write(channel, ns, &buf)
    }

    pub(crate) fn json(&mut self, channel: u16, ns: u64, value: &serde_json::Value) -> Result<(), McapError> {
        let bytes = serde_json::to_vec(value).map_err(|e| McapError::Encode(e.to_string()))?;
        self.write(channel, ns, &bytes)
    }
}

/// An MCAP file written as it goes (the flight recorders'): times in nanoseconds since
/// `started`; the first write that fails is kept and writing stops, so the caller goes on.
pub(crate) struct FileOut {
    out: Out<BufWriter<File>>,
    started: Instant,
    failed: Option<String>,
}

impl FileOut {
    /// A new file at `path` with `opts`.
    pub(crate) fn create(path: &Path, opts: mcap::WriteOptions, started: Instant) -> Result<Self, String> {
        let file = File::create(path).map_err(|e| e.to_string())?;
        let out = Out::new(BufWriter::new(file), opts).map_err(|e| e.to_string())?;
        Ok(Self {
            out,
            started,
            failed: None,
        })
    }

    /// A JSON channel of `schema` (a JSON schema named `name`) on `topic`.
    pub(crate) fn json_channel(&mut self, topic: &str, name: &str, schema: &str) -> Result<u16, String> {
        self.out
            .channel(topic, (name, "jsonschema", schema.as_bytes()), "json")
            .map_err(|e| e.to_string())
    }

    /// A channel of a Foxglove schema on `topic`.
    pub(crate) fn typed<T: Encode>(&mut self, topic: &str) -> Result<u16, String> {
        self.out.typed::<T>(topic).map_err(|e| e.to_string())
    }

    /// Nanoseconds since `started`.
    pub(crate) fn now(&self) -> u64 {
        u64::try_from(self.started.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }

    fn keep(&mut self, r: Result<(), McapError>) {
        if let Err(e) = r {
            self.failed.get_or_insert(e.to_string());
        }
    }

    /// Writes `value` on `channel` now, unless an earlier write failed.
    pub(crate) fn json(&mut self, channel: u16, value: &serde_json::Value) {
        if self.failed.is_none() {
            let r = self.out.json(channel, self.now(), value);
            self.keep(r);
        }
    }

    /// Writes `msg` on `channel` at `ns`, unless an earlier write failed.
    pub(crate) fn message<T: Encode>(&mut self, channel: u16, ns: u64, msg: &T) {
        if self.failed.is_none() {
            let r = self.out.message(channel, ns, msg);
            self.keep(r);
        }
    }

    /// Puts everything written so far on disk.
    pub(crate) fn flush(&mut self) {
        if self.failed.is_none() {
            let r = self.out.w.flush().map_err(McapError::from);
            self.keep(r);
        }
    }

    /// Finishes the file (its summary and footer): the first failure, if any.
    pub(crate) fn finish(mut self) -> Result<(), String> {
        if self.failed.is_none() {
            let r = self.out.w.finish().map(|_| ()).map_err(McapError::from);
            self.keep(r);
        }
        let flushed = self.out.w.into_inner().flush().map_err(|e| e.to_string());
        self.failed.map_or(flushed, Err)
    }
}

/// Writes `replay` to `path` (atomically), with `facts` (for example [`run_facts`], the command
/// and the commit) as its `causal-probe` metadata record.
///
/// # Errors
/// [`McapError`]: a record the writer refuses, or the file cannot be written.
pub fn write_mcap(path: &Path, replay: &Recording, facts: &BTreeMap<String, String>) -> Result<(), McapError> {
    let mut out = Out::new(Cursor::new(Vec::new()), mcap::WriteOptions::default())?;
    let scene = out.typed::<SceneUpdate>("/scene")?;
    let tf = out.typed::<FrameTransforms>("/tf")?;
    let readings = out.typed::<SceneUpdate>("/readings")?;
    let mut per_env = Vec::with_capacity(replay.trials.len());
    for t in &replay.trials {
        let f = frame_of(t);
        let joints = out.channel(
            &format!("/{f}/joints"),
            ("causal_probe.Joints", "jsonschema", JOINTS_SCHEMA.as_bytes()),
            "json",
        )?;
        let reading = out.channel(
            &format!("/{f}/reading"),
            ("causal_probe.Reading", "jsonschema", READING_SCHEMA.as_bytes()),
            "json",
        )?;
        per_env.push((joints, reading));
    }
    let ticks = replay.trials.iter().map(|t| t.frames.len()).min().unwrap_or(0);
    let every = replay.sample_every.max(1) as usize;
    for k in 0..ticks {
        let ns = nanos(k as u32, replay.dt);
        let time = stamp(ns);
        let mut update = SceneUpdate::default();
        let mut transforms = FrameTransforms::default();
        let mut seen = SceneUpdate::default();
        for (slot, (t, &(joints, reading))) in replay.trials.iter().zip(&per_env).enumerate() {
            let frame = &t.frames[k];
            update.entities.extend(entities(t, frame, time));
            transforms.transforms.push(FrameTransform {
                timestamp: Some(time),
                parent_frame_id: WORLD.into(),
                child_frame_id: frame_of(t),
                translation: Some(Vector3 {
                    y: slot as f64 * SPACING,
                    ..Vector3::default()
                }),
                rotation: Some(Quaternion {
                    w: 1.0,
                    ..Quaternion::default()
                }),
            });
            transforms.transforms.extend(body_frames(t, frame, time));
            let j = serde_json::json!({
                "tick": frame.tick,
                "angles": frame.joints.angles,
                "rates": frame.joints.rates,
                "command": frame.command,
                "torque": frame.torque,
                "target": frame.target,
                "contacts": frame.contacts.len(),
            });
            out.json(joints, ns, &j)?;
            // Sample s is read after tick (s + 1) * every.
            let sample = (k / every).checked_sub(1).filter(|_| k % every == 0 && k > 0);
            if let Some(s) = sample.filter(|s| *s < t.series.samples().len()) {
                let truth = frame
                    .parts
                    .iter()
                    .find(|p| p.role == Role::Cube)
                    .map_or([0.0; 3], |p| p.pose.position);
                let r = serde_json::json!({ "sample": s, "measured": t.series.samples()[s], "truth": truth });
                out.json(reading, ns, &r)?;
                seen.entities.push(reading_entity(t, s, time));
            }
        }
        out.message(scene, ns, &update)?;
        out.message(tf, ns, &transforms)?;
        if !seen.entities.is_empty() {
            out.message(readings, ns, &seen)?;
        }
    }
    out.w.write_metadata(&Metadata {
        name: "causal-probe".into(),
        metadata: facts.clone(),
    })?;
    out.w.finish()?;
    let bytes = out.w.into_inner().into_inner();
    output::write_atomic(path, &bytes)?;
    Ok(())
}

/// A contact lead as text: its radians, or `stiff` (infinite).
pub fn lead_text(lead: f32) -> String {
    if lead.is_finite() { format!("{lead} rad") } else { "stiff".into() }
}

/// A replay's facts for the metadata record: the seed, the action (which one, and its score in
/// its iteration when it is a learning action), the held-out score and each replayed
/// environment's class, factor value and cluster.
pub fn run_facts(replay: &Replayed) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let r = &replay.result;
    m.insert("seed".into(), r.seed.to_string());
    m.insert("action".into(), format!("{:?}", replay.recording.action.steps));
    m.insert("lead".into(), lead_text(replay.recording.action.lead));
    match replay.recording.pick {
        Pick::Final => {
            m.insert("pick".into(), "final action, held-out environments".into());
        }
        Pick::Learning {
            iteration,
            action,
            reward,
            best,
        } => {
            m.insert(
                "pick".into(),
                format!("iteration {iteration} action {action}, its learning environments"),
            );
            m.insert("iteration".into(), iteration.to_string());
            m.insert("action_index".into(), action.to_string());
            m.insert("action_reward".into(), reward.to_string());
            m.insert("iteration_best".into(), best.is_some().to_string());
            if let Some(s) = best {
                m.insert("action_f1".into(), s.f1.map_or("none".into(), |f| f.to_string()));
                m.insert("action_silhouette".into(), s.silhouette.to_string());
            }
        }
    }
    if let Some(s) = r.heldout.score {
        m.insert("heldout_reward".into(), s.reward.to_string());
        m.insert("heldout_f1".into(), s.f1.map_or("none".into(), |f| f.to_string()));
        m.insert("heldout_silhouette".into(), s.silhouette.to_string());
    }
    m.insert("heldout_environments".into(), r.heldout.count.to_string());
    for t in &replay.recording.trials {
        let label = t.label.map_or("none".into(), |l| l.to_string());
        m.insert(
            frame_of(t),
            format!("class {} factor {} cluster {label}", t.environment.class, t.environment.factor),
        );
    }
    m
}
