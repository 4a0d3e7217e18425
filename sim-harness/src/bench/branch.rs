//! Branching the environments of an action at the arm's first touch. Until the arm touches the
//! cube, its motion is the same in every environment of the mass and friction cases (the arm
//! does not feel the cube), so the first environment's rollout is recorded up to a snapshot of
//! its world shortly before the touch, and every other environment replays the recorded ticks
//! through its own core trial machine (its own sensor noise, and for another mass its own
//! resting cube's readings), checks that its commands are the recorded ones, and continues from
//! a fork of the snapshot with its own friction and, for another mass, its own resting cube
//! ([`World::fork`]).

use crate::world::{EnvParams, SimError, World};
use causal_probe_core::arm::JointAngles;
use causal_probe_core::hal::{ControlClock, ErrorType, JointServos, JointState, ObjectSensor, TrialSetup};
use causal_probe_core::series::Sample;

/// Ticks between snapshots of the recorded rollout (a snapshot copies the whole world).
pub const SNAPSHOT_EVERY: u32 = 8;

/// What the first environment's rollout recorded before its arm touched the cube.
#[derive(Default)]
pub struct Lead {
    start: Option<JointAngles>,
    commands: Vec<JointAngles>,
    joints: Vec<JointState>,
    objects: Vec<Sample>,
    /// The latest snapshot before the touch, with the counts of calls recorded up to it.
    snapshot: Option<(World, [usize; 3])>,
}

impl Lead {
    /// The tick of the snapshot, when there is one after the trial's start.
    pub fn snapshot_tick(&self) -> Option<u32> {
        self.snapshot.as_ref().map(|(w, _)| w.tick()).filter(|&t| t > 0)
    }

    /// Whether a branch to `env` needs `env`'s own resting cube ([`World::fork`]).
    pub fn needs_resting(&self, env: &EnvParams) -> bool {
        self.snapshot.as_ref().is_some_and(|(w, _)| w.needs_resting(env))
    }
}

/// The first environment's world, recording what a branch replays.
pub struct Recorder<'a> {
    /// The world.
    pub world: World,
    lead: &'a mut Lead,
}

impl<'a> Recorder<'a> {
    /// Records the rollouts run on `world` into `lead` (each trial start clears it).
    pub fn new(world: World, lead: &'a mut Lead) -> Self {
        Self { world, lead }
    }

    fn recording(&self) -> bool {
        !self.world.touched
    }
}

impl ErrorType for Recorder<'_> {
    type Error = SimError;
}

impl TrialSetup for Recorder<'_> {
    fn start_trial(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        *self.lead = Lead {
            start: Some(*angles),
            ..Lead::default()
        };
        self.world.start_trial(angles)
    }
}

impl JointServos for Recorder<'_> {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        let s = self.world.joint_state()?;
        if self.recording() {
            self.lead.joints.push(s);
        }
        Ok(s)
    }
    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        if self.recording() {
            self.lead.commands.push(*angles);
        }
        self.world.command_angles(angles)
    }
}

impl ControlClock for Recorder<'_> {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        self.world.wait_tick()?;
        if self.recording() && self.world.tick().is_multiple_of(SNAPSHOT_EVERY) {
            let counts = [self.lead.commands.len(), self.lead.joints.len(), self.lead.objects.len()];
            self.lead.snapshot = self.world.snapshot().map(|w| (w, counts));
        }
        Ok(())
    }
}

impl ObjectSensor for Recorder<'_> {
    fn object_position(&mut self) -> Result<Sample, SimError> {
        let p = self.world.object_position()?;
        if self.recording() {
            self.lead.objects.push(p);
        }
        Ok(p)
    }
}

/// Another environment's rollout: the recorded ticks replayed up to the snapshot, then a fork of
/// it. A command that differs from the recorded one ends the trial with a request error and
/// sets [`Branch::diverged`]: the caller runs that environment in full instead.
pub struct Branch<'a> {
    lead: &'a Lead,
    env: EnvParams,
    /// For another mass: its cube-only world at the snapshot tick and its own object readings.
    resting: Option<(World, Vec<Sample>)>,
    world: Option<World>,
    at: [usize; 3],
    /// True once this environment's commands left the recorded ones.
    pub diverged: bool,
}

