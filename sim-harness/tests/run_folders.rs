//! What `run` leaves in its output folder across stops and resumes (F-4, R-7, R-9): a stopped
//! seed is kept, results are never replaced without `--resume`, and a resumed run's figures
//! are an uninterrupted run's.
use std::path::{Path, PathBuf};
use std::process::Command;

/// A small run: 4 actions x 2 iterations x 4 environments per seed.
const SMALL: [&str; 7] = ["run", "--actions", "4", "--iterations", "2", "--envs", "4"];

/// Runs `SMALL` with `extra` flags into `out`; the exit status and stderr.
fn small_run(out: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(SMALL)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A fresh folder under the temporary directory, named for the test.
fn fresh(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("causal-probe-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// F-4, nothing learned is lost: a seed the fault limit stops is written as it stands (marked
/// stopped, with its counts), the run goes on with the next seed and exits with status 3;
/// `--resume` runs the stopped seeds again rather than keeping them as results.
#[test]
fn regression_a_seed_stopped_on_faults_is_written_and_the_run_goes_on() {
    let dir = fresh("stopped");
    let args = ["--heldout", "4", "--seeds", "2", "--fault", "sensor_dropout=1"];
    let status = |extra: &[&str]| small_run(&dir, &[&args[..], extra].concat()).0;
    assert_eq!(status(&[]), Some(3), "outputs written, not every seed a result");
    let read = || -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap() };
    let v = read();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "the run went on to the second seed");
    for r in runs {
        assert_eq!(r["stop"]["faults"]["kind"], "sensor_lost", "{}", r["stop"]);
        assert_eq!(r["stop"]["faults"]["consecutive"], 8);
        assert_eq!(r["faults"]["failed_trials"], 8);
        assert!(
            r["heldout"].is_null() && r["heldout_scored"] == 0,
            "no held-out run for a stopped seed"
        );
    }
    assert_eq!(v["summary"]["heldout_seeds"], 0);
    assert!(dir.join("history.csv").exists() && dir.join("reward_curve.png").exists());
    // --resume runs the stopped seeds again (the same faults stop them the same way).
    assert_eq!(status(&["--resume"]), Some(3));
    let again = read();
    assert_eq!(again["runs"][1]["stop"], v["runs"][1]["stop"]);
    assert_eq!(again["runs"][1]["rollouts"], v["runs"][1]["rollouts"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `run` into a folder that holds results, without `--resume`, is refused and the
/// results are kept (it silently replaced them: 2 seeds became 1).
#[test]
fn regression_run_into_a_folder_with_results_needs_resume_and_keeps_them() {
    let dir = fresh("keep");
    let go = |seeds: &str| small_run(&dir, &["--heldout", "4", "--seeds", seeds]).0;
    assert_eq!(go("2"), Some(0));
    let before = std::fs::read(dir.join("results.json")).unwrap();
    assert_eq!(go("1"), Some(1), "refused");
    assert_eq!(std::fs::read(dir.join("results.json")).unwrap(), before, "kept as it was");
    let _ = std::fs::remove_dir_all(&dir);
}

/// the figures of a resumed run are those of an uninterrupted one (they came from the
/// seeds computed in the resuming process), and they are drawn when every seed came from the
/// file (they were missing, while the program said it wrote them).
#[test]
fn regression_figures_after_resume_are_the_uninterrupted_runs() {
    let base = fresh("figs");
    let (whole, split) = (base.join("whole"), base.join("split"));
    let go = |dir: &Path, seeds: &str, resume: bool| {
        let resume: &[&str] = if resume { &["--resume"] } else { &[] };
        let (code, err) = small_run(dir, &[&["--heldout", "8", "--seeds", seeds][..], resume].concat());
        assert_eq!(code, Some(0), "{err}");
    };
    go(&whole, "3", false);
    go(&split, "1", false);
    go(&split, "3", true);
    let same = |name: &str| std::fs::read(whole.join(name)).unwrap() == std::fs::read(split.join(name)).unwrap();
    assert!(
        same("heldout_plot.json") && same("clustered_series.svg"),
        "the figure of the best of all seeds"
    );
    // Every seed from the file: the figures are drawn again.
    std::fs::remove_file(split.join("clustered_series.svg")).unwrap();
    go(&split, "3", true);
    assert!(same("clustered_series.svg"));
    let _ = std::fs::remove_dir_all(&base);
}
