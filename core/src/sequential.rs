//! The batch interface on one real rig: [`Sequential`] runs an action in the N environments
//! one after the other, asking the rig (through [`ObjectSelect`]) to present object i before
//! each monitored trial. This is how a rover runs the learner of [`crate::learner`].

use crate::batch::{Environments, TrialOutcome, TrialStatus};
use crate::fault::FaultCounts;
use crate::hal::{self, ErrorKind, ObjectSelect, TrialRig};
use crate::series::Series;
use crate::trajectory::Action;
use crate::trial::{Executor, TrialError};
use rand_core::Rng;

/// Why [`Sequential`] could not run a batch (a trial's own failure is an outcome, not this).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SequentialError<E> {
    /// The rig could not select or present an object.
    Rig(E),
    /// A trial was refused for its configuration (an action the executor does not take).
    Trial(TrialError<E>),
    /// The slices differ in length from the last draw.
    Lengths,
}

impl<E: hal::Error> hal::Error for SequentialError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Rig(e) => e.kind(),
            Self::Trial(t) => hal::Error::kind(t),
            Self::Lengths => ErrorKind::InvalidConfig,
        }
    }
}

/// One rig running a batch's environments in turn; `noise` drives the sensor model (each
/// trial gets the generator's current state, which then moves on by one draw).
#[derive(Clone, Debug)]
pub struct Sequential<R, N> {
    rig: R,
    exec: Executor,
    noise: N,
    count: usize,
}

impl<R, N> Sequential<R, N> {
    /// The adapter over `rig`, running trials as `exec` validated them.
    pub fn new(rig: R, exec: Executor, noise: N) -> Self {
        Self {
            rig,
            exec,
            noise,
            count: 0,
        }
    }

    /// The rig.
    pub fn rig(&mut self) -> &mut R {
        &mut self.rig
    }

    /// The adapter taken apart again.
    pub fn into_rig(self) -> R {
        self.rig
    }
}

impl<R: hal::ErrorType, N> hal::ErrorType for Sequential<R, N> {
    type Error = SequentialError<R::Error>;
}

