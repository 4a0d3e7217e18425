//! The flight side: [`LinkRig`] implements the core's per-trial HAL traits and
//! [`ObjectSelect`] over a link, so [`causal_probe_core::sequential::Sequential`] (or any
//! batch adapter) and the learner run over it unchanged.
//!
//! One round trip per control tick: a command goes out without a reply, and the tick's reply
//! carries the joint state and the object reading that the HAL calls of that tick return.
//! After any link fault the next call first shakes hands again and replays the run's object
//! choices, so a plant that restarted (or missed a frame) is back in the same state and a
//! retried trial gives the same series.

use crate::endpoint::{Endpoint, LinkIoError, LinkStats};
use crate::frame::FrameError;
use crate::protocol::{Reply, Request, Snapshot, Truth, VERSION};
use causal_probe_core::arm::JointAngles;
use causal_probe_core::hal::{self, ControlClock, ErrorKind, JointServos, JointState, ObjectSelect, ObjectSensor, TrialSetup};
use causal_probe_core::series::Sample;
use embedded_io::{Read, Write};

/// Late replies dropped while waiting for one reply before giving up.
const MAX_STALE: usize = 8;
/// Distinct runs of equal draws remembered for a replay (a run draws one count per iteration
/// and one for its held-out evaluation: two runs of equal counts).
pub const DRAW_RUNS: usize = 8;

/// Why a link call failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkError<E> {
    /// The stream failed (no reply before its read timeout shows as its `TimedOut` kind).
    Io(E),
    /// The stream ended (the plant closed it or died).
    Closed,
    /// A reply was malformed or corrupted.
    Frame(FrameError),
    /// Only late replies (other sequence numbers) came.
    Stale,
    /// The plant saw requests missing.
    Gap {
        /// Sequence number it expected.
        expected: u16,
        /// The one it got.
        got: u16,
    },
    /// The plant answered with a reply that does not fit the request.
    Unexpected,
    /// The plant speaks another protocol version.
    Version {
        /// Ours.
        ours: u16,
        /// The plant's.
        theirs: u16,
    },
    /// The plant simulates another setup than this flight side expects.
    Setup {
        /// Ours.
        ours: u32,
        /// The plant's.
        theirs: u32,
    },
    /// The plant could not serve the request (its own error kind).
    Plant(ErrorKind),
    /// More distinct draws than a replay can remember ([`DRAW_RUNS`]), or a request out of
    /// order (state read before a trial started).
    Capacity,
}

impl<E: embedded_io::Error> hal::Error for LinkError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Io(e) if e.kind() == embedded_io::ErrorKind::TimedOut => ErrorKind::Timeout,
            Self::Io(_) | Self::Closed | Self::Frame(_) | Self::Stale | Self::Gap { .. } | Self::Unexpected => ErrorKind::Other,
            Self::Version { .. } | Self::Setup { .. } | Self::Capacity => ErrorKind::InvalidConfig,
            Self::Plant(k) => *k,
        }
    }
}

impl<E> From<LinkIoError<E>> for LinkError<E> {
    fn from(e: LinkIoError<E>) -> Self {
        match e {
            LinkIoError::Io(e) => Self::Io(e),
            LinkIoError::Closed => Self::Closed,
            LinkIoError::Frame(f) => Self::Frame(f),
        }
    }
}

/// What the plant said in the handshake.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlantInfo {
    /// Its control rate (Hz).
    pub tick_hz: u16,
    /// True when it paces ticks in real time.
    pub realtime: bool,
}

/// The flight side of a link, as a rig.
#[derive(Clone, Debug)]
pub struct LinkRig<L> {
    ep: Endpoint<L>,
    setup: u32,
    seq: u16,
    synced: bool,
    info: Option<PlantInfo>,
    seed: Option<u64>,
    draws: [(u16, u32); DRAW_RUNS],
    draw_runs: usize,
    presented: Option<u16>,
    truth: Option<Truth>,
    state: Option<Snapshot>,
    pacer: Option<Pacer>,
    paced: Option<f32>,
    first_tick: bool,
}

