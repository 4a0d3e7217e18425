//! The flight side against an in-memory plant: a kinematic shelf served by the dispatcher,
//! with replies that can be dropped or corrupted and a plant that can "restart".

use crate::frame::{self, FrameBuffer, MAX_FRAME};
use crate::plant::Event;
use crate::plant::{Dispatcher, Plant};
use crate::protocol::{Reply, Request, Snapshot, Truth, VERSION};
use crate::rig::{LinkError, LinkRig};
use causal_probe_core::arm::ArmModel;
use causal_probe_core::batch::{Environments, TrialOutcome, TrialStatus};
use causal_probe_core::hal::{self, ControlClock, ErrorKind, JointServos, ObjectSensor, TrialSetup};
use causal_probe_core::learner::{Learner, LearnerOptions};
use causal_probe_core::sequential::Sequential;
use causal_probe_core::series::Series;
use causal_probe_core::testing::KinematicRig;
use causal_probe_core::trajectory::{Action, TrialPlan};
use causal_probe_core::trial::{ExecOptions, Executor};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// A kinematic arm and a shelf: object i sits 2 cm farther for class 1.
#[derive(Default)]
struct Shelf {
    rig: KinematicRig,
    chosen: u16,
    seed: u64,
    draws: u32,
}

impl Shelf {
    fn snapshot(&mut self) -> Snapshot {
        let j = self.rig.joint_state().unwrap_or_default();
        Snapshot {
            joints: Ok((j.angles, j.rates)),
            object: Ok(self.rig.object_position().unwrap_or_default()),
            period_us: None,
        }
    }
}

impl Plant for Shelf {
    fn clock(&self) -> (u16, bool) {
        (240, false)
    }
    fn begin(&mut self, seed: u64) {
        (self.seed, self.draws) = (seed, 0);
    }
    fn draw(&mut self, count: u16) -> Result<(), ErrorKind> {
        if count > 16 {
            return Err(ErrorKind::OutOfRange);
        }
        self.chosen = count;
        self.draws += 1;
        Ok(())
    }
    fn present(&mut self, index: u16) -> Result<(Option<u8>, Option<Truth>), ErrorKind> {
        if index >= self.chosen {
            return Err(ErrorKind::InvalidConfig);
        }
        let class = u8::from(index % 2 == 1);
        self.rig.object = [1.4 + 0.02 * f32::from(class), 0.0, 0.125];
        let noise_seed = self.seed ^ u64::from(self.draws);
        Ok((
            Some(class),
            Some(Truth {
                factor: f64::from(class),
                noise_seed,
            }),
        ))
    }
    fn start_trial(&mut self, angles: [f32; 3]) -> Result<Snapshot, ErrorKind> {
        self.rig.start_trial(&angles).unwrap_or(());
        Ok(self.snapshot())
    }
    fn command(&mut self, angles: [f32; 3]) -> Result<(), ErrorKind> {
        self.rig.command_angles(&angles).unwrap_or(());
        Ok(())
    }
    fn tick(&mut self) -> Result<Snapshot, ErrorKind> {
        self.rig.wait_tick().unwrap_or(());
        Ok(self.snapshot())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Timeout;
impl embedded_io::Error for Timeout {
    fn kind(&self) -> embedded_io::ErrorKind {
        embedded_io::ErrorKind::TimedOut
    }
}
impl core::fmt::Display for Timeout {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("timed out")
    }
}
impl core::error::Error for Timeout {}

/// The wire and the plant in one: frames written are served at once; `drop_reply` and
/// `corrupt_reply` name reply numbers (from 1) to lose or damage, `restart_at` one at which
/// the plant loses its state.
struct Loopback {
    plant: Shelf,
    dispatcher: Dispatcher,
    rx: FrameBuffer,
    out: [u8; 4096],
    out_len: usize,
    replies: u32,
    drop_reply: u32,
    corrupt_reply: u32,
    restart_at: u32,
    version_shift: u16,
}

impl Loopback {
    fn new() -> Self {
        Self {
            plant: Shelf::default(),
            dispatcher: Dispatcher::default(),
            rx: FrameBuffer::default(),
            out: [0; 4096],
            out_len: 0,
            replies: 0,
            drop_reply: 0,
            corrupt_reply: 0,
            restart_at: 0,
            version_shift: 0,
        }
    }

