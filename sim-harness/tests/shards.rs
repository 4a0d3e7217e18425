//! X-1 to X-4 (docs/requirements.md): `reproduce --shard I/N` and `reproduce --merge`, run
//! in-process without Slurm: shards merged give the files of one unsharded run (byte for byte
//! but for the fields that hold wall time and the command line), a killed shard resumes, and
//! merges of missing, overlapping, mismatched or edited shards are refused, naming what is wrong.
use causal_probe_sim::study::Quiet;
use causal_probe_sim::study::merge::{self, MergeError, Refusal};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// A tiny reproduction: 2 rows x 3 seeds = 6 cells (each shard of 2 holds two seeds of a row,
/// so the choice of the figure's seed within a shard counts).
const FLAGS: [&str; 10] = [
    "--cases",
    "mass,friction",
    "--profiles",
    "default",
    "--actions",
    "4",
    "--iterations",
    "2",
    "--seeds",
    "3",
];

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_causal-probe")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `reproduce FLAGS extra...`, which must succeed.
fn reproduce(extra: &[&str]) {
    let mut args = vec!["reproduce"];
    args.extend_from_slice(&FLAGS);
    args.extend_from_slice(extra);
    let (ok, _, err) = run(&args);
    assert!(ok, "{args:?}: {err}");
}

/// `reproduce --merge dirs --out out`: success and stderr.
fn merge(dirs: &[&Path], out: &Path) -> (bool, String) {
    let mut args = vec!["reproduce", "--merge"];
    args.extend(dirs.iter().map(|d| s(d)));
    args.extend(["--out", s(out)]);
    let (ok, _, err) = run(&args);
    (ok, err)
}

/// The unsharded run and the two shards of it, made once for every test here.
struct Fixture {
    root: PathBuf,
    whole: PathBuf,
    shards: [PathBuf; 2],
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("causal-probe-shards-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (whole, shards) = (root.join("whole"), [root.join("s0"), root.join("s1")]);
        reproduce(&["--out", s(&whole)]);
        for (i, dir) in shards.iter().enumerate() {
            reproduce(&["--shard", &format!("{i}/2"), "--out", s(dir)]);
        }
        Fixture { root, whole, shards }
    })
}

/// Every file under `dir`, relative to it, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// A file as X-3 compares it: results.json without its `provenance` block (the command line,
/// the time written) and its `seconds` and `checksum` lines (wall times, and the checksum that
/// covers them); results.md without its last line (the wall time); any other file as it is.
fn comparable(path: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let text = || String::from_utf8(bytes.clone()).unwrap();
    match &*path.file_name().unwrap().to_string_lossy() {
        "results.json" => {
            let mut in_provenance = false;
            let kept: Vec<String> = text()
                .lines()
                .filter(|l| {
                    in_provenance |= l.starts_with("  \"provenance\": {");
                    let drop = in_provenance || l.trim_start().starts_with("\"seconds\": ") || l.starts_with("  \"checksum\": ");
                    in_provenance &= *l != "  },";
                    !drop
                })
                .map(String::from)
                .collect();
            assert!(!in_provenance && kept.len() > 100, "{}", path.display());
            kept.join("\n").into_bytes()
        }
        "results.md" => {
            let t = text();
            let (rest, last) = t.trim_end().rsplit_once('\n').unwrap();
            assert!(last.starts_with("Wall time: "), "{}: {last}", path.display());
            rest.as_bytes().to_vec()
        }
        _ => bytes,
    }
}

/// `merged` holds the files of `whole`, each equal by [`comparable`].
fn assert_same_files(merged: &Path, whole: &Path) {
    let names = files(whole);
    assert_eq!(files(merged), names, "the merged folder has other files");
    assert!(names.len() >= 17, "{names:?}");
    for name in names {
        let same = comparable(&merged.join(&name)) == comparable(&whole.join(&name));
        assert!(same, "{} differs from the unsharded run's", name.display());
    }
}

/// the cells split within rows; two shards merged are the unsharded run's files.
#[test]
fn two_shards_merged_are_the_unsharded_run() {
    let f = fixture();
    let manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(f.shards[0].join("shard.json")).unwrap()).unwrap();
    let cells: Vec<String> = manifest["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| format!("{} {}", c["row"].as_str().unwrap(), c["seed"]))
        .collect();
    assert_eq!(
        cells,
        ["mass-default-4 0", "mass-default-4 2", "friction-default-4 1"],
        "seeds are cells: rows split"
    );
    let merged = f.root.join("merged");
    let (ok, err) = merge(&[&f.shards[0], &f.shards[1]], &merged);
    assert!(ok, "{err}");
    assert_same_files(&merged, &f.whole);
    // The order the folders are given in does not matter.
    let again = f.root.join("merged-reversed");
    let (ok, err) = merge(&[&f.shards[1], &f.shards[0]], &again);
    assert!(ok, "{err}");
    assert_same_files(&again, &f.whole);
}