/// A flight computer's own control clock: waits for the next control period's start (a
/// hardware timer's deadline) and returns the period just measured (s); `true` for a trial's
/// first tick, whose period is measured from the trial's start. A rig with one paces its ticks
/// in real time and reports the period it measured, not the plant's.
pub type Pacer = fn(bool) -> Option<f32>;

impl<L: Read + Write> LinkRig<L> {
    /// The flight side over `io`, expecting a plant of `setup` (0: any); the handshake
    /// happens at the first call.
    pub fn new(io: L, setup: u32) -> Self {
        Self {
            ep: Endpoint::new(io),
            setup,
            seq: 0,
            synced: false,
            info: None,
            seed: None,
            draws: [(0, 0); DRAW_RUNS],
            draw_runs: 0,
            presented: None,
            truth: None,
            state: None,
            pacer: None,
            paced: None,
            first_tick: false,
        }
    }

    /// Paces every tick by `pacer` before it is requested (real-time mode on a flight
    /// computer); without one the rig is lock-stepped to the plant.
    pub fn set_pacer(&mut self, pacer: Pacer) {
        self.pacer = Some(pacer);
    }

    /// Counts of the link's traffic and faults.
    pub fn stats(&self) -> &LinkStats {
        &self.ep.stats
    }

    /// The stream.
    pub fn io(&mut self) -> &mut L {
        self.ep.io()
    }

    /// The plant's handshake answer, once connected.
    pub fn plant(&self) -> Option<PlantInfo> {
        self.info
    }

    /// The truth of the object presented last, when the plant is simulated.
    pub fn truth(&self) -> Option<Truth> {
        self.truth
    }

    /// Shakes hands now (otherwise the first call does).
    ///
    /// # Errors
    /// A link error, [`LinkError::Version`] for a plant of another version.
    pub fn connect(&mut self) -> Result<PlantInfo, LinkError<L::Error>> {
        self.synced = false;
        self.sync()?;
        self.info.ok_or(LinkError::Unexpected)
    }

    /// Starts a run: the plant reseeds its choice of objects (a simulated plant) and the
    /// replay log starts empty.
    ///
    /// # Errors
    /// A link error.
    pub fn begin(&mut self, seed: u64) -> Result<(), LinkError<L::Error>> {
        self.ensure_synced()?;
        self.seed = Some(seed);
        (self.draw_runs, self.presented, self.truth, self.state) = (0, None, None, None);
        match self.exchange(Request::Begin { seed })? {
            Reply::Begun => Ok(()),
            _ => Err(self.unexpected()),
        }
    }

    /// The run's object draws so far, as the replay after a handshake repeats them: (count,
    /// times) pairs and how many are in use. Kept with a checkpoint, they let a flight
    /// computer that restarted put the plant back where it was ([`LinkRig::resume`]).
    pub fn draw_log(&self) -> ([(u16, u32); DRAW_RUNS], usize) {
        (self.draws, self.draw_runs)
    }

    /// Continues the run of `seed` after a restart of this side: the next call shakes hands
    /// and replays `draws` (from [`LinkRig::draw_log`]); no object is presented.
    ///
    /// # Errors
    /// [`LinkError::Capacity`] when `runs` exceeds [`DRAW_RUNS`].
    pub fn resume(&mut self, seed: u64, draws: [(u16, u32); DRAW_RUNS], runs: usize) -> Result<(), LinkError<L::Error>> {
        if runs > DRAW_RUNS {
            return Err(LinkError::Capacity);
        }
        self.seed = Some(seed);
        (self.draws, self.draw_runs) = (draws, runs);
        (self.presented, self.truth, self.state, self.synced) = (None, None, None, false);
        Ok(())
    }

