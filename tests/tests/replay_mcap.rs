//! `replay` re-simulates a seed's final action in its held-out environments with the
//! run's own series, bit for bit, and writes an MCAP file that an independent reader (the
//! `mcap` crate's, and foxglove's protobuf decoding) opens: the topics and their schemas, one
//! scene per control tick at the control rate, one reading per sample, poses equal to the
//! simulation's, and the same bytes when written twice.
use causal_probe_core::batch::Environments;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::replay::{self, Recording, Replayed, TOPICS, Trial, storyboard};
use causal_probe_sim::runner;
use causal_probe_sim::scenario::{Factor, RunConfig};
use causal_probe_sim::world::ArmAsset;
use causal_probe_sim::world::Role;
use causal_probe_tests::scenario;
use foxglove::Decode;
use foxglove::schemas::SceneUpdate;
use std::collections::BTreeMap;
use std::sync::Arc;

/// A small mass scenario: 4 actions, `iterations`, `environments` per action, `heldout` objects.
fn small(iterations: usize, environments: usize, heldout: usize) -> (RunConfig, Arc<ArmAsset>) {
    let mut s = scenario(Factor::Mass);
    causal_probe_tests::small(&mut s, iterations, 4, environments, heldout);
    let asset = runner::load_asset(&s).unwrap();
    (causal_probe_tests::config(&s), asset)
}

/// A small run whose 80 held-out objects take two batches (64 + 16), so that a replayed
/// environment of the second batch checks which rollout's noise it is given.
fn replayed(indices: &[usize]) -> (runner::SeedResult, Replayed) {
    let (config, asset) = small(2, 8, 80);
    let run = runner::run_seed(&config, &asset, 5, |_| {}).unwrap();
    let again = replay::replay_heldout(&config, &asset, 5, indices).unwrap();
    (run, again)
}