impl<'a> Branch<'a> {
    /// A branch of `lead` for environment `env`, with `resting` ([`Branch::resting`]) when
    /// `env`'s mass differs; `None` when the snapshot cannot be forked to `env`
    /// ([`World::can_fork`]) or `resting` is missing.
    pub fn new(lead: &'a Lead, env: EnvParams, resting: Option<(World, Vec<Sample>)>) -> Option<Self> {
        let (snapshot, counts) = lead.snapshot.as_ref()?;
        let ok = match &resting {
            None => !snapshot.needs_resting(&env),
            Some((_, objects)) => objects.len() == counts[2],
        };
        (ok && snapshot.can_fork(&env)).then_some(Self {
            lead,
            env,
            resting,
            world: None,
            at: [0; 3],
            diverged: false,
        })
    }

    /// The forked world, once the replay has reached the snapshot.
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    fn diverge(&mut self, what: &str) -> SimError {
        self.diverged = true;
        SimError::Request(format!("branch left the recorded rollout: {what}"))
    }

    fn replayed<T: Copy>(&mut self, slot: usize, recorded: &[T], what: &str) -> Result<T, SimError> {
        next(&mut self.at[slot], recorded).ok_or_else(|| self.diverge(what))
    }
}

/// The value at `*at` in `recorded`, advancing `at`; `None` past the end.
fn next<T: Copy>(at: &mut usize, recorded: &[T]) -> Option<T> {
    let v = recorded.get(*at).copied()?;
    *at += 1;
    Some(v)
}

impl ErrorType for Branch<'_> {
    type Error = SimError;
}

impl TrialSetup for Branch<'_> {
    fn start_trial(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        if self.lead.start != Some(*angles) || self.world.is_some() || self.at != [0; 3] {
            return Err(self.diverge("start"));
        }
        Ok(())
    }
}

impl JointServos for Branch<'_> {
    fn joint_state(&mut self) -> Result<JointState, SimError> {
        match self.world.as_mut() {
            Some(w) => w.joint_state(),
            None => self.replayed(1, &self.lead.joints, "joint state"),
        }
    }
    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), SimError> {
        if let Some(w) = self.world.as_mut() {
            return w.command_angles(angles);
        }
        if self.replayed(0, &self.lead.commands, "command")? != *angles {
            return Err(self.diverge("command"));
        }
        Ok(())
    }
}

impl ControlClock for Branch<'_> {
    fn wait_tick(&mut self) -> Result<(), SimError> {
        if let Some(w) = self.world.as_mut() {
            return w.wait_tick();
        }
        let Some((snapshot, counts)) = self.lead.snapshot.as_ref() else {
            return Err(self.diverge("no snapshot"));
        };
        // The snapshot was taken after the tick whose command is the last one recorded before it.
        if self.at[0] == counts[0] {
            if self.at[1] != counts[1] || self.at[2] != counts[2] {
                return Err(self.diverge("snapshot"));
            }
            let resting = self.resting.as_ref().map(|(w, _)| w);
            self.world = Some(snapshot.fork(self.env, resting).ok_or_else(|| self.diverge("fork"))?);
        }
        Ok(())
    }
}

impl ObjectSensor for Branch<'_> {
    fn object_position(&mut self) -> Result<Sample, SimError> {
        if let Some(w) = self.world.as_mut() {
            return w.object_position();
        }
        let objects = self.resting.as_ref().map_or(&self.lead.objects[..], |(_, o)| &o[..]);
        next(&mut self.at[2], objects).ok_or_else(|| self.diverge("object"))
    }
}

#[cfg(test)]
mod tests {
    use super::super::SimBench;
    use super::{Branch, Lead};
    use crate::SimSeries;
    use crate::scenario::{Factor, Scenario, case_file};
    use causal_probe_core::batch::Environments;
    use causal_probe_core::trajectory::Action;