    fn next_seq(&mut self) -> u16 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    /// Sends `req` and waits for its reply, dropping late replies to earlier requests; any
    /// link fault marks the link for a new handshake.
    fn exchange(&mut self, req: Request) -> Result<Reply, LinkError<L::Error>> {
        let seq = self.next_seq();
        let result = self.exchange_seq(seq, req);
        if let Err(e) = &result {
            if !matches!(e, LinkError::Plant(_)) {
                self.synced = false;
            }
            if hal::Error::kind(e) == ErrorKind::Timeout {
                self.ep.stats.timeouts = self.ep.stats.timeouts.saturating_add(1);
            }
        }
        result
    }

    fn exchange_seq(&mut self, seq: u16, req: Request) -> Result<Reply, LinkError<L::Error>> {
        self.ep.send(seq, &req)?;
        for _ in 0..MAX_STALE {
            let (got, reply) = self.ep.recv::<Reply>()?;
            if got != seq {
                self.ep.stats.stale = self.ep.stats.stale.saturating_add(1);
                continue;
            }
            return match reply {
                Reply::Refused(k) => Err(LinkError::Plant(k.into())),
                Reply::Gap { expected, got } => {
                    self.ep.stats.gaps = self.ep.stats.gaps.saturating_add(1);
                    Err(LinkError::Gap { expected, got })
                }
                r => Ok(r),
            };
        }
        Err(LinkError::Stale)
    }

    fn unexpected(&mut self) -> LinkError<L::Error> {
        self.synced = false;
        LinkError::Unexpected
    }

    fn ensure_synced(&mut self) -> Result<(), LinkError<L::Error>> {
        if self.synced { Ok(()) } else { self.sync() }
    }

    /// Handshake, then the replay of this run's object choices and the presented object.
    fn sync(&mut self) -> Result<(), LinkError<L::Error>> {
        if self.info.is_some() {
            self.ep.stats.resyncs = self.ep.stats.resyncs.saturating_add(1);
        }
        self.ep.discard_input();
        let ours = self.setup;
        match self.exchange(Request::Hello {
            version: VERSION,
            setup: ours,
        })? {
            Reply::Hello { version, .. } if version != VERSION => {
                return Err(LinkError::Version {
                    ours: VERSION,
                    theirs: version,
                });
            }
            Reply::Hello { setup, .. } if ours != 0 && setup != 0 && setup != ours => {
                return Err(LinkError::Setup { ours, theirs: setup });
            }
            Reply::Hello { tick_hz, realtime, .. } => self.info = Some(PlantInfo { tick_hz, realtime }),
            _ => return Err(self.unexpected()),
        }
        if let Some(seed) = self.seed {
            if self.exchange(Request::Begin { seed })? != Reply::Begun {
                return Err(LinkError::Unexpected);
            }
        }
        for k in 0..self.draw_runs.min(DRAW_RUNS) {
            let (count, times) = self.draws.get(k).copied().unwrap_or((0, 0));
            for _ in 0..times {
                if !matches!(self.exchange(Request::Draw { count })?, Reply::Drawn { .. }) {
                    return Err(LinkError::Unexpected);
                }
            }
        }
        if let Some(index) = self.presented {
            if !matches!(self.exchange(Request::Present { index })?, Reply::Presented { .. }) {
                return Err(LinkError::Unexpected);
            }
        }
        self.synced = true;
        Ok(())
    }

    /// Remembers a draw of `count` objects for a replay.
    fn log_draw(&mut self, count: u16) -> Result<(), LinkError<L::Error>> {
        let last = self.draw_runs.checked_sub(1).and_then(|i| self.draws.get_mut(i));
        match last {
            Some((c, times)) if *c == count => *times = times.saturating_add(1),
            _ => {
                *self.draws.get_mut(self.draw_runs).ok_or(LinkError::Capacity)? = (count, 1);
                self.draw_runs = self.draw_runs.saturating_add(1);
            }
        }
        Ok(())
    }

