//! The core's resource budget: bytes of every core structure at the reference capacities, and
//! the measured stack high-water mark of a learner run (by painting the stack).

use crate::scenario::{Factor, Scenario};
use causal_probe_core::arm::ArmModel;
use causal_probe_core::cem::Cem;
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::kmeans::Clustering;
use causal_probe_core::learner::{Evaluator, IterationRecord, Learned, Learner, LearnerOptions};
use causal_probe_core::reference::{ACTIONS, CLUSTERS, ENVIRONMENTS, ITERATIONS, SAMPLES, WAYPOINTS};
use causal_probe_core::series::Series;
use causal_probe_core::synthetic::SyntheticBatch;
use causal_probe_core::testing::KinematicRig;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_core::trial::{ExecOptions, Executor, TrialMachine};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;
use std::mem::size_of;

/// The learner at the reference capacities (W 3, T 50, N 16, M 60, I 20).
pub type ReferenceLearner = Learner<WAYPOINTS, SAMPLES, ENVIRONMENTS, ACTIONS, ITERATIONS>;

/// `(structure, bytes)` of every core structure at the reference capacities.
pub fn sizes() -> Vec<(&'static str, usize)> {
    vec![
        (
            "Learner<W3,T50,N16,M60,I20> (the whole learning state)",
            size_of::<ReferenceLearner>(),
        ),
        (
            "  Evaluator<T50,N16> (series, classes, clustering of one action)",
            size_of::<Evaluator<SAMPLES, ENVIRONMENTS>>(),
        ),
        ("  Clustering<N16,K2,T50>", size_of::<Clustering<ENVIRONMENTS, CLUSTERS, SAMPLES>>()),
        ("  Learned<W3,T50> (action + 2 centroids)", size_of::<Learned<WAYPOINTS, SAMPLES>>()),
        ("  Cem<W3>", size_of::<Cem<WAYPOINTS>>()),
        ("  IterationRecord", size_of::<IterationRecord>()),
        (
            "Learner checkpoint buffer (Learner::CHECKPOINT_SIZE, caller-provided)",
            ReferenceLearner::CHECKPOINT_SIZE,
        ),
        (
            "TrialMachine<W3,T50> (one host-driven trial)",
            size_of::<TrialMachine<WAYPOINTS, SAMPLES>>(),
        ),
        (
            "ResponseCurve<T50> (the factor's value: 16 knots, docs/classify.md)",
            size_of::<causal_probe_core::calibrate::ResponseCurve<SAMPLES>>(),
        ),
        (
            "Stored calibration (ResponseCurve::STORED_SIZE, with its CRC-32: calibration-seed-N.bin)",
            causal_probe_core::calibrate::ResponseCurve::<SAMPLES>::STORED_SIZE,
        ),
        (
            "Calibrated checkpoint buffer (CalibratedCheckpoint::SIZE: the learner's checkpoint and its calibration in one record)",
            causal_probe_core::calibrate::CalibratedCheckpoint::<WAYPOINTS, SAMPLES, ENVIRONMENTS, ACTIONS, ITERATIONS>::SIZE,
        ),
        ("Series<T50>", size_of::<Series<SAMPLES>>()),
        ("Action<W3>", size_of::<Action<WAYPOINTS>>()),
        ("ArmModel", size_of::<ArmModel>()),
        ("TrialPlan", size_of::<TrialPlan>()),
        ("ExecOptions", size_of::<ExecOptions>()),
        ("LearnerOptions", size_of::<LearnerOptions>()),
        ("Xoshiro256PlusPlus (the PRNG)", size_of::<Xoshiro256PlusPlus>()),
    ]
}

const PAINT: usize = 256 * 1024;
const COLOUR: u8 = 0xA5;

/// Paints `PAINT` bytes of stack below the caller; returns the lowest painted address.
#[inline(never)]
fn paint() -> usize {
    let mut buf = [0u8; PAINT];
    buf.fill(COLOUR);
    black_box(&mut buf);
    buf.as_ptr() as usize
}

/// Painted bytes still intact, counted upwards from `low`.
#[inline(never)]
#[allow(unsafe_code)]
fn untouched(low: usize) -> usize {
    let base = low as *const u8;
    let mut n = 0;
    // SAFETY: `low..low + PAINT` lies inside this thread's stack mapping (it was `paint`'s
    // buffer, below the current frame, in a thread with a 4 x PAINT stack), so every byte is
    // mapped and readable; volatile reads of plain bytes. Measurement code in the std harness
    // only, never in the core.
    while n < PAINT && unsafe { std::ptr::read_volatile(base.add(n)) } == COLOUR {
        n += 1;
    }
    n
}

