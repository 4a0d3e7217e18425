//! C-16: face pushes (`learning.face_pushes`) are the first iteration's first actions, built
//! from where the cube starts; in the simulated world a face push with a mid-box lead moves a
//! light cube with the arm and leaves a heavy one nearly in place (a step-like response);
//! a scenario whose cube sits under the end effector's start is refused, naming the field; a
//! flight computer is told the geometry and builds the same pushes from it.
use causal_probe_core::face::MAX_FACE_PUSHES;
use causal_probe_core::learner::{Learner, first_face_pushes};
use causal_probe_core::synthetic::SyntheticBatch;
use causal_probe_sim::SimAction;
use causal_probe_sim::bench::SimBench;
use causal_probe_sim::scenario::Factor;
use causal_probe_tests::{config, scenario};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn with_face_pushes() -> causal_probe_sim::scenario::RunConfig {
    let mut s = scenario(Factor::Mass);
    s.learning.face_pushes = true;
    config(&s)
}

/// How far (m, along x) a cube of `mass` kg moved under `action`.
fn moved(bench: &SimBench, mass: f64, action: &SimAction) -> f32 {
    causal_probe_tests::pushed(bench, mass, 3, action).0
}

#[test]
fn face_pushes_move_a_light_cube_and_leave_a_heavy_one() {
    let c = with_face_pushes();
    let pushes = c.proposals();
    assert_eq!(pushes.len(), MAX_FACE_PUSHES);
    let bench = SimBench::new(&c, 1).unwrap();
    // Gap 0.05 m, depth 0.02 m, the lead bin at the box's centre (5.5 mrad of [3, 8]).
    let mid = pushes[2];
    assert!((mid.lead - 0.0055).abs() < 1e-6, "{mid:?}");
    let (light, heavy) = (moved(&bench, 15.0, &mid), moved(&bench, 65.0, &mid));
    assert!(light > 0.03 && heavy < 0.2 * light, "light {light} m, heavy {heavy} m");
}

#[test]
fn the_learner_scores_the_face_pushes_first() {
    let c = with_face_pushes();
    let mut l = Box::new(Learner::<3, 50, 16, 64, 20>::new(c.learner()).unwrap());
    assert_eq!(l.propose(c.proposals()), Ok(MAX_FACE_PUSHES));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    l.step(&mut SyntheticBatch::<16>::new(1), &mut rng).unwrap();
    assert_eq!(&l.last_iteration().0[..MAX_FACE_PUSHES], c.proposals());
}

#[test]
fn a_cube_under_the_start_is_refused_by_field() {
    let mut s = scenario(Factor::Mass);
    s.learning.face_pushes = true;
    s.world.cube_start = [s.trial.start[0], s.trial.start[1], 0.125];
    let e = s.resolve().unwrap_err();
    assert_eq!(e.field, "learning.face_pushes", "{e}");
    let mut off = scenario(Factor::Mass);
    off.learning.face_pushes = false;
    assert!(config(&off).proposals().is_empty());
}

#[test]
fn a_flight_computer_told_the_geometry_builds_the_same_pushes() {
    let c = with_face_pushes();
    let g = c.face().expect("a geometry with face pushes on");
    assert_eq!((g.object[0], g.half_extent), (1.4, 0.125), "{g:?}");
    let mut pushes = [SimAction::default(); MAX_FACE_PUSHES];
    let n = first_face_pushes(&c.learner(), &g, &mut pushes).unwrap();
    assert_eq!(&pushes[..n], c.proposals());
    let mut off = scenario(Factor::Mass);
    off.learning.face_pushes = false;
    assert_eq!(config(&off).face(), None);
}