impl<R, N> Environments for Sequential<R, N>
where
    R: TrialRig + ObjectSelect,
    N: Rng + Clone,
{
    fn draw(&mut self, count: usize) -> Result<(), Self::Error> {
        self.rig.select(count).map_err(SequentialError::Rig)?;
        self.count = count;
        Ok(())
    }

    fn run<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        classes: &mut [Option<u8>],
        outcomes: &mut [TrialOutcome],
    ) -> Result<(), Self::Error> {
        if series.len() != self.count || classes.len() != self.count || outcomes.len() != self.count {
            return Err(SequentialError::Lengths);
        }
        for (i, ((s, c), o)) in series.iter_mut().zip(classes.iter_mut()).zip(outcomes.iter_mut()).enumerate() {
            let mut faults = FaultCounts::ZERO;
            let status = match self.rig.present(i) {
                Ok(class) => {
                    *c = class;
                    let result = self.exec.run_trial(&mut self.rig, action, &self.noise, s, &mut faults);
                    let _ = self.noise.next_u64();
                    match result {
                        Ok(_) => TrialStatus::Ok,
                        Err(e) if hal::Error::kind(&e).is_config() => return Err(SequentialError::Trial(e)),
                        Err(e) => TrialStatus::Failed(hal::Error::kind(&e)),
                    }
                }
                Err(e) if hal::Error::kind(&e).is_config() => return Err(SequentialError::Rig(e)),
                Err(e) => {
                    let kind = hal::Error::kind(&e);
                    faults.record_failed(kind);
                    TrialStatus::Failed(kind)
                }
            };
            *o = TrialOutcome { status, faults };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmModel;
    use crate::learner::{Learner, LearnerOptions};
    use crate::series::SensorModel;
    use crate::testing::KinematicRig;
    use crate::trajectory::TrialPlan;
    use crate::trial::ExecOptions;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// A kinematic arm and a shelf of objects: object i sits 2 cm farther for class 1, and is
    /// presented at the trial's start; every present is logged.
    struct Shelf {
        rig: KinematicRig,
        chosen: usize,
        presented: [usize; 16],
        count: usize,
    }

    impl hal::ErrorType for Shelf {
        type Error = ErrorKind;
    }
    impl hal::JointServos for Shelf {
        fn joint_state(&mut self) -> Result<hal::JointState, ErrorKind> {
            self.rig.joint_state().map_err(|e| match e {})
        }
        fn command_angles(&mut self, a: &crate::arm::JointAngles) -> Result<(), ErrorKind> {
            self.rig.command_angles(a).map_err(|e| match e {})
        }
    }
    impl hal::ControlClock for Shelf {
        fn wait_tick(&mut self) -> Result<(), ErrorKind> {
            self.rig.wait_tick().map_err(|e| match e {})
        }
    }
    impl hal::ObjectSensor for Shelf {
        fn object_position(&mut self) -> Result<[f32; 3], ErrorKind> {
            self.rig.object_position().map_err(|e| match e {})
        }
    }
    impl hal::TrialSetup for Shelf {
        fn start_trial(&mut self, a: &crate::arm::JointAngles) -> Result<(), ErrorKind> {
            self.rig.start_trial(a).map_err(|e| match e {})
        }
    }
    impl ObjectSelect for Shelf {
        fn select(&mut self, count: usize) -> Result<(), ErrorKind> {
            if count > 16 {
                return Err(ErrorKind::OutOfRange);
            }
            self.chosen = count;
            Ok(())
        }
        fn present(&mut self, index: usize) -> Result<Option<u8>, ErrorKind> {
            if index >= self.chosen {
                return Err(ErrorKind::InvalidConfig);
            }
            let class = u8::from(index % 2 == 1);
            self.rig.object = [1.4 + 0.02 * f32::from(class), 0.0, 0.125];
            if let Some(p) = self.presented.get_mut(self.count % 16) {
                *p = index;
            }
            self.count += 1;
            Ok(Some(class))
        }
    }

    fn shelf() -> Shelf {
        Shelf {
            rig: KinematicRig::default(),
            chosen: 0,
            presented: [0; 16],
            count: 0,
        }
    }

    #[test]
    fn runs_each_environment_in_turn_with_its_object() {
        let options = ExecOptions {
            sensor: SensorModel::MILLIMETRE,
            ..ExecOptions::default()
        };
        let exec = Executor::new::<3, 50>(ArmModel::default(), TrialPlan::default(), options).unwrap();
        let mut seq = Sequential::new(shelf(), exec, Xoshiro256PlusPlus::seed_from_u64(1));
        seq.draw(4).unwrap();
        let (mut s, mut c, mut o) = ([Series::<50>::new(); 4], [None; 4], [TrialOutcome::default(); 4]);
        let a = Action::stiff([[0.0, 0.1, 0.0]; 3]);
        seq.run(&a, &mut s, &mut c, &mut o).unwrap();
        assert_eq!(c, [Some(0), Some(1), Some(0), Some(1)]);
        assert!(o.iter().all(|o| o.status == TrialStatus::Ok));
        assert_eq!(
            s[1].samples()[0],
            [1.42, 0.0, 0.125],
            "the sensor reads object 1 where it was presented"
        );
        assert_eq!(s[0].len(), 50);
        assert_eq!(&seq.rig().presented[..4], &[0, 1, 2, 3]);
        assert!(matches!(
            seq.run(&a, &mut s[..3], &mut c[..3], &mut o[..3]),
            Err(SequentialError::Lengths)
        ));
        assert!(matches!(seq.draw(17), Err(SequentialError::Rig(ErrorKind::OutOfRange))));
    }

    #[test]
    fn the_learner_learns_on_one_rig_one_trial_after_the_other() {
        let exec = Executor::new::<3, 50>(ArmModel::default(), TrialPlan::default(), ExecOptions::default()).unwrap();
        let mut seq = Sequential::new(shelf(), exec, Xoshiro256PlusPlus::seed_from_u64(2));
        let options = LearnerOptions {
            iterations: 2,
            actions: 3,
            environments: 4,
            ..LearnerOptions::default()
        };
        let mut l = Learner::<3, 50, 4, 3, 2>::new(options).unwrap();
        l.run(&mut seq, &mut Xoshiro256PlusPlus::seed_from_u64(3)).unwrap();
        assert_eq!(l.history().len(), 2);
        assert_eq!(seq.rig().count, 2 * 3 * 4, "every trial presented its object");
        // The object never moves on a kinematic rig: 2 cm apart, the two classes are found.
        assert_eq!(l.last_best().unwrap().score.f1, Some(1.0));
    }
}