/// Stack bytes `work` used, measured by painting (run in a fresh thread with a large stack).
pub fn measure_stack<F: FnOnce() + Send + 'static>(work: F) -> usize {
    let handle = std::thread::Builder::new().stack_size(4 * PAINT).spawn(move || {
        let low = paint();
        let top = black_box(&low) as *const usize as usize;
        work();
        let intact = untouched(low);
        // Used = from the caller's frame down to the highest overwritten painted byte.
        top.saturating_sub(low + intact)
    });
    handle.ok().and_then(|h| h.join().ok()).unwrap_or(0)
}

/// Stack high-water of one whole learner run (20 iterations x 20 actions on the synthetic
/// batch, every learner option beyond the paper on) with the learner itself held outside the
/// stack, as flight software would hold it in a static.
pub fn learner_run_stack() -> usize {
    // The configuration is resolved before: only the learner's run is measured.
    let Ok(config) = Scenario::reference(Factor::Mass).resolve() else {
        return 0;
    };
    // rescore is off by default; on here, so that its deeper path counts.
    let options = LearnerOptions {
        rescore: 2,
        ..config.learner()
    };
    measure_stack(move || {
        let mut learner: Box<ReferenceLearner> = Box::new(match ReferenceLearner::new(options) {
            Ok(l) => l,
            Err(_) => return,
        });
        let mut batch: Box<SyntheticBatch<ENVIRONMENTS>> = Box::new(SyntheticBatch::new(1));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let _ = black_box(learner.run(&mut *batch, &mut rng));
    })
}

/// Stack high-water of one trial's `execute` against the kinematic rig.
pub fn trial_stack() -> usize {
    measure_stack(|| {
        black_box(workload::trials(1));
    })
}

/// The budget as a markdown report.
pub fn markdown() -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "| structure | bytes |\n| --- | --- |");
    for (name, bytes) in sizes() {
        let _ = writeln!(s, "| {name} | {bytes} |");
    }
    let _ = writeln!(s, "\n| measured stack high-water | bytes |\n| --- | --- |");
    let _ = writeln!(
        s,
        "| one learner run, every learner option beyond the paper on (learner state outside the stack) | {} |",
        learner_run_stack()
    );
    let _ = writeln!(s, "| one trial `execute` (kinematic rig) | {} |", trial_stack());
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[inline(never)]
    fn use_stack(n: usize) -> u8 {
        let mut buf = [0u8; 20_000];
        for (i, b) in buf.iter_mut().enumerate().take(n) {
            *b = i as u8;
        }
        black_box(&mut buf);
        buf[n / 2]
    }

    #[test]
    fn painting_sees_a_known_frame() {
        let used = measure_stack(|| {
            black_box(use_stack(20_000));
        });
        assert!((20_000..40_000).contains(&used), "measured {used} bytes for a 20,000-byte frame");
        let idle = measure_stack(|| {});
        assert!(idle < 4_096, "measured {idle} bytes for no work");
    }
}

/// Workloads to count instructions of under `valgrind --tool=callgrind` (see `docs/budget.md`).
pub mod workload {
    use super::*;
    use causal_probe_core::batch::Environments;
    use causal_probe_core::kmeans::{self, KMeansOptions};
    use causal_probe_core::score;

    /// One scored action: k-means (4 restarts) + F1 + silhouette on 16 series of 50 x 3,
    /// `reps` times.
    #[inline(never)]
    pub fn scored_actions(reps: u32) -> f32 {
        let (series, classes) = reference_series();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut cl = Clustering::<ENVIRONMENTS, CLUSTERS, SAMPLES>::default();
        let mut total = 0.0;
        for _ in 0..reps {
            total += score_once(&series, &classes, &mut rng, &mut cl);
        }
        total
    }

    /// The measured unit: one k-means fit and one score.
    #[inline(never)]
    pub fn score_once(
        series: &[Series<SAMPLES>],
        classes: &[Option<u8>],
        rng: &mut Xoshiro256PlusPlus,
        cl: &mut Clustering<ENVIRONMENTS, CLUSTERS, SAMPLES>,
    ) -> f32 {
        let _ = kmeans::fit(series, &KMeansOptions::default(), rng, cl);
        score::score::<ENVIRONMENTS, SAMPLES>(series, cl.labels(), classes, 0.3).reward
    }

    /// The worst case the k-means work cap allows (`kmeans::MAX_LLOYD_WORK`): 256 Lloyd
    /// iterations (4 restarts x 64, tolerance 0, so none stops early) on 64 series of 50 x 3,
    /// `reps` times.
    #[inline(never)]
    pub fn kmeans_cap(reps: u32) -> f32 {
        let (series, _) = synthetic::<64>(1);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut cl = Clustering::<64, CLUSTERS, SAMPLES>::default();
        let mut total = 0.0;
        for _ in 0..reps {
            total += kmeans_cap_once(&series, &mut rng, &mut cl);
        }
        total
    }