/// a shard killed after its first seed resumes with `--resume` (keeping that seed) to
/// the same files.
#[test]
fn a_killed_shard_resumes_to_the_same_merge() {
    let f = fixture();
    let dir = f.root.join("killed0");
    let args = |resume: bool| {
        let mut a: Vec<String> = ["reproduce", "--shard", "0/2", "--out", s(&dir)].map(String::from).to_vec();
        a.extend(FLAGS.map(String::from));
        a.extend(resume.then(|| "--resume".to_string()));
        a
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_causal-probe"))
        .args(args(false))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let first = dir.join("mass-default-4/results.json");
    while !first.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the shard ended before its first seed was written"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let seed0 = |text: String| {
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        (v["summary"]["seeds"].as_u64().unwrap(), v["runs"][0].clone())
    };
    let (seeds, kept) = seed0(std::fs::read_to_string(&first).unwrap());
    assert_eq!(seeds, 1, "killed too late: a second seed was written");
    let (ok, err) = merge(&[&dir, &f.shards[1]], &f.root.join("unfinished"));
    assert!(
        !ok && err.contains("cells missing: mass-default-4 seed 2, friction-default-4 seed 1: shard 0/2 in") && err.contains("--resume"),
        "{err}"
    );
    let a = args(true);
    let (ok, _, err) = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(ok, "{err}");
    let (seeds, again) = seed0(std::fs::read_to_string(&first).unwrap());
    assert_eq!((seeds, again), (2, kept), "seed 0 was kept (its wall time too), not run again");
    let merged = f.root.join("merged-resumed");
    let (ok, err) = merge(&[&dir, &f.shards[1]], &merged);
    assert!(ok, "{err}");
    assert_same_files(&merged, &f.whole);
    // Resuming into another shard's folder is refused.
    let mut other = a.clone();
    other[2] = "1/2".into();
    let (ok, _, err) = run(&other.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!ok && err.contains("shard.json") && err.contains("--shard 0/2 vs 1/2"), "{err}");
}

/// What the library refuses a merge of `dirs` into `out` for (the program prints its message).
fn refusal(dirs: &[&Path], out: &Path) -> Option<Refusal> {
    let dirs: Vec<std::path::PathBuf> = dirs.iter().map(|d| d.to_path_buf()).collect();
    match merge::execute(&dirs, out, &Quiet) {
        Err(MergeError::Refused { refusal, .. }) => Some(refusal),
        _ => None,
    }
}

fn copy_dir(from: &Path, to: &Path) {
    for name in files(from) {
        std::fs::create_dir_all(to.join(&name).parent().unwrap()).unwrap();
        std::fs::copy(from.join(&name), to.join(&name)).unwrap();
    }
}

/// missing cells, a shard given twice, shards of other flags, an edited file, and an
/// --out that is a shard folder are refused, naming the folder and what is wrong.
#[test]
fn merges_of_wrong_shards_are_refused() {
    let f = fixture();
    let [s0, s1] = [&f.shards[0], &f.shards[1]];
    let out = f.root.join("refused");
    let (ok, err) = merge(&[s0], &out);
    assert!(
        !ok && err.contains("cells missing: mass-default-4 seed 1, friction-default-4 seeds 0, 2: shard 1/2 (not given)"),
        "{err}"
    );
    assert_eq!(refusal(&[s0], &out), Some(Refusal::Missing));
    let (ok, err) = merge(&[s0, s1, s0], &out);
    assert!(!ok && err.contains(s(s0)), "{err}");
    assert_eq!(refusal(&[s0, s1, s0], &out), Some(Refusal::Overlap));
    let other = f.root.join("other-flags");
    let mut a = vec![
        "reproduce",
        "--cases",
        "mass",
        "--profiles",
        "default",
        "--actions",
        "4",
        "--iterations",
        "1",
    ];
    a.extend(["--seeds", "3", "--shard", "1/2", "--out", s(&other)]);
    let (ok, _, err) = run(&a);
    assert!(ok, "{err}");
    let (ok, err) = merge(&[s0, &other], &out);
    assert!(
        !ok && err.contains(s(&other)) && err.contains("--cases"),
        "the folder and the flag: {err}"
    );
    assert_eq!(refusal(&[s0, &other], &out), Some(Refusal::OtherFlags));
    let edited = f.root.join("edited");
    copy_dir(s1, &edited);
    let file = edited.join("friction-default-4/results.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    v["runs"][0]["heldout"]["reward"] = serde_json::json!(0.42);
    std::fs::write(&file, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let (ok, err) = merge(&[s0, &edited], &out);
    assert!(!ok && err.contains(s(&file)), "the file: {err}");
    assert_eq!(refusal(&[s0, &edited], &out), Some(Refusal::Stored));
    let (ok, err) = merge(&[s0, s1], s1);
    assert!(!ok && err.contains(s(s1)), "{err}");
    assert_eq!(refusal(&[s0, s1], s1), Some(Refusal::OutIsShard));
    assert!(!out.exists(), "a refused merge writes nothing");
}

/// a bad --shard, or --merge with flags it takes from the shards, is an error naming
/// the flag and the value, never a panic.
#[test]
fn bad_shard_flags_are_named() {
    for (value, why) in [
        ("5/4", "I = 5 is not below N = 4"),
        ("1-4", "no '/'"),
        ("0/0", "N must be at least 1"),
        ("a/2", "'a'"),
    ] {
        let (ok, _, err) = run(&["reproduce", "--shard", value, "--out", "/nonexistent/x"]);
        assert!(
            !ok && err.contains("--shard") && err.contains(value) && err.contains(why),
            "{value}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let (ok, _, err) = run(&["reproduce", "--merge", "/nonexistent/a", "--seeds", "3"]);
    assert!(!ok && err.contains("--merge") && err.contains("--seeds"), "{err}");
    let (ok, _, err) = run(&["reproduce", "--merge", "/nonexistent/a", "--out", "/tmp/x"]);
    assert!(
        !ok && err.contains("/nonexistent/a/shard.json") && err.contains("reproduce --shard"),
        "{err}"
    );
}
