//! I-2: the core's rover-side batch adapter (`sequential::Sequential`) runs an action's
//! environments one after the other on one rig that presents object i before each trial; on
//! the simulated bench it gives exactly the series of the parallel bench, and a learner runs
//! on it.
use causal_probe_core::arm::JointAngles;
use causal_probe_core::batch::{Environments, TrialOutcome};
use causal_probe_core::hal::{self, ControlClock, ErrorKind, JointServos, JointState, ObjectSelect, ObjectSensor, TrialSetup};
use causal_probe_core::learner::{Learner, LearnerOptions};
use causal_probe_core::sequential::Sequential;
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_sim::bench::{Environment, SimBench};
use causal_probe_sim::scenario::Factor;
use causal_probe_sim::world::{SimError, World, WorldSpec};
use causal_probe_tests::{config, noiseless, scenario};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// One simulated rig with a shelf of objects: presenting object i builds its world.
struct SimShelf {
    spec: WorldSpec,
    shelf: Vec<Environment>,
    chosen: usize,
    world: Option<World>,
}

impl SimShelf {
    /// A shelf holding the bench's drawn environments.
    fn of(bench: &SimBench) -> Self {
        Self {
            spec: bench.spec().clone(),
            shelf: bench.environments().to_vec(),
            chosen: 0,
            world: None,
        }
    }

    fn world(&mut self) -> Result<&mut World, SimError> {
        self.world.as_mut().ok_or(SimError::Request("no object presented".into()))
    }
}

impl hal::ErrorType for SimShelf {
    type Error = SimError;
}
impl ObjectSelect for SimShelf {
    fn select(&mut self, count: usize) -> Result<(), SimError> {
        if count > self.shelf.len() {
            return Err(SimError::Request(format!(
                "{count} objects wanted, {} on the shelf",
                self.shelf.len()
            )));
        }
        self.chosen = count;
        Ok(())
    }
    fn present(&mut self, index: usize) -> Result<Option<u8>, SimError> {
        let env = self
            .shelf
            .get(index)
            .filter(|_| index < self.chosen)
            .ok_or(SimError::Request("no such object".into()))?;
        let class = env.class;
        self.world = Some(World::new(self.spec.clone(), env.params));
        Ok(Some(class))
    }
}
impl TrialSetup for SimShelf {
    fn start_trial(&mut self, a: &JointAngles) -> Result<(), SimError> {
        self.world()?.start_trial(a)
    }
}
impl JointServos for SimShelf {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        self.world()?.joint_state()
    }
    fn command_angles(&mut self, a: &JointAngles) -> Result<(), SimError> {
        self.world()?.command_angles(a)
    }
}
impl ControlClock for SimShelf {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        self.world()?.wait_tick()
    }
}
impl ObjectSensor for SimShelf {
    fn object_position(&mut self) -> Result<[f32; 3], SimError> {
        self.world()?.object_position()
    }
}

#[test]
fn one_rig_in_turn_gives_the_parallel_benchs_series() {
    let s = config(&noiseless(Factor::Mass));
    let mut bench = SimBench::new(&s, 21).unwrap();
    bench.draw(16).unwrap();
    let shelf = SimShelf::of(&bench);
    let mut seq = Sequential::new(shelf, *bench.executor(), Xoshiro256PlusPlus::seed_from_u64(0));
    seq.draw(16).unwrap();
    let push = Action::<3>::stiff([[0.3, 0.0, -0.18], [0.4, 0.0, 0.0], [0.0, 0.0, 0.2]]);
    let (mut a, mut b) = ([Series::<50>::new(); 16], [Series::<50>::new(); 16]);
    let (mut ca, mut cb) = ([None; 16], [None; 16]);
    let (mut oa, mut ob) = ([TrialOutcome::default(); 16], [TrialOutcome::default(); 16]);
    bench.run(&push, &mut a, &mut ca, &mut oa).unwrap();
    seq.run(&push, &mut b, &mut cb, &mut ob).unwrap();
    assert_eq!(ca, cb);
    assert_eq!(oa, ob);
    assert_eq!(a, b, "the same series, environment by environment (no sensor noise)");
    assert!(a[0].samples()[49] != a[0].samples()[0], "the push moved the cube");
}

#[test]
fn a_learner_runs_on_one_simulated_rig() {
    let s = config(&scenario(Factor::Gravity));
    let mut bench = SimBench::new(&s, 5).unwrap();
    bench.draw(8).unwrap();
    let shelf = SimShelf::of(&bench);
    let mut seq = Sequential::new(shelf, *bench.executor(), Xoshiro256PlusPlus::seed_from_u64(1));
    let options = LearnerOptions {
        iterations: 2,
        actions: 3,
        environments: 8,
        ..s.learner()
    };
    let mut l = Box::new(Learner::<3, 50, 8, 60, 2>::new(options).unwrap());
    l.run(&mut seq, &mut Xoshiro256PlusPlus::seed_from_u64(2)).unwrap();
    assert_eq!(l.history().len(), 2);
    assert_eq!(l.faults().failed_trials, 0);
    let refused = seq.draw(9).unwrap_err();
    assert_eq!(hal::Error::kind(&refused), ErrorKind::InvalidConfig, "{refused:?}");
}