    /// A bench of `factor`'s case with exact positions (no noise, no rounding), two environments.
    fn bench_of(factor: Factor) -> SimBench {
        let mut s = Scenario::load(&case_file(factor)).unwrap();
        (s.sensor.resolution, s.sensor.noise_sigma) = (0.0, 0.0);
        let mut b = SimBench::new(&s.resolve().unwrap(), 5).unwrap();
        b.draw(2).unwrap();
        b
    }

    fn bench() -> SimBench {
        bench_of(Factor::Friction)
    }

    /// Environment 1's series, in full and branched from environment 0's recorded rollout,
    /// and the recording.
    fn both(b: &SimBench, action: &Action<3>) -> (SimSeries, SimSeries, Lead) {
        let [e0, e1] = [b.environments()[0], b.environments()[1]];
        let mut lead = Lead::default();
        let head = b.rollout_recorded(&e0, action, 1, &mut SimSeries::new(), Some(&mut lead));
        assert!(head.0.is_ok() && head.1, "the first environment's arm touches the cube");
        let (mut full, mut branched) = (SimSeries::new(), SimSeries::new());
        assert!(b.rollout_tracked(&e1, action, 1, &mut full).0.is_ok());
        assert!(b.branched(&e1, action, 1, &mut branched, &lead).0.is_ok());
        (full, branched, lead)
    }

    /// A stiff push's rollout in environment 1 of `factor`'s case, branched from environment 0,
    /// is its full rollout bit for bit.
    fn branch_is_full(factor: Factor) {
        let b = bench_of(factor);
        let [p0, p1] = [b.environments()[0].params, b.environments()[1].params];
        assert_ne!((p0.mass, p0.friction), (p1.mass, p1.friction));
        let stiff = Action::<3> {
            steps: [
                [0.1, 0.0, -0.18],
                [0.212_563_93, -0.205_620_11, -0.066_886_78],
                [-0.244_509_64, 0.022_919_536, 0.350_756_53],
            ],
            lead: f32::INFINITY,
        };
        let (full, branched, lead) = both(&b, &stiff);
        assert!(lead.snapshot_tick().is_some_and(|t| t > 100), "{:?}", lead.snapshot_tick());
        assert_eq!(b.branched_counter().load(std::sync::atomic::Ordering::Relaxed), 1);
        assert_eq!(full, branched);
    }

    #[test]
    fn a_branch_is_the_full_rollout_of_another_friction() {
        branch_is_full(Factor::Friction);
    }

    #[test]
    fn a_branch_is_the_full_rollout_of_another_mass() {
        branch_is_full(Factor::Mass);
    }

    /// Regression: a compliant action whose arm slid over the ground before it met the cube was
    /// branched, and the ground's friction had already acted on the arm.
    #[test]
    fn a_fork_is_refused_once_the_arm_touched_the_ground() {
        let b = bench();
        let low = Action::<3> {
            steps: [
                [0.391_756_24, -0.395_662_37, -0.477_364_78],
                [0.422_329_25, 0.257_070_9, -0.276_897_9],
                [0.418_086_47, 0.322_634_4, -0.216_341_38],
            ],
            lead: 0.018,
        };
        let (full, branched, lead) = both(&b, &low);
        assert_eq!(full, branched);
        assert!(Branch::new(&lead, b.environments()[1].params, None).is_none());
        assert_eq!(b.branched_counter().load(std::sync::atomic::Ordering::Relaxed), 0);
    }

    #[test]
    fn another_mass_needs_its_resting_cube_and_another_gravity_is_not_forked() {
        let b = bench();
        let stiff = Action::<3> {
            steps: [[0.1, 0.0, -0.18], [0.2, 0.0, 0.0], [0.0, 0.0, 0.2]],
            lead: f32::INFINITY,
        };
        let (_, _, lead) = both(&b, &stiff);
        let mut other = b.environments()[0].params;
        assert!(Branch::new(&lead, other, None).is_some());
        other.mass += 1.0;
        assert!(lead.needs_resting(&other));
        assert!(Branch::new(&lead, other, None).is_none());
        other = b.environments()[0].params;
        other.gravity += 0.1;
        assert!(Branch::new(&lead, other, None).is_none());
    }
}
