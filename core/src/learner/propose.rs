//! Proposed actions: candidates the host expects to be informative (for example
//! [`crate::face::face_pushes`]), scored in the first iteration in place of its first uniform
//! draws, then kept or dropped by the CEM like any other.

use super::Learner;
use super::LearnerOptions;
use super::requests::Stage;
use crate::face::{FaceError, FaceGeometry, MAX_FACE_PUSHES, face_pushes};
use crate::trajectory::Action;

/// Why a proposal was refused (the learner is unchanged).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProposeError {
    /// The first iteration's actions are drawn already (or learning has stopped).
    Started,
    /// More actions than the first iteration has.
    TooMany {
        /// Actions proposed.
        given: usize,
        /// Actions of the first iteration.
        limit: usize,
    },
    /// Entry `entry` of action `action` (displacements first, `3 W` the lead) is outside the
    /// action box, or the lead outside the lead box (or not stiff when the lead is not
    /// searched).
    OutOfBox {
        /// Which proposed action.
        action: usize,
        /// Which entry.
        entry: usize,
        /// Its value.
        value: f32,
    },
    /// No face pushes could be built from the geometry ([`Learner::propose_face`]).
    Face(FaceError),
}

impl core::fmt::Display for ProposeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Started => write!(f, "actions can be proposed only before the first iteration's are drawn"),
            Self::TooMany { given, limit } => write!(f, "{given} actions proposed, the first iteration has {limit}"),
            Self::OutOfBox { action, entry, value } => {
                write!(f, "proposed action {action}: entry {entry} = {value} is outside its box")
            }
            Self::Face(e) => write!(f, "no face pushes proposed: {e}"),
        }
    }
}

impl core::error::Error for ProposeError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Face(e) => Some(e),
            _ => None,
        }
    }
}

/// The face pushes of `geometry` that the first iteration under `options` holds (at most
/// [`MAX_FACE_PUSHES`]), written into `out`; returns how many: what to [`Learner::propose`].
///
/// # Errors
/// As [`face_pushes`].
pub fn first_face_pushes<const W: usize>(
    options: &LearnerOptions,
    geometry: &FaceGeometry,
    out: &mut [Action<W>; MAX_FACE_PUSHES],
) -> Result<usize, FaceError> {
    let slots = out.get_mut(..options.actions_in(1).min(MAX_FACE_PUSHES)).unwrap_or(&mut []);
    face_pushes(geometry, &options.cem, slots)
}

impl<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize> Learner<W, T, N, M, I, K> {
    /// Proposes `actions` for the first iteration: they are its first actions, the rest are
    /// drawn uniformly as usual. A later call replaces the proposal; an empty one withdraws it.
    /// Returns how many are proposed.
    ///
    /// # Errors
    /// [`ProposeError`]: once the first iteration's actions are drawn, more actions than it
    /// has, or an entry outside its box.
    pub fn propose(&mut self, actions: &[Action<W>]) -> Result<usize, ProposeError> {
        if self.stopped.is_some() || !self.history.is_empty() || !matches!(self.stage, Stage::Draw { .. }) {
            return Err(ProposeError::Started);
        }
        let limit = self.options.actions_in(1).min(M);
        if actions.len() > limit {
            return Err(ProposeError::TooMany {
                given: actions.len(),
                limit,
            });
        }
        let outside = |(action, a): (usize, &Action<W>)| {
            let (entry, value) = self.options.cem.outside(a)?;
            Some(ProposeError::OutOfBox { action, entry, value })
        };
        if let Some(e) = actions.iter().enumerate().find_map(outside) {
            return Err(e);
        }
        for (slot, a) in self.actions.iter_mut().zip(actions) {
            *slot = *a;
        }
        self.proposed = actions.len();
        Ok(self.proposed)
    }

    /// Proposes the face pushes of `geometry` ([`first_face_pushes`]) for the first iteration,
    /// as [`Learner::propose`]; returns how many.
    ///
    /// # Errors
    /// [`ProposeError::Face`] for a geometry no pushes can be built from (checked first), else
    /// as [`Learner::propose`].
    pub fn propose_face(&mut self, geometry: &FaceGeometry) -> Result<usize, ProposeError> {
        let mut pushes = [Action::<W>::default(); MAX_FACE_PUSHES];
        let n = first_face_pushes(&self.options, geometry, &mut pushes).map_err(ProposeError::Face)?;
        self.propose(pushes.get(..n).unwrap_or(&[]))
    }

