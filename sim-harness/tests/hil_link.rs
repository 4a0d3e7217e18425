//! H-1..H-5 (docs/requirements.md, docs/hil.md): hardware-in-the-loop over a real link. Each
//! test starts `causal-probe plant` and `causal-probe flight` as separate processes joined by
//! a Unix socket, is bounded in time, and stops what it started. (Here rather than in tests/
//! because it needs the program's binary.)
use causal_probe_sim::link::report::LinkReport;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

#[path = "hil_link/record.rs"]
mod record;
use record::recorded_as_counted;
#[path = "hil_link/process.rs"]
mod process;
use process::{BIN, Plant, dir, read, run, text};

/// One test at a time: the real-time test needs a quiet machine, the others two processes each.
static SERIAL: Mutex<()> = Mutex::new(());

/// A small mass scenario: 4 actions x 3 iterations x 8 environments, 8 held-out, with sensor
/// noise (so that each trial's noise seed matters); `extra` adds sections.
fn scenario(d: &Path, extra: &str) -> PathBuf {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/arm.urdf");
    let text = format!(
        "[world]\nurdf = {:?}\n[sensor]\nnoise_sigma = 0.002\n[learning]\nactions = 4\nfirst_actions = 4\niterations = 3\nenvironments = 8\nheldout_environments = 8\n{extra}",
        urdf.canonicalize().unwrap().display().to_string()
    );
    let p = d.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Starts a plant on `sock` and waits (at most 20 s) until it listens (binding creates the
/// socket file).
fn plant(d: &Path, sock: &Path, args: &[&str], tag: &str) -> Plant {
    let log = d.join(format!("plant-{tag}.log"));
    let _ = std::fs::remove_file(sock); // a dead plant's socket is not a listening plant
    let child = Command::new(BIN)
        .args(["plant", "--listen", &format!("unix:{}", sock.display())])
        .args(args)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !sock.exists() {
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "the plant did not start: {}",
            read(&log)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    Plant { child, log }
}

/// A `link.json` (the flight side's, or the plant's `--stats`).
fn link_report(p: &Path) -> LinkReport {
    LinkReport::read(p).unwrap_or_else(|e| panic!("{e}"))
}

/// The plant's `--stats` file once it has counted every request the flight side sent (it
/// writes the file when the connection closes): at most 20 s.
fn plant_report(p: &Path, flight: &LinkReport) -> LinkReport {
    let started = Instant::now();
    loop {
        if let Ok(r) = LinkReport::read(p)
            && r.link.frames_in == flight.link.frames_out
        {
            return r;
        }
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "{}: {:?}",
            p.display(),
            LinkReport::read(p)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The learning results of a results.json: every field of every seed but the wall time and
/// the fault counts (of the seed and of each iteration).
fn learned(p: &Path) -> Vec<Value> {
    let v: Value = serde_json::from_str(&read(p)).unwrap();
    let mut runs = v["runs"].as_array().unwrap().clone();
    for r in &mut runs {
        let r = r.as_object_mut().unwrap();
        r.remove("seconds");
        r.remove("faults");
        for h in r.get_mut("history").unwrap().as_array_mut().unwrap() {
            h.as_object_mut().unwrap().remove("faults");
        }
    }
    runs
}

/// Asserts two runs learned the same, naming the fields that differ (not printing them).
fn same_learning(a: &Path, b: &Path) {
    let (x, y) = (learned(a), learned(b));
    assert_eq!(x.len(), y.len());
    for (rx, ry) in x.iter().zip(&y) {
        let differ: Vec<&String> = rx
            .as_object()
            .unwrap()
            .iter()
            .filter(|(k, v)| ry.get(k.as_str()) != Some(v))
            .map(|(k, _)| k)
            .collect();
        assert!(differ.is_empty(), "{} and {} differ in {differ:?}", a.display(), b.display());
    }
}

fn flight(sock: &Path, scen: &Path, out: &Path, extra: &[&str]) -> Output {
    flight_at(&format!("unix:{}", sock.display()), scen, out, extra)
}

fn flight_at(link: &str, scen: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["flight", "--link", link, "--scenario", scen.to_str().unwrap()];
    args.extend(["--seeds", "1", "--out", out.to_str().unwrap()]);
    args.extend(extra);
    run(&args)
}

fn in_process(scen: &Path, out: &Path) {
    let o = run(&[
        "run",
        "--scenario",
        scen.to_str().unwrap(),
        "--seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

/// A scratch folder, the small scenario in it, and a plant of it listening on `p.sock` there.
fn plain_plant(name: &str) -> (process::Scratch, PathBuf, PathBuf, Plant) {
    let d = dir(name);
    let scen = scenario(&d, "");
    let sock = d.join("p.sock");
    let p = plant(&d, &sock, &["--scenario", scen.to_str().unwrap()], "a");
    (d, scen, sock, p)
}

#[test]
fn h1_a_run_over_the_link_is_bit_identical_to_the_run_in_one_process() {
    let _one = SERIAL.lock();
    let (d, scen, sock, p) = plain_plant("h1");
    let o = flight(&sock, &scen, &d.join("flight"), &[]);
    assert!(o.status.success(), "{}\n{}", text(&o), read(&p.log));
    in_process(&scen, &d.join("run"));
    same_learning(&d.join("flight/results.json"), &d.join("run/results.json"));
    let faults = |p: &Path| serde_json::from_str::<Value>(&read(p)).unwrap()["runs"][0]["faults"].clone();
    assert_eq!(
        faults(&d.join("flight/results.json")),
        faults(&d.join("run/results.json")),
        "no faults either way"
    );
    assert_eq!(read(&d.join("flight/history.csv")), read(&d.join("run/history.csv")));
    let link = link_report(&d.join("flight/link.json")).link;
    assert_eq!((link.timeouts, link.corrupt, link.stale, link.gaps), (0, 0, 0, 0), "{link:?}");
}

#[test]
fn h2_dropped_corrupted_and_late_frames_are_detected_logged_and_survived() {
    let _one = SERIAL.lock();
    let d = dir("h2");
    // Four attempts per trial: a trial fails only if five attempts in a row meet a fault.
    let scen = scenario(&d, "[response]\ntrial_retries = 4\n");
    let sock = d.join("p.sock");
    let faults = [
        "drop_request=0.00005",
        "drop_reply=0.00005",
        "corrupt_reply=0.00005",
        "delay_reply=0.00002",
        "delay_ms=400",
        "seed=2",
    ];
    let mut args = vec!["--scenario", scen.to_str().unwrap()];
    for f in &faults {
        args.extend(["--link-fault", f]);
    }
    let stats = d.join("plant-link.json");
    let record = d.join("plant.mcap");
    args.extend(["--stats", stats.to_str().unwrap(), "--record", record.to_str().unwrap()]);
    let p = plant(&d, &sock, &args, "a");
    let o = flight(&sock, &scen, &d.join("flight"), &["--reply-timeout-ms", "150"]);
    let (t, plant_log) = (text(&o), read(&p.log));
    assert!(o.status.success(), "{t}\n{plant_log}");
    in_process(&scen, &d.join("run"));
    // Every faulty attempt was retried with the same sensor noise: the same results.
    same_learning(&d.join("flight/results.json"), &d.join("run/results.json"));
    // The flight side's counts against the faults the plant injected.
    let flight = link_report(&d.join("flight/link.json"));
    let plant = plant_report(&stats, &flight);
    let injected = plant.injected.unwrap();
    let (f, pl) = (flight.link, plant.link);
    assert!(
        injected.dropped_requests >= 1 && injected.dropped_replies >= 1 && injected.corrupted_replies >= 1 && injected.delayed_replies >= 1,
        "every kind injected: {injected:?}"
    );
    assert_eq!(f.corrupt, injected.corrupted_replies, "each corrupted reply fails its CRC");
    assert_eq!(pl.frames_out, f.frames_in + f.corrupt, "every reply sent arrives, good or corrupt");
    assert_eq!(pl.bytes_out, f.bytes_in);
    assert!(pl.gaps >= 1, "a lost request shows as a gap: {pl:?}");
    let lost_or_late = injected.dropped_requests + injected.dropped_replies + injected.corrupted_replies + injected.delayed_replies;
    assert!(
        (1..=lost_or_late).contains(&f.timeouts),
        "a timeout only where a reply was lost, corrupted or late: {f:?} {injected:?}"
    );
    recorded_as_counted(&record, &pl, &injected);
    let v: Value = serde_json::from_str(&read(&d.join("flight/results.json"))).unwrap();
    assert!(
        v["runs"][0]["faults"]["retries"].as_u64().unwrap() >= 3,
        "{}",
        v["runs"][0]["faults"]
    );
}

#[test]
fn h4_a_plant_killed_and_restarted_mid_trial_costs_at_most_that_trial() {
    let _one = SERIAL.lock();
    let d = dir("h3");
    let scen = scenario(&d, "");
    let sock = d.join("p.sock");
    let scen_s = scen.to_str().unwrap().to_string();
    // A supervisor restarts the plant whenever it dies: it crashes itself after 15000
    // replies (mid-trial), and the test kills one with SIGKILL.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (d2, sock2, stop2) = (d.to_path_buf(), sock.clone(), stop.clone());
    let supervisor = std::thread::spawn(move || {
        let mut starts = 0;
        let mut killed = false;
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) && starts < 40 {
            starts += 1;
            let mut p = plant(
                &d2,
                &sock2,
                &["--scenario", &scen_s, "--link-fault", "exit_after=15000"],
                &starts.to_string(),
            );
            let born = Instant::now();
            loop {
                if let Ok(Some(_)) = p.child.try_wait() {
                    break;
                }
                if stop2.load(std::sync::atomic::Ordering::Relaxed) {
                    return starts;
                }
                if !killed && starts == 2 && born.elapsed() > Duration::from_millis(300) {
                    p.child.kill().unwrap(); // SIGKILL, mid-trial
                    killed = true;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        starts
    });
    let o = flight(&sock, &scen, &d.join("flight"), &["--reconnect-s", "20"]);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let starts = supervisor.join().unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(starts >= 4, "the plant died and came back at least 3 times ({starts} starts)");
    let link = link_report(&d.join("flight/link.json")).link;
    assert!(link.resyncs >= 3, "a handshake after each death: {link:?}");
    in_process(&scen, &d.join("run"));
    same_learning(&d.join("flight/results.json"), &d.join("run/results.json"));
    let v: Value = serde_json::from_str(&read(&d.join("flight/results.json"))).unwrap();
    let f = &v["runs"][0]["faults"];
    assert_eq!(f["failed_trials"].as_u64(), Some(0), "each death cost one attempt, retried: {f}");
    assert!(f["retries"].as_u64().unwrap() >= 3, "{f}");
}

#[test]
fn h5_a_missing_plant_or_one_of_another_scenario_is_a_clear_error() {
    let _one = SERIAL.lock();
    let d = dir("h4");
    let scen = scenario(&d, "");
    let sock = d.join("none.sock");
    let started = Instant::now();
    let o = flight(&sock, &scen, &d.join("f"), &["--reconnect-s", "0.3"]);
    let t = text(&o);
    assert!(
        !o.status.success() && t.contains("no plant at unix:") && t.contains("none.sock"),
        "{t}"
    );
    assert!(started.elapsed() < Duration::from_secs(10) && !t.contains("panicked"));
    let sock = d.join("p.sock");
    let p = plant(&d, &sock, &["--case", "friction"], "friction");
    let o = flight(&sock, &scen, &d.join("f"), &[]);
    let t = text(&o);
    assert!(!o.status.success() && t.contains("the plant simulates another scenario"), "{t}");
    std::thread::sleep(Duration::from_millis(100));
    assert!(read(&p.log).contains("refused a flight side expecting setup"), "{}", read(&p.log));
    let o = run(&["plant", "--listen", "serial:/dev/ttyS0"]);
    assert!(
        !o.status.success() && text(&o).contains("expected unix:PATH or tcp:HOST:PORT"),
        "{}",
        text(&o)
    );
    let o = run(&["plant", "--listen", "unix:/tmp/x.sock", "--link-fault", "drop_reply=2"]);
    assert!(!o.status.success() && text(&o).contains("drop_reply=2"), "{}", text(&o));
}

#[test]
fn h6_in_real_time_the_plant_paces_ticks_at_240_hz() {
    let _one = SERIAL.lock();
    let d = dir("h5");
    // One iteration of 2 actions in 2 environments and 2 held-out: 6 trials of 2.5 s. The
    // period limit is loosened so that a shared CI machine's scheduling does not fail trials;
    // the plant's log gives the worst lateness.
    let scen = scenario(&d, "[monitor]\nmax_period_ratio = 10.0\n");
    let text_s = read(&scen).replace(
        "actions = 4\nfirst_actions = 4\niterations = 3\nenvironments = 8\nheldout_environments = 8",
        "actions = 2\nfirst_actions = 2\niterations = 1\nenvironments = 2\nheldout_environments = 2",
    );
    std::fs::write(&scen, text_s).unwrap();
    let sock = d.join("p.sock");
    let p = plant(&d, &sock, &["--scenario", scen.to_str().unwrap(), "--realtime", "--once"], "rt");
    let started = Instant::now();
    let o = flight(&sock, &scen, &d.join("f"), &[]);
    let secs = started.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(240 Hz, real time)"), "{}", text(&o));
    let mut p = p;
    let _ = p.child.wait();
    let log = read(&p.log);
    let line = log
        .lines()
        .find(|l| l.contains("ticks paced at"))
        .unwrap_or_else(|| panic!("{log}"));
    let hz: f64 = line.split("paced at ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    // Never faster than real time; how far a loaded machine falls behind is not the test's
    // business (scripts/hil_cost.sh measures the rate on a quiet one).
    assert!(hz > 0.0 && hz <= 241.0, "{line}");
    let ticks: f64 = line
        .split("real time: ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        secs >= ticks / 241.0,
        "{ticks} ticks cannot take less than their real time ({secs:.1} s)"
    );
}

#[test]
fn h1_over_tcp_loopback_too() {
    let _one = SERIAL.lock();
    let d = dir("h1tcp");
    let scen = scenario(&d, "");
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let addr = format!("tcp:127.0.0.1:{port}");
    let log = d.join("plant.log");
    let child = Command::new(BIN)
        .args(["plant", "--listen", &addr, "--scenario", scen.to_str().unwrap(), "--once"])
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let _plant = Plant { child, log };
    let o = flight_at(&addr, &scen, &d.join("flight"), &[]);
    assert!(o.status.success(), "{}", text(&o));
    in_process(&scen, &d.join("run"));
    same_learning(&d.join("flight/results.json"), &d.join("run/results.json"));
}

#[test]
fn regression_an_idle_connection_does_not_keep_the_next_flight_side_out() {
    // The plant served one connection at a time with no read timeout: a client that
    // connected and sent nothing blocked every later flight side.
    let _one = SERIAL.lock();
    let d = dir("idle");
    let scen = scenario(&d, "");
    let sock = d.join("p.sock");
    let p = plant(&d, &sock, &["--scenario", scen.to_str().unwrap(), "--idle-timeout-s", "1"], "idle");
    let _idle = std::os::unix::net::UnixStream::connect(&sock).unwrap();
    let o = flight(&sock, &scen, &d.join("flight"), &["--reply-timeout-ms", "5000"]);
    assert!(o.status.success(), "{}\n{}", text(&o), read(&p.log));
    assert!(read(&p.log).contains("idle timeout"), "{}", read(&p.log));
    in_process(&scen, &d.join("run"));
    same_learning(&d.join("flight/results.json"), &d.join("run/results.json"));
}

/// The verdicts `classify` printed, one (cluster and class, confidence) per series.
fn verdicts(out: &str) -> Vec<(String, f64)> {
    out.lines()
        .filter_map(|l| {
            let (_, v) = l.split_once(": cluster ")?;
            let (cluster, rest) = v.split_once(", confidence ")?;
            Some((cluster.to_string(), rest.split_whitespace().next()?.parse().ok()?))
        })
        .collect()
}

/// An action's numbers as f32 (the recorder and results.json print them in different digits).
fn f32s(v: &Value) -> Vec<f32> {
    v.as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s.as_array().unwrap())
        .map(|x| x.as_f64().unwrap() as f32)
        .collect()
}

/// B-3: `classify` reads the series a flight over the link recorded from the plant (every
/// trial of the learned action), and gives them the verdicts it gives the same series written
/// as CSVs on a 20 Hz grid, as another recorder would write them.
#[test]
fn b3_classify_reads_the_series_a_flight_over_the_link_recorded_from_the_plant() {
    let _one = SERIAL.lock();
    let (d, scen, sock, _p) = plain_plant("b3");
    let rec = d.join("trials.mcap");
    let o = flight(&sock, &scen, &d.join("flight"), &["--record", rec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let results = d.join("flight/results.json");
    let o = run(&[
        "classify",
        "--results",
        results.to_str().unwrap(),
        "--series",
        rec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let from_mcap = verdicts(&String::from_utf8_lossy(&o.stdout));
    let v: Value = serde_json::from_str(&read(&results)).unwrap();
    let best = &v["runs"][0]["final_best"];
    let bytes = std::fs::read(&rec).unwrap();
    let mut args = vec!["classify".to_string(), "--results".into(), results.display().to_string()];
    for m in mcap::MessageStream::new(&bytes).unwrap().map(Result::unwrap) {
        let t: Value = serde_json::from_slice(&m.data).unwrap();
        if m.channel.topic != "/trials" || f32s(&t["action"]) != f32s(&best["action"]) || t["lead"] != best["lead"] || t["status"] != "ok" {
            continue;
        }
        let mut csv = String::from("t,x,y,z\n");
        for (i, p) in t["series"].as_array().unwrap().iter().enumerate() {
            csv.push_str(&format!("{},{},{},{}\n", (i + 1) as f64 * 0.05, p[0], p[1], p[2]));
        }
        let path = d.join(format!("trial_{}.csv", args.len()));
        std::fs::write(&path, csv).unwrap();
        args.extend(["--series".into(), path.display().to_string()]);
    }
    assert!(args.len() > 3, "no recorded trial of the learned action {}", best["action"]);
    let scored = v["runs"][0]["heldout_scored"].as_u64().unwrap() as usize;
    assert!(
        from_mcap.len() > scored,
        "the learning batch and the {scored} held-out trials: {from_mcap:?}"
    );
    let o = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o));
    let from_csv = verdicts(&String::from_utf8_lossy(&o.stdout));
    assert_eq!(from_csv.len(), from_mcap.len());
    for (a, b) in from_mcap.iter().zip(&from_csv) {
        assert!(a.0 == b.0 && (a.1 - b.1).abs() <= 0.011, "{a:?} from the MCAP, {b:?} from its CSV");
    }
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("{} recorded series classified", from_mcap.len())));
}