    /// The measured unit of [`kmeans_cap`]: one fit at the work cap.
    #[inline(never)]
    pub fn kmeans_cap_once(series: &[Series<SAMPLES>], rng: &mut Xoshiro256PlusPlus, cl: &mut Clustering<64, CLUSTERS, SAMPLES>) -> f32 {
        let options = KMeansOptions {
            clusters: CLUSTERS,
            restarts: 4,
            max_iterations: 64,
            tolerance: 0.0,
        };
        let _ = kmeans::fit(series, &options, rng, cl);
        cl.inertia
    }

    /// `reps` trials of 600 control ticks against the kinematic rig.
    #[inline(never)]
    pub fn trials(reps: u32) -> usize {
        let arm = ArmModel::default();
        let plan = TrialPlan::default();
        // Compliant (the default profile's actions): its ticks near the object hold commands back.
        let action = Action {
            steps: [[0.3, 0.1, -0.4], [0.2, -0.4, 0.1], [-0.5, 0.2, 0.4]],
            lead: 0.005,
        };
        let mut rig = KinematicRig::default();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut n = 0;
        for _ in 0..reps {
            n += trial_once(&arm, &plan, &action, &mut rig, &mut rng);
        }
        n
    }

    /// The measured unit: one trial (600 ticks: IK, limiter, command, sensor).
    #[inline(never)]
    pub fn trial_once(
        arm: &ArmModel,
        plan: &TrialPlan,
        action: &Action<WAYPOINTS>,
        rig: &mut KinematicRig,
        rng: &mut Xoshiro256PlusPlus,
    ) -> usize {
        let mut series = Series::<SAMPLES>::new();
        let Ok(exec) = Executor::new::<WAYPOINTS, SAMPLES>(*arm, *plan, ExecOptions::default()) else {
            return 0;
        };
        let _ = exec.execute(rig, action, rng, &mut series, &mut FaultCounts::default());
        series.len()
    }

    /// 16 series of 50 x 3 from the synthetic batch, for the slice workloads.
    fn reference_series() -> ([Series<SAMPLES>; ENVIRONMENTS], [Option<u8>; ENVIRONMENTS]) {
        synthetic::<ENVIRONMENTS>(1)
    }

    /// `B` series of 50 x 3 and their classes: one action on the synthetic batch of `seed`.
    fn synthetic<const B: usize>(seed: u64) -> ([Series<SAMPLES>; B], [Option<u8>; B]) {
        let mut batch = SyntheticBatch::<B>::new(seed);
        let _ = batch.draw(B);
        let action = Action::stiff([[0.4, 0.0, -0.4], [0.0, 0.3, 0.0], [0.0; 3]]);
        let mut series = [Series::<SAMPLES>::new(); B];
        let mut classes = [None; B];
        let mut outcomes = [causal_probe_core::batch::TrialOutcome::default(); B];
        let _ = batch.run(&action, &mut series, &mut classes, &mut outcomes);
        (series, classes)
    }

    type Run16 = kmeans::Run<ENVIRONMENTS, CLUSTERS, SAMPLES>;
    type Clustering16 = Clustering<ENVIRONMENTS, CLUSTERS, SAMPLES>;

    /// Options under which every step after a seeding is a Lloyd iteration (tolerance 0: it
    /// never stops early), the costliest clustering slice.
    const NEVER_CONVERGE: KMeansOptions = KMeansOptions {
        clusters: CLUSTERS,
        restarts: 1,
        max_iterations: 200,
        tolerance: 0.0,
    };

    /// The slices of an action's scoring (`Learner::work`), `reps` of the one named: `check`
    /// (the failed-trial scan and the clustering's input check), `seed` (one k-means++
    /// seeding), `lloyd` (one Lloyd iteration: assign and update), `score` (F1, silhouette).
    #[inline(never)]
    pub fn slices(what: &str, reps: u32) -> f32 {
        let (series, classes) = reference_series();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let (mut run, mut out) = (Run16::NEW, Clustering16::default());
        if what == "score" {
            let _ = kmeans::fit(&series, &KMeansOptions::default(), &mut rng, &mut out);
        }
        let mut total = 0.0;
        for rep in 0..reps {
            if what == "check" || what == "seed" || rep % 150 == 0 && what == "lloyd" {
                let _ = run.start(&series, &NEVER_CONVERGE, &mut out);
            }
            total += match what {
                "check" => check_slice_once(&mut run, &series, &mut out),
                "seed" => seed_slice_once(&mut run, &series, &mut rng, &mut out),
                "lloyd" => {
                    if rep % 150 == 0 {
                        let _ = run.step(&series, &NEVER_CONVERGE, &mut rng, &mut out);
                    }
                    lloyd_slice_once(&mut run, &series, &mut rng, &mut out)
                }
                _ => score_slice_once(&series, &classes, &out),
            };
        }
        total
    }

