//! Checks the command-line program: bad flags and bad scenario files exit non-zero with a
//! message naming the file, the field and the value, never a panic; `budget` prints sizes.
use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_causal-probe")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("causal-probe-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_scenario_names_file_field_value() {
    let p = temp("bad_mu.toml", "[world]\nfriction = -0.2\n");
    let (ok, _, err) = run(&["run", "--scenario", p.to_str().unwrap(), "--seeds", "1"]);
    assert!(!ok);
    assert!(
        err.contains("bad_mu.toml") && err.contains("world.friction") && err.contains("-0.2"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let p = temp("typo.toml", "[learning]\nactoins = 20\n");
    let (ok, _, err) = run(&["run", "--scenario", p.to_str().unwrap()]);
    assert!(!ok && err.contains("typo.toml") && err.contains("actoins"), "{err}");
    let (ok, _, err) = run(&["run", "--scenario", "/nonexistent/x.toml"]);
    assert!(!ok && err.contains("/nonexistent/x.toml") && err.contains("cannot read"), "{err}");
}

#[test]
fn bad_flags_are_errors_not_panics() {
    let (ok, _, err) = run(&["run", "--actions", "500", "--seeds", "1"]);
    assert!(!ok && err.contains("learning.actions") && err.contains("500"), "{err}");
    let (ok, _, err) = run(&["run", "--envs", "7"]);
    assert!(!ok && err.contains("learning.environments") && err.contains('7'), "{err}");
    let (ok, _, err) = run(&["run", "--case", "density"]);
    assert!(!ok && err.contains("density"), "{err}");
    let (ok, _, err) = run(&["classify", "--results", "/nonexistent/results.json"]);
    assert!(!ok && err.contains("/nonexistent/results.json"), "{err}");
    let p = temp("garbage.json", "{\"not\": 1}");
    let (ok, _, err) = run(&["classify", "--results", p.to_str().unwrap()]);
    assert!(!ok && err.contains("garbage.json") && err.contains("not a results.json"), "{err}");
    assert!(!err.contains("panicked"));
    let (ok, _, err) = run(&["bench", "--learned", p.to_str().unwrap()]);
    assert!(!ok && err.contains("garbage.json") && err.contains("not a results.json"), "{err}");
}

#[test]
fn budget_prints_structure_sizes_and_stack() {
    let (ok, out, err) = run(&["budget"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("Learner<W3,T50,N16,M60,I20>") && out.contains("stack high-water"),
        "{out}"
    );
}

#[test]
fn small_run_writes_every_output_and_classify_reads_it() {
    let dir = std::env::temp_dir().join(format!("causal-probe-cli-run-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let (ok, out, err) = run(&[
        "run",
        "--case",
        "friction",
        "--seeds",
        "1",
        "--actions",
        "4",
        "--iterations",
        "2",
        "--envs",
        "4",
        "--out",
        d,
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("mean |") && out.contains("held-out"), "{out}");
    for f in [
        "results.json",
        "history.csv",
        "reward_curve.png",
        "reward_curve.svg",
        "clustered_series.png",
        "clustered_series.svg",
    ] {
        let meta = std::fs::metadata(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 100, "{f} is empty");
    }
    let csv = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let (ok, out, err) = run(&[
        "classify",
        "--results",
        dir.join("results.json").to_str().unwrap(),
        "--objects",
        "4",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("accuracy: "), "{out}");
}

/// `results.json` without the wall times, which differ between any two runs.
fn without_times(path: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["summary"]["seconds"] = serde_json::Value::Null;
    v["provenance"] = serde_json::Value::Null;
    v["checksum"] = serde_json::Value::Null;
    for r in v["runs"].as_array_mut().unwrap() {
        r["seconds"] = serde_json::Value::Null;
    }
    v
}

#[test]
fn reproduce_resume_equals_one_uninterrupted_run() {
    let dir = std::env::temp_dir().join(format!("causal-probe-resume-{}", std::process::id()));
    let (resumed, fresh) = (dir.join("resumed"), dir.join("fresh"));
    let small = ["--cases", "mass", "--actions", "4", "--iterations", "2", "--profiles", "default"];
    let go = |out: &std::path::Path, seeds: &str, extra: &[&str]| {
        let mut args = vec!["reproduce", "--seeds", seeds, "--out", out.to_str().unwrap()];
        args.extend_from_slice(&small);
        args.extend_from_slice(extra);
        let (ok, _, err) = run(&args);
        assert!(ok, "{err}");
    };
    go(&resumed, "1", &[]);
    go(&resumed, "2", &["--resume"]);
    go(&fresh, "2", &[]);
    let row = |d: &std::path::Path| d.join("mass-default-4");
    assert_eq!(
        without_times(&row(&resumed).join("results.json")),
        without_times(&row(&fresh).join("results.json"))
    );
    assert_eq!(
        std::fs::read_to_string(row(&resumed).join("history.csv")).unwrap(),
        std::fs::read_to_string(row(&fresh).join("history.csv")).unwrap()
    );
    // A file from another scenario is refused, naming the file.
    let (ok, _, err) = run(&[
        "reproduce",
        "--seeds",
        "2",
        "--out",
        resumed.to_str().unwrap(),
        "--cases",
        "mass",
        "--actions",
        "4",
        "--iterations",
        "3",
        "--profiles",
        "default",
        "--resume",
    ]);
    assert!(!ok && err.contains("results.json") && err.contains("different scenario"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tiny run: 2 actions x 2 iterations x 4 environments per seed.
const TINY: [&str; 10] = [
    "--case",
    "mass",
    "--actions",
    "2",
    "--first-actions",
    "2",
    "--iterations",
    "2",
    "--envs",
    "4",
];

#[test]
fn run_resume_refuses_an_edited_results_file() {
    let dir = std::env::temp_dir().join(format!("causal-probe-edit-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let mut args = vec!["run", "--seeds", "2", "--out", out];
    args.extend_from_slice(&TINY);
    let (ok, _, err) = run(&args);
    assert!(ok, "{err}");
    let file = dir.join("results.json");
    let text = std::fs::read_to_string(&file).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["runs"][1]["heldout"]["reward"] = serde_json::json!(0.42);
    std::fs::write(&file, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let mut again = args.clone();
    again[2] = "3";
    again.push("--resume");
    let (ok, _, err) = run(&again);
    assert!(!ok && err.contains("results.json") && err.contains("checksum"), "{err}");
    // Without a checksum (as in older files) the summary must still follow from the runs.
    v["checksum"] = serde_json::json!("");
    std::fs::write(&file, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let (ok, _, err) = run(&again);
    assert!(!ok && err.contains("summary.heldout_rfs"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Starts the program, kills it with SIGKILL after `ms` milliseconds (if it still runs), and
/// checks that every results.json in `dir` is whole. True when the run had finished.
fn run_or_kill(args: &[&str], ms: u64, dir: &std::path::Path) -> bool {
    let mut child = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(args)
        .env("CAUSAL_PROBE_WRITE_DELAY_MS", "150")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_millis(ms);
    let finished = loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "{args:?} failed: {status}");
            break true;
        }
        if std::time::Instant::now() >= deadline {
            child.kill().unwrap();
            child.wait().unwrap();
            break false;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    for entry in walk(dir) {
        if entry.file_name().is_some_and(|n| n == "results.json") {
            let text = std::fs::read_to_string(&entry).unwrap();
            assert!(!text.is_empty(), "{} is empty", entry.display());
            serde_json::from_str::<serde_json::Value>(&text).unwrap_or_else(|e| panic!("{} is partial: {e}", entry.display()));
        }
    }
    finished
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Kills `args` at pseudo-random moments, resuming each time, until it finishes; returns the
/// number of kills.
fn kill_and_resume(args: &[&str], dir: &std::path::Path, seed: u64, kills: usize, spread_ms: u64) -> usize {
    let mut x = seed;
    for (killed, attempt) in (0..200).enumerate() {
        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        // Kill often until `kills` kills happened, then let it finish.
        let ms = if killed < kills { 100 + (x >> 33) % spread_ms } else { 600_000 };
        let mut a: Vec<&str> = args.to_vec();
        if attempt > 0 {
            a.push("--resume");
        }
        if run_or_kill(&a, ms, dir) {
            return killed;
        }
    }
    panic!("{args:?} never finished");
}

/// SIGKILL at random moments (some during a write), resumed each time, ends with the
/// results of one uninterrupted run, and no reader ever sees a partial results.json.
#[test]
fn killed_runs_resume_to_the_results_of_an_uninterrupted_run() {
    let dir = std::env::temp_dir().join(format!("causal-probe-kill-{}", std::process::id()));
    let (killed, fresh) = (dir.join("killed"), dir.join("fresh"));
    let args = |out: &std::path::Path| {
        let mut a = vec![
            "run".to_string(),
            "--seeds".into(),
            "8".into(),
            "--out".into(),
            out.to_str().unwrap().to_string(),
        ];
        a.extend(TINY.iter().map(|s| s.to_string()));
        a
    };
    let (ka, fa) = (args(&killed), args(&fresh));
    let ka: Vec<&str> = ka.iter().map(String::as_str).collect();
    let fa: Vec<&str> = fa.iter().map(String::as_str).collect();
    let kills = kill_and_resume(&ka, &killed, 7, 10, 900);
    assert!(kills >= 10, "only {kills} kills");
    let (ok, _, err) = run(&fa);
    assert!(ok, "{err}");
    assert_eq!(
        without_times(&killed.join("results.json")),
        without_times(&fresh.join("results.json"))
    );
    assert_eq!(
        std::fs::read_to_string(killed.join("history.csv")).unwrap(),
        std::fs::read_to_string(fresh.join("history.csv")).unwrap()
    );
    let left: Vec<_> = walk(&killed)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// R-7 for `reproduce`: a row's finished seeds survive a kill.
#[test]
fn killed_reproductions_resume_to_the_results_of_an_uninterrupted_one() {
    let dir = std::env::temp_dir().join(format!("causal-probe-kill-rep-{}", std::process::id()));
    let (killed, fresh) = (dir.join("killed"), dir.join("fresh"));
    let small = [
        "--cases",
        "mass",
        "--actions",
        "2",
        "--iterations",
        "1",
        "--profiles",
        "default",
        "--seeds",
        "5",
    ];
    let args = |out: &std::path::Path| {
        let mut a = vec!["reproduce".to_string(), "--out".into(), out.to_str().unwrap().to_string()];
        a.extend(small.iter().map(|s| s.to_string()));
        a
    };
    let (ka, fa) = (args(&killed), args(&fresh));
    let ka: Vec<&str> = ka.iter().map(String::as_str).collect();
    let fa: Vec<&str> = fa.iter().map(String::as_str).collect();
    let kills = kill_and_resume(&ka, &killed, 11, 10, 2500);
    assert!(kills >= 10, "only {kills} kills");
    let (ok, _, err) = run(&fa);
    assert!(ok, "{err}");
    let row = |d: &std::path::Path| d.join("mass-default-2");
    assert_eq!(
        without_times(&row(&killed).join("results.json")),
        without_times(&row(&fresh).join("results.json"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_finishes_the_write_and_exits_130_saying_how_to_resume() {
    let dir = std::env::temp_dir().join(format!("causal-probe-int-{}", std::process::id()));
    let mut args = vec!["run", "--seeds", "50", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(&TINY);
    let child = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