    /// Actions proposed for the first iteration ([`Learner::propose`]).
    pub fn proposed(&self) -> usize {
        self.proposed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::SyntheticBatch;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    type L = Learner<3, 50, 16, 20, 20>;

    fn options() -> LearnerOptions {
        let mut o = LearnerOptions {
            iterations: 3,
            actions: 10,
            first_actions: 20,
            keep_best: true,
            ..LearnerOptions::default()
        };
        o.cem.search_lead = true;
        o
    }

    fn push(x: f32) -> Action<3> {
        Action {
            steps: [[x, 0.0, -0.1], [0.05, 0.0, 0.0], [0.0; 3]],
            lead: 0.005,
        }
    }

    #[test]
    fn proposed_actions_are_the_first_iterations_first() {
        let proposal = [push(0.1), push(0.2), push(0.3)];
        let mut l = L::new(options()).unwrap();
        assert_eq!(l.propose(&proposal), Ok(3));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        l.step(&mut SyntheticBatch::<16>::new(3), &mut rng).unwrap();
        let (actions, rewards) = l.last_iteration();
        assert_eq!((actions.len(), rewards.len()), (20, 20));
        assert_eq!(&actions[..3], &proposal, "scored first, unchanged");
        assert!(actions[3..].iter().all(|a| !proposal.contains(a)), "the rest drawn as usual");
        assert_eq!(l.propose(&proposal), Err(ProposeError::Started), "only before the first draw");
    }

    #[test]
    fn an_empty_proposal_changes_nothing() {
        let run = |propose: bool| {
            let mut l = L::new(options()).unwrap();
            if propose {
                l.propose(&[push(0.1)]).unwrap();
                assert_eq!(l.propose(&[]), Ok(0), "withdrawn");
            }
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
            l.run(&mut SyntheticBatch::<16>::new(5), &mut rng).unwrap();
            (l.history().to_vec(), *l.last_best().unwrap())
        };
        assert_eq!(run(true), run(false));
    }

    #[test]
    fn refused_proposals_are_typed_and_change_nothing() {
        let mut l = L::new(options()).unwrap();
        let many = [push(0.1); 21];
        assert_eq!(l.propose(&many), Err(ProposeError::TooMany { given: 21, limit: 20 }));
        let wide = [push(0.1), push(0.6)];
        assert_eq!(
            l.propose(&wide),
            Err(ProposeError::OutOfBox {
                action: 1,
                entry: 0,
                value: 0.6
            })
        );
        let lead = Action { lead: 0.02, ..push(0.1) };
        assert_eq!(
            l.propose(&[lead]),
            Err(ProposeError::OutOfBox {
                action: 0,
                entry: 9,
                value: 0.02
            })
        );
        let nan = Action {
            lead: f32::NAN,
            ..push(0.1)
        };
        assert!(matches!(l.propose(&[nan]), Err(ProposeError::OutOfBox { entry: 9, .. })));
        assert_eq!(l.proposed(), 0);
        let mut stiff_only = L::new(LearnerOptions {
            first_actions: 20,
            ..LearnerOptions::default()
        })
        .unwrap();
        assert!(
            matches!(stiff_only.propose(&[push(0.1)]), Err(ProposeError::OutOfBox { entry: 9, .. })),
            "a lead when none is searched"
        );
        assert_eq!(stiff_only.propose(&[Action::stiff(push(0.1).steps)]), Ok(1));
        assert_eq!(L::BLANK.clone().propose(&[]), Err(ProposeError::Started), "a finished learner");
    }

    #[test]
    fn a_checkpoint_keeps_the_proposal() {
        let mut l = L::new(options()).unwrap();
        l.propose(&[push(0.1), push(0.2)]).unwrap();
        let mut buf = [0u8; L::CHECKPOINT_SIZE];
        l.checkpoint(&mut buf).unwrap();
        let mut restored = L::restore(&buf).unwrap();
        assert_eq!(restored.proposed(), 2);
        let run = |l: &mut L| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
            l.run(&mut SyntheticBatch::<16>::new(9), &mut rng).unwrap();
            (l.history().to_vec(), *l.last_best().unwrap())
        };
        assert_eq!(run(&mut restored), run(&mut l));
    }

    #[test]
    fn face_pushes_are_proposed_as_built_and_a_bad_geometry_changes_nothing() {
        let geometry = FaceGeometry {
            start: [0.0, 0.0, 0.3],
            object: [0.3, 0.0, 0.05],
            half_extent: 0.05,
        };
        let mut built = [Action::<3>::default(); MAX_FACE_PUSHES];
        let n = first_face_pushes(&options(), &geometry, &mut built).unwrap();
        let mut by_hand = L::new(options()).unwrap();
        by_hand.propose(&built[..n]).unwrap();
        let mut l = L::new(options()).unwrap();
        assert_eq!(l.propose_face(&geometry), Ok(n));
        assert_eq!(l.actions, by_hand.actions);
        let under = FaceGeometry {
            object: [0.0, 0.0, 0.05],
            ..geometry
        };
        let mut fresh = L::new(options()).unwrap();
        assert_eq!(fresh.propose_face(&under), Err(ProposeError::Face(FaceError::NoDirection)));
        assert_eq!(fresh.proposed(), 0);
        assert_eq!(L::BLANK.clone().propose_face(&geometry), Err(ProposeError::Started));
    }
}