    /// The measured unit of the `check` slice.
    #[inline(never)]
    pub fn check_slice_once(run: &mut Run16, series: &[Series<SAMPLES>], out: &mut Clustering16) -> f32 {
        let _ = run.start(series, &KMeansOptions::default(), out);
        out.inertia
    }

    /// The measured unit of the `seed` slice (from a started run).
    #[inline(never)]
    pub fn seed_slice_once(run: &mut Run16, series: &[Series<SAMPLES>], rng: &mut Xoshiro256PlusPlus, out: &mut Clustering16) -> f32 {
        let _ = run.step(series, &NEVER_CONVERGE, rng, out);
        out.inertia
    }

    /// The measured unit of the `lloyd` slice (after the seeding).
    #[inline(never)]
    pub fn lloyd_slice_once(run: &mut Run16, series: &[Series<SAMPLES>], rng: &mut Xoshiro256PlusPlus, out: &mut Clustering16) -> f32 {
        // (A body of its own: identical functions would be merged into one symbol.)
        f32::from(u8::from(run.step(series, &NEVER_CONVERGE, rng, out).unwrap_or(true)))
    }

    /// The measured unit of the `score` slice.
    #[inline(never)]
    pub fn score_slice_once(series: &[Series<SAMPLES>], classes: &[Option<u8>], out: &Clustering16) -> f32 {
        score::score::<ENVIRONMENTS, SAMPLES>(series, out.labels(), classes, 0.3).reward
    }

    /// `reps` checkpoints of a reference learner after its first iteration, and `reps` draws
    /// of its second (the CEM sampling of 60 actions from normals: the costlier draw).
    #[inline(never)]
    pub fn learner_calls(what: &str, reps: u32) -> f32 {
        let options = LearnerOptions {
            actions: ACTIONS,
            ..LearnerOptions::default()
        };
        let Ok(mut learner) = ReferenceLearner::new(options) else {
            return 0.0;
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let _ = learner.step(&mut SyntheticBatch::<ENVIRONMENTS>::new(3), &mut rng);
        let mut buf = vec![0u8; ReferenceLearner::CHECKPOINT_SIZE];
        let mut total = 0.0;
        for _ in 0..reps {
            total += match what {
                "checkpoint" => checkpoint_once(&learner, &mut buf),
                _ => {
                    let mut fresh = learner.clone();
                    draw_once(&mut fresh, &mut rng)
                }
            };
        }
        let _ = learner.submit_draw(Ok(()), &mut rng);
        total
    }

    /// The measured unit: one checkpoint of the whole learner.
    #[inline(never)]
    pub fn checkpoint_once(learner: &ReferenceLearner, buf: &mut [u8]) -> f32 {
        learner.checkpoint(buf).map_or(0.0, |n| n as f32)
    }

    /// `reps` value readings (`value`) or loads of the stored curve (`load`) of a response
    /// curve of 16 knots fitted on 64 synthetic series of 50 x 3.
    #[inline(never)]
    pub fn calibration(what: &str, reps: u32) -> f32 {
        use causal_probe_core::calibrate::ResponseCurve;
        let (series, _) = synthetic::<64>(4);
        let values: Vec<f32> = (0..64).map(|i| i as f32).collect();
        let Ok(curve) = ResponseCurve::fit(&series, &values) else {
            return 0.0;
        };
        let mut stored = vec![0u8; ResponseCurve::<SAMPLES>::STORED_SIZE];
        let _ = curve.store(&mut stored);
        let mut into = Box::new(ResponseCurve::<SAMPLES>::BLANK);
        let mut total = 0.0;
        for rep in 0..reps {
            total += match what {
                "load" => calibration_load_once(&mut into, &stored),
                _ => calibration_value_once(&curve, &series[rep as usize % 64]),
            };
        }
        total
    }

    /// The measured unit: one value read off the curve.
    #[inline(never)]
    pub fn calibration_value_once(curve: &causal_probe_core::calibrate::ResponseCurve<SAMPLES>, series: &Series<SAMPLES>) -> f32 {
        curve.value(series).unwrap_or(0.0)
    }

    /// The measured unit: one load of a stored curve, in place (CRC-32 and checks included).
    #[inline(never)]
    pub fn calibration_load_once(into: &mut causal_probe_core::calibrate::ResponseCurve<SAMPLES>, stored: &[u8]) -> f32 {
        f32::from(u8::from(into.load_into(stored).is_ok()))
    }

    /// The measured unit: one draw's result, with the CEM sampling of the iteration's actions.
    #[inline(never)]
    pub fn draw_once(learner: &mut ReferenceLearner, rng: &mut Xoshiro256PlusPlus) -> f32 {
        let _ = learner.submit_draw(Ok(()), rng);
        learner.last_iteration().0.len() as f32
    }
}