    fn serve(&mut self, f: &mut [u8]) {
        let (seq, req): (u16, Request) = frame::decode(f).unwrap();
        let (reply, _) = self.dispatcher.handle(&mut self.plant, seq, req);
        let Some(mut reply) = reply else { return };
        if let Reply::Hello { version, .. } = &mut reply {
            *version += self.version_shift;
        }
        self.replies += 1;
        if self.replies == self.restart_at {
            (self.plant, self.dispatcher) = (Shelf::default(), Dispatcher::default());
            return;
        }
        if self.replies == self.drop_reply {
            return;
        }
        let mut g = [0u8; MAX_FRAME];
        let n = frame::encode(seq, &reply, &mut g).unwrap();
        if self.replies == self.corrupt_reply {
            g[1] ^= 0x10;
        }
        self.out[self.out_len..self.out_len + n].copy_from_slice(&g[..n]);
        self.out_len += n;
    }
}

impl embedded_io::ErrorType for Loopback {
    type Error = Timeout;
}
impl embedded_io::Write for Loopback {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Timeout> {
        self.rx.space()[..buf.len()].copy_from_slice(buf);
        self.rx.filled(buf.len());
        let mut f = [0u8; MAX_FRAME];
        while let Ok(Some(n)) = self.rx.take(&mut f) {
            self.serve(&mut f[..n]);
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Timeout> {
        Ok(())
    }
}
impl embedded_io::Read for Loopback {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Timeout> {
        if self.out_len == 0 {
            return Err(Timeout);
        }
        let n = buf.len().min(self.out_len);
        buf[..n].copy_from_slice(&self.out[..n]);
        self.out.copy_within(n..self.out_len, 0);
        self.out_len -= n;
        Ok(n)
    }
}

fn exec() -> Executor {
    Executor::new::<3, 50>(ArmModel::default(), TrialPlan::default(), ExecOptions::default()).unwrap()
}

const PUSH: Action<3> = Action::stiff([[0.0, 0.1, 0.0]; 3]);

/// Runs PUSH in 4 objects over `link` (and on a kinematic shelf directly, for comparison).
fn batch(
    link: Loopback,
) -> (
    Sequential<LinkRig<Loopback>, Xoshiro256PlusPlus>,
    [Series<50>; 4],
    [TrialOutcome; 4],
) {
    let mut seq = Sequential::new(LinkRig::new(link, 0), exec(), Xoshiro256PlusPlus::seed_from_u64(1));
    seq.rig().begin(9).unwrap();
    seq.draw(4).unwrap();
    let (mut s, mut c, mut o) = ([Series::<50>::new(); 4], [None; 4], [TrialOutcome::default(); 4]);
    seq.run(&PUSH, &mut s, &mut c, &mut o).unwrap();
    assert_eq!(c, [Some(0), Some(1), Some(0), Some(1)]);
    (seq, s, o)
}

#[test]
fn the_link_gives_the_series_of_the_rig_itself() {
    let (seq, s, o) = batch(Loopback::new());
    assert!(o.iter().all(|o| o.status == TrialStatus::Ok && o.faults.retries == 0));
    let mut direct = Sequential::new(DirectShelf(Shelf::default()), exec(), Xoshiro256PlusPlus::seed_from_u64(1));
    direct.draw(4).unwrap();
    let (mut d, mut c, mut od) = ([Series::<50>::new(); 4], [None; 4], [TrialOutcome::default(); 4]);
    direct.run(&PUSH, &mut d, &mut c, &mut od).unwrap();
    assert_eq!(s, d, "bit for bit");
    let stats = *seq.into_rig().stats();
    assert_eq!((stats.corrupt, stats.timeouts, stats.resyncs), (0, 0, 0));
    // One reply per tick, a command frame beside it: 2 frames up, 1 down.
    assert!(
        stats.frames_out > 2 * 4 * 50 && stats.frames_in * 2 <= stats.frames_out + 40,
        "{stats:?}"
    );
}

#[test]
fn a_lost_or_corrupted_reply_costs_one_attempt_and_nothing_else() {
    let (_, clean, _) = batch(Loopback::new());
    for (drop, corrupt, restart) in [(40, 0, 0), (0, 40, 0), (0, 0, 40), (0, 0, 3), (0, 0, 5), (4, 0, 0)] {
        let mut link = Loopback::new();
        (link.drop_reply, link.corrupt_reply, link.restart_at) = (drop, corrupt, restart);
        let (seq, s, o) = batch(link);
        assert_eq!(
            s, clean,
            "drop {drop} corrupt {corrupt} restart {restart}: the retried trial gives the same series"
        );
        let retries: u32 = o.iter().map(|o| o.faults.retries).sum();
        let stats = *seq.into_rig().stats();
        // A lost draw or presentation (replies 3 and 4) is repeated by the link itself.
        let expected = u32::from(!(restart == 3 || drop == 4));
        assert_eq!(retries, expected, "{o:?}");
        assert!(stats.resyncs >= 1, "{stats:?}");
        assert_eq!(stats.corrupt, u64::from(corrupt > 0));
    }
}

#[test]
fn a_plant_of_another_version_is_a_configuration_error() {
    let mut link = Loopback::new();
    link.version_shift = 1;
    let mut rig = LinkRig::new(link, 0);
    let e = rig.connect().unwrap_err();
    assert!(matches!(e, LinkError::Version { .. }), "{e:?}");
    assert_eq!(hal::Error::kind(&e), ErrorKind::InvalidConfig);
    // and a plant refuses the requests of a flight side of another version
    let (mut d, mut p) = (Dispatcher::default(), Shelf::default());
    assert_eq!(
        d.handle(
            &mut p,
            1,
            Request::Hello {
                version: VERSION + 1,
                setup: 0
            }
        )
        .1,
        Event::Version(VERSION + 1)
    );
    let (reply, event) = d.handle(&mut p, 2, Request::Begin { seed: 1 });
    assert_eq!(reply, Some(Reply::Refused(ErrorKind::InvalidConfig.into())));
    assert_eq!(event, Event::Refused(ErrorKind::InvalidConfig));
}

#[test]
fn the_learner_runs_over_the_link() {
    let mut seq = Sequential::new(LinkRig::new(Loopback::new(), 0), exec(), Xoshiro256PlusPlus::seed_from_u64(2));
    let options = LearnerOptions {
        iterations: 2,
        actions: 3,
        environments: 4,
        ..LearnerOptions::default()
    };
    let mut l = Learner::<3, 50, 4, 3, 2>::new(options).unwrap();
    l.run(&mut seq, &mut Xoshiro256PlusPlus::seed_from_u64(3)).unwrap();
    assert_eq!(l.last_best().unwrap().score.f1, Some(1.0));
    let mut rig = seq.into_rig();
    assert_eq!(rig.io().plant.draws, 2);
    assert!(rig.wait_tick().is_ok() || rig.object_position().is_ok());
}

/// The same shelf without a link.
struct DirectShelf(Shelf);
impl hal::ErrorType for DirectShelf {
    type Error = ErrorKind;
}
impl hal::ObjectSelect for DirectShelf {
    fn select(&mut self, count: usize) -> Result<(), ErrorKind> {
        self.0.draw(count as u16)
    }
    fn present(&mut self, index: usize) -> Result<Option<u8>, ErrorKind> {
        self.0.present(index as u16).map(|(c, _)| c)
    }
}
impl TrialSetup for DirectShelf {
    fn start_trial(&mut self, a: &[f32; 3]) -> Result<(), ErrorKind> {
        self.0.start_trial(*a).map(|_| ())
    }
}
impl JointServos for DirectShelf {
    fn joint_state(&mut self) -> Result<hal::JointState, ErrorKind> {
        Ok(self.0.rig.joint_state().unwrap_or_default())
    }
    fn command_angles(&mut self, a: &[f32; 3]) -> Result<(), ErrorKind> {
        self.0.command(*a)
    }
}
impl ControlClock for DirectShelf {
    fn wait_tick(&mut self) -> Result<(), ErrorKind> {
        self.0.tick().map(|_| ())
    }
}
impl ObjectSensor for DirectShelf {
    fn object_position(&mut self) -> Result<[f32; 3], ErrorKind> {
        Ok(self.0.rig.object)
    }
}

#[test]
fn the_flight_side_fits_its_ram_budget() {
    // docs/hil.md: the flight side's RAM beside its stream (frame buffers, replay log, state).
    let own = core::mem::size_of::<LinkRig<Loopback>>() - core::mem::size_of::<Loopback>();
    assert!(own <= 448, "LinkRig holds {own} bytes besides its stream");
    assert_eq!(
        core::mem::size_of::<crate::frame::FrameBuffer>(),
        2 * MAX_FRAME + 2 * core::mem::size_of::<usize>()
    );
}

#[test]
fn regression_a_duplicated_draw_request_is_answered_again_not_served_again() {
    let (mut d, mut p) = (Dispatcher::default(), Shelf::default());
    let hello = d.handle(
        &mut p,
        1,
        Request::Hello {
            version: VERSION,
            setup: 0,
        },
    );
    assert_eq!(hello.1, Event::Hello);
    assert_eq!(d.handle(&mut p, 2, Request::Begin { seed: 4 }).1, Event::Served);
    let first = d.handle(&mut p, 3, Request::Draw { count: 4 });
    assert_eq!(first.1, Event::Served);
    let chosen = p.chosen;
    let again = d.handle(&mut p, 3, Request::Draw { count: 4 });
    assert_eq!(again, (first.0, Event::Duplicate), "the same reply, and no second draw");
    assert_eq!((p.draws, p.chosen), (1, chosen));
    // A duplicated command is not applied twice either, and the next request is no gap.
    assert_eq!(d.handle(&mut p, 4, Request::Command { angles: [0.1; 3] }), (None, Event::Served));
    assert_eq!(d.handle(&mut p, 4, Request::Command { angles: [0.1; 3] }), (None, Event::Duplicate));
    assert_eq!(d.handle(&mut p, 5, Request::Present { index: 0 }).1, Event::Served);
}

static PACED: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);

/// A board clock that is never late: one period of the default plan (240 Hz) each tick.
fn on_time(first: bool) -> Option<f32> {
    PACED.fetch_add(1, core::sync::atomic::Ordering::Relaxed);
    FIRSTS.fetch_add(u32::from(first), core::sync::atomic::Ordering::Relaxed);
    Some(1.0 / 240.0)
}

static FIRSTS: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);

/// A board clock whose every period overran threefold.
fn late(_: bool) -> Option<f32> {
    Some(3.0 / 240.0)
}

#[test]
fn a_paced_rig_waits_on_its_own_clock_each_tick_and_reports_its_period() {
    let (_, clean, _) = batch(Loopback::new());
    let mut seq = Sequential::new(LinkRig::new(Loopback::new(), 0), exec(), Xoshiro256PlusPlus::seed_from_u64(1));
    seq.rig().set_pacer(on_time);
    seq.rig().begin(9).unwrap();
    seq.draw(4).unwrap();
    let (mut s, mut c, mut o) = ([Series::<50>::new(); 4], [None; 4], [TrialOutcome::default(); 4]);
    seq.run(&PUSH, &mut s, &mut c, &mut o).unwrap();
    assert_eq!(s, clean, "paced on time: the series of the lock-stepped rig");
    let ticks = 4 * exec().ticks();
    assert_eq!(PACED.load(core::sync::atomic::Ordering::Relaxed), ticks, "one wait per tick");
    assert_eq!(FIRSTS.load(core::sync::atomic::Ordering::Relaxed), 4, "one first tick per trial");
    // The monitor reads the board's period, not the plant's: an overrun fails the trial.
    seq.rig().set_pacer(late);
    seq.run(&PUSH, &mut s, &mut c, &mut o).unwrap();
    assert!(o.iter().all(|o| o.status != TrialStatus::Ok), "{o:?}");
}