    /// Sends a request that the replay after a handshake makes safe to repeat (a draw or a
    /// presentation): after a link fault, once more.
    fn idempotent(&mut self, req: Request) -> Result<Reply, LinkError<L::Error>> {
        self.ensure_synced()?;
        match self.exchange(req) {
            Err(e) if hal::Error::kind(&e) != ErrorKind::InvalidConfig && !matches!(e, LinkError::Plant(_)) => {
                self.sync()?;
                self.exchange(req)
            }
            r => r,
        }
    }

    fn snapshot(&self) -> Result<&Snapshot, LinkError<L::Error>> {
        self.state.as_ref().ok_or(LinkError::Capacity)
    }

    fn stepped(&mut self, req: Request) -> Result<(), LinkError<L::Error>> {
        self.ensure_synced()?;
        self.state = None;
        match self.exchange(req)? {
            Reply::State(s) => {
                self.state = Some(s);
                Ok(())
            }
            _ => Err(self.unexpected()),
        }
    }
}

impl<L: Read + Write> hal::ErrorType for LinkRig<L> {
    type Error = LinkError<L::Error>;
}

impl<L: Read + Write> ObjectSelect for LinkRig<L> {
    fn select(&mut self, count: usize) -> Result<(), Self::Error> {
        let count = u16::try_from(count).map_err(|_| LinkError::Plant(ErrorKind::OutOfRange))?;
        self.presented = None;
        let reply = self.idempotent(Request::Draw { count })?;
        match reply {
            Reply::Drawn { .. } => self.log_draw(count),
            _ => Err(self.unexpected()),
        }
    }

    fn present(&mut self, index: usize) -> Result<Option<u8>, Self::Error> {
        let index = u16::try_from(index).map_err(|_| LinkError::Plant(ErrorKind::InvalidConfig))?;
        match self.idempotent(Request::Present { index })? {
            Reply::Presented { class, truth } => {
                (self.presented, self.truth) = (Some(index), truth);
                Ok(class)
            }
            _ => Err(self.unexpected()),
        }
    }
}

impl<L: Read + Write> TrialSetup for LinkRig<L> {
    fn start_trial(&mut self, arm_angles: &JointAngles) -> Result<(), Self::Error> {
        self.first_tick = true;
        self.stepped(Request::StartTrial { angles: *arm_angles })
    }
}

impl<L: Read + Write> JointServos for LinkRig<L> {
    fn joint_state(&mut self) -> Result<JointState, Self::Error> {
        match self.snapshot()?.joints {
            Ok((angles, rates)) => Ok(JointState { angles, rates }),
            Err(k) => Err(LinkError::Plant(k.into())),
        }
    }

    fn command_angles(&mut self, angles: &JointAngles) -> Result<(), Self::Error> {
        self.ensure_synced()?;
        let seq = self.next_seq();
        let sent = self.ep.send(seq, &Request::Command { angles: *angles });
        if sent.is_err() {
            self.synced = false;
        }
        Ok(sent?)
    }
}

impl<L: Read + Write> ControlClock for LinkRig<L> {
    fn wait_tick(&mut self) -> Result<(), Self::Error> {
        if let Some(pace) = self.pacer {
            self.paced = pace(self.first_tick);
        }
        self.first_tick = false;
        self.stepped(Request::Tick)
    }

    // Exact to the microsecond below 16.7 s: far beyond any period the monitor accepts.
    #[allow(clippy::cast_precision_loss)]
    fn last_period(&mut self) -> Option<f32> {
        if self.pacer.is_some() {
            return self.paced;
        }
        self.state.and_then(|s| s.period_us).map(|us| us as f32 * 1e-6)
    }
}

impl<L: Read + Write> ObjectSensor for LinkRig<L> {
    fn object_position(&mut self) -> Result<Sample, Self::Error> {
        match self.snapshot()?.object {
            Ok(p) => Ok(p),
            Err(k) => Err(LinkError::Plant(k.into())),
        }
    }
}
