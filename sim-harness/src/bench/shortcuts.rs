//! The exact speed shortcuts of a batch ([`SimBench::run`]) in the mass and friction cases,
//! whose environments differ only in the cube: an action that never touches the cube is
//! answered from cube-only worlds, and one that does is branched at the first touch
//! ([`super::branch`]) where the environments' difference has not acted yet.

use super::{Environment, Rolled, SimBench, branch};
use crate::world::{SimError, World};
use causal_probe_core::fault::FaultCounts;
use causal_probe_core::hal::{ControlClock, ObjectSensor, TrialSetup};
use causal_probe_core::series::Series;
use causal_probe_core::trajectory::Action;
use causal_probe_core::trial::{TrialError, TrialReport};
use rayon::prelude::*;
use std::sync::atomic::Ordering;

impl SimBench {
    /// True when one environment's arm motion stands for all: the environments differ only in
    /// the cube (mass or friction), and the shortcut is on.
    fn can_share(&self) -> bool {
        let s = &self.spec.scenario;
        let case = &s.scenario().case;
        let cube_only = case.factor.only_the_cube() && case.second.as_ref().is_none_or(|f| f.factor.only_the_cube());
        s.scenario().world.share_untouched && cube_only && !self.faults.enabled()
    }

    /// True when the arm moved alike in every environment, given the first one's report: always
    /// for a stiff action; for a compliant one only if every tick where its lead would change
    /// the command was inside or outside the lead's zone by a margin (1 cm plus the sensor's
    /// resolution and 20 sigma of its noise) that no other environment's reading of its resting
    /// cube comes near, so each environment held back the same commands.
    fn arm_alike<const W: usize>(&self, action: &Action<W>, first: &TrialReport) -> bool {
        let s = self.spec.scenario.scenario();
        let margin = 0.01 + s.sensor.resolution + 20.0 * s.sensor.noise_sigma;
        !action.is_compliant() || f64::from(first.lead_margin) > margin
    }

    /// Environment `env`'s rollout branched from `lead` (the first environment's, recorded),
    /// or run in full when its commands leave the recorded ones or its world cannot be forked.
    pub(super) fn branched<const W: usize, const T: usize>(
        &self,
        env: &Environment,
        action: &Action<W>,
        run: u64,
        out: &mut Series<T>,
        lead: &branch::Lead,
    ) -> Rolled {
        let resting = lead.needs_resting(&env.params).then(|| self.resting_until(env, lead)).flatten();
        let Some(mut rig) = branch::Branch::new(lead, env.params, resting) else {
            return self.rollout_tracked(env, action, run, out);
        };
        let noise = Self::noise(env, run);
        let mut faults = FaultCounts::ZERO;
        let r = self.exec.run_trial(&mut rig, action, &noise, out, &mut faults);
        match (rig.diverged, rig.world()) {
            (false, Some(w)) => {
                self.branched.fetch_add(1, Ordering::Relaxed);
                (r, w.touched, faults)
            }
            _ => self.rollout_tracked(env, action, run, out),
        }
    }

    /// `env`'s cube-only world stepped to tick `until`, with the cube's true position at the
    /// start and at every sample tick up to `until` (at most the plan's samples).
    fn cube_only(&self, env: &Environment, until: u32) -> Result<(World, Vec<[f32; 3]>), SimError> {
        let mut world = World::without_arm(self.spec.clone(), env.params);
        world.start_trial(&[0.0; 3])?;
        let plan = self.plan();
        let mut out = Vec::with_capacity(plan.samples + 1);
        out.push(world.object_position()?);
        for tick in 1..=until {
            world.wait_tick()?;
            if tick % plan.sample_every == 0 && out.len() <= plan.samples {
                out.push(world.object_position()?);
            }
        }
        Ok((world, out))
    }

    /// `env`'s cube-only world at `lead`'s snapshot tick, with the object readings the replay
    /// makes up to it (the start and every sample tick before it); `None` if it fails.
    fn resting_until(&self, env: &Environment, lead: &branch::Lead) -> Option<(World, Vec<[f32; 3]>)> {
        let until = lead.snapshot_tick()?;
        let (world, mut objects) = self.cube_only(env, until).ok()?;
        if until % self.plan().sample_every == 0 {
            objects.pop(); // the snapshot tick's own reading comes from the fork
        }
        Some((world, objects))
    }

    /// True positions of an untouched cube at every sample tick, simulated without the arm.
    fn resting_positions(&self, env: &Environment) -> Result<Vec<[f32; 3]>, TrialError<SimError>> {
        let ticks = self.plan().total_ticks(crate::WAYPOINTS) as u32;
        let (_, mut out) = self.cube_only(env, ticks).map_err(TrialError::Hal)?;
        out.remove(0); // the start is not a sample
        Ok(out)
    }