#[test]
fn a_replay_has_the_runs_series_and_opens_in_an_independent_reader() {
    let picks = [0, 40, 64, 72];
    let (run, replayed) = replayed(&picks);
    assert_eq!(replayed.result.heldout.score, run.heldout.score);
    let r = &replayed.recording;
    for t in &r.trials {
        assert_eq!(t.series, run.heldout.series[t.index], "environment {}", t.index);
        assert_eq!(t.environment, run.heldout.environments[t.index]);
    }
    let dir = std::env::temp_dir().join(format!("cp-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    let facts = BTreeMap::from([("case".to_string(), "mass".to_string())]);
    replay::write_mcap(&a, r, &facts).unwrap();
    replay::write_mcap(&b, r, &facts).unwrap();
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(bytes, std::fs::read(&b).unwrap(), "the same replay gives the same bytes");

    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    let mut schema_of: BTreeMap<String, String> = BTreeMap::new();
    for c in summary.channels.values() {
        schema_of.insert(c.topic.clone(), c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default());
    }
    for (topic, schema) in TOPICS {
        assert_eq!(schema_of.get(topic).map(String::as_str), Some(schema), "{topic}");
    }
    for i in picks {
        assert_eq!(schema_of[&format!("/env_{i}/joints")], "causal_probe.Joints");
        assert_eq!(schema_of[&format!("/env_{i}/reading")], "causal_probe.Reading");
    }

    let ticks = r.trials[0].frames.len();
    let samples = r.trials[0].series.samples().len();
    let dt_ns = f64::from(r.dt) * 1e9;
    let mut count: BTreeMap<String, usize> = BTreeMap::new();
    let mut last_scene: Option<u64> = None;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        *count.entry(topic.clone()).or_default() += 1;
        if topic == "/scene" {
            let k = count[&topic] - 1;
            if let Some(prev) = last_scene {
                assert!(m.log_time > prev, "time stamps increase");
                assert!(((m.log_time - prev) as f64 - dt_ns).abs() <= 1.0, "one control period apart");
            }
            last_scene = Some(m.log_time);
            let update = SceneUpdate::decode(&m.data[..]).unwrap();
            for t in &r.trials {
                let id = format!("env_{}/cube", t.index);
                let cube = update.entities.iter().find(|e| e.id == id).expect("a cube entity");
                let sent = cube.cubes[0].pose.as_ref().and_then(|p| p.position.as_ref()).unwrap();
                let truth = t.frames[k].parts.iter().find(|p| p.role == Role::Cube).unwrap().pose.position;
                assert_eq!([sent.x, sent.y, sent.z], truth.map(f64::from), "tick {k}, {id}");
            }
        }
        if let Some(i) = topic.strip_prefix("/env_").and_then(|t| t.strip_suffix("/reading")) {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let s = v["sample"].as_u64().unwrap() as usize;
            let t = r.trials.iter().find(|t| t.index.to_string() == i).unwrap();
            let measured: Vec<f32> = v["measured"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            assert_eq!(measured, t.series.samples()[s].to_vec(), "reading {s} of environment {i}");
        }
    }
    assert_eq!(count["/scene"], ticks);
    assert_eq!(count["/tf"], ticks);
    for i in picks {
        assert_eq!(count[&format!("/env_{i}/joints")], ticks);
        assert_eq!(count[&format!("/env_{i}/reading")], samples);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_storyboard_has_a_side_and_a_top_view_at_each_instant_with_the_cubes_drawn() {
    // A push that moves a light cube farther than a heavy one, one environment of each class.
    let (config, _) = small(1, 2, 2);
    let mut bench = SimBench::new(&config, 3).unwrap();
    bench.draw(2).unwrap();
    let push = Action::stiff([[0.0, 0.0, -0.18], [0.5, 0.05, 0.0], [-0.5, 0.0, 0.0]]);
    let trials = bench
        .environments()
        .to_vec()
        .into_iter()
        .enumerate()
        .map(|(index, environment)| {
            let (frames, series) = replay::record(&bench, &environment, &push, 1).unwrap();
            Trial {
                index,
                environment,
                label: Some(environment.class),
                frames,
                series,
            }
        })
        .collect();
    let r = Recording::new(&bench, push, trials, replay::Pick::Final);
    let ticks = storyboard::instants(&r);
    assert_eq!(ticks.len(), r.segments + 2, "the start, each segment's end, the trial's end");
    let (pixels, (w, h)) = storyboard::pixels(&r, "test").unwrap();
    assert_eq!((w, h), storyboard::size(ticks.len()));
    let at = |x: u32, y: u32| {
        let i = 3 * (y * w + x) as usize;
        (pixels[i], pixels[i + 1], pixels[i + 2])
    };
    let (cols, rows, top) = (ticks.len() as u32, 2u32, 40u32);
    let (pw, ph) = (w / cols, (h - top) / rows);
    for row in 0..rows {
        for col in 0..cols {
            let (mut drawn, mut orange, mut blue) = (0, 0, 0);
            for y in top + row * ph..top + (row + 1) * ph {
                for x in col * pw..(col + 1) * pw {
                    let (r, g, b) = at(x, y);
                    drawn += usize::from((r, g, b) != (255, 255, 255));
                    // The class colours, blended over white or over each other.
                    let (r, g, b) = (i32::from(r), i32::from(g), i32::from(b));
                    orange += usize::from(r > g && g > b && r - b > 40);
                    blue += usize::from(b > r + 40 && b > g);
                }
            }
            assert!(drawn > 2000, "panel ({row}, {col}) is nearly empty: {drawn} pixels drawn");
            // At the start both cubes are in the same place, the last drawn on top.
            assert!(orange + blue > 50, "panel ({row}, {col}): no cube drawn");
            if col == cols - 1 {
                assert!(
                    orange > 50 && blue > 50,
                    "panel ({row}, {col}): cubes of both classes ({orange} orange, {blue} blue pixels)"
                );
            }
        }
    }
}

#[test]
fn an_environment_the_seed_did_not_score_is_refused() {
    let (config, asset) = small(1, 4, 8);
    let e = replay::replay_heldout(&config, &asset, 1, &[8]).unwrap_err();
    assert!(matches!(e, replay::ReplayError::NoSuchEnvironment { index: 8, count: 8 }), "{e}");
}