    /// The series an untouched cube gives in `env`, through the sensor with this rollout's noise
    /// (the same readings `execute` would make).
    fn untouched_series<const T: usize>(
        &self,
        env: &Environment,
        resting: &[[f32; 3]],
        run: u64,
        out: &mut Series<T>,
    ) -> Result<(), TrialError<SimError>> {
        let mut noise = Self::noise(env, run);
        out.clear();
        for &p in resting {
            out.push(self.exec.options().sensor.measure(p, &mut noise))
                .map_err(|_| TrialError::Hal(SimError::Request("series capacity".into())))?;
        }
        self.rollouts.fetch_add(1, Ordering::Relaxed);
        self.shared.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// Every environment's rollout of `action`, in environment order, with two exact shortcuts
    /// when the environments differ only in the cube. The first environment runs in full; if
    /// its arm never touched the cube, the arm moved identically in every environment, so every
    /// other cube simply rests: its series comes from a cube-only world. If it did touch, every
    /// other environment whose difference had not acted before the touch is branched from a
    /// snapshot of the first one's world shortly before it ([`branch`]). The first environments
    /// run together, one per thread, so that no core idles while the first one decides; when a
    /// shortcut applies, the others' full series are replaced by the shortcut's (the same bits,
    /// tested: `tests/tests/shortcuts_exact.rs`), so the answer never depends on the number of
    /// threads.
    pub(super) fn run_all<const W: usize, const T: usize>(
        &mut self,
        action: &Action<W>,
        series: &mut [Series<T>],
        run: u64,
    ) -> Vec<Rolled> {
        let this = &*self;
        if !self.can_share() || series.is_empty() {
            return series
                .par_iter_mut()
                .zip(this.envs.par_iter())
                .map(|(s, env)| {
                    this.rollouts.fetch_add(1, Ordering::Relaxed);
                    this.rollout_tracked(env, action, run, s)
                })
                .collect();
        }
        let lead = rayon::current_num_threads().clamp(1, series.len());
        let (first, rest) = series.split_at_mut(lead);
        let mut recorded = branch::Lead::default();
        let (s0, others) = first.split_at_mut(1); // lead >= 1
        let (head, led) = rayon::join(
            || this.rollout_recorded(&this.envs[0], action, run, &mut s0[0], Some(&mut recorded)),
            || {
                others
                    .par_iter_mut()
                    .zip(this.envs[1..lead].par_iter())
                    .map(|(s, env)| this.rollout_tracked(env, action, run, s))
                    .collect::<Vec<Rolled>>()
            },
        );
        self.rollouts.fetch_add(1, Ordering::Relaxed);
        let untouched = head.0.as_ref().is_ok_and(|r| self.arm_alike(action, r)) && !head.1;
        let branches = head.0.is_ok() && head.2 == FaultCounts::ZERO && recorded.snapshot_tick().is_some();
        let mut done: Vec<Rolled> = Vec::with_capacity(self.envs.len());
        done.push(head);
        if untouched {
            self.shortcut(others, rest, run, &mut done);
        } else if branches {
            let this = &*self;
            let more: Vec<Rolled> = others
                .par_iter_mut()
                .chain(rest.par_iter_mut())
                .zip(this.envs[1..].par_iter())
                .map(|(s, env)| this.branched(env, action, run, s, &recorded))
                .collect();
            self.rollouts.fetch_add(self.envs.len() as u64 - 1, Ordering::Relaxed);
            done.extend(more);
        } else {
            self.rollouts.fetch_add(lead as u64 - 1, Ordering::Relaxed);
            done.extend(led);
            let this = &*self;
            let more: Vec<Rolled> = rest
                .par_iter_mut()
                .zip(this.envs[lead..].par_iter())
                .map(|(s, env)| {
                    this.rollouts.fetch_add(1, Ordering::Relaxed);
                    this.rollout_tracked(env, action, run, s)
                })
                .collect();
            done.extend(more);
        }
        done
    }

    /// The shortcut's series for environments 1.. (`others` then `rest`), pushed onto `done`.
    fn shortcut<const T: usize>(&mut self, others: &mut [Series<T>], rest: &mut [Series<T>], run: u64, done: &mut Vec<Rolled>) {
        let mut failed: Vec<Option<TrialError<SimError>>> = vec![None; self.envs.len()];
        for (i, slot) in failed.iter_mut().enumerate().skip(1) {
            if self.resting[i].is_none() {
                match self.resting_positions(&self.envs[i]) {
                    Ok(p) => self.resting[i] = Some(p),
                    Err(e) => *slot = Some(e),
                }
            }
        }
        let this = &*self;
        let results: Vec<Rolled> = others
            .par_iter_mut()
            .chain(rest.par_iter_mut())
            .enumerate()
            .map(|(k, s)| {
                let i = k + 1;
                if let Some(e) = &failed[i] {
                    return (Err(e.clone()), false, FaultCounts::ZERO);
                }
                let resting = this.resting[i].as_deref().unwrap_or(&[]);
                let r = this
                    .untouched_series(&this.envs[i], resting, run, s)
                    .map(|()| TrialReport::default());
                (r, false, FaultCounts::ZERO)
            })
            .collect();
        done.extend(results);
    }
}
