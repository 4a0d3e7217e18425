//! The simulated plant of a HIL link: one rover (the same rapier world as `run`) served over a
//! socket, lock-stepped (one physics step per tick message) or paced in real time; objects
//! are drawn exactly as the in-process bench draws them, from the seed of `Begin`.

use super::faults::LinkFaults;
use super::pacer::Pacer;
use super::record::{Dir, LinkRecorder, reply_name, request_name};
use super::transport::{Accepted, Stream};
use crate::bench::{Environment, SimBench};
use crate::scenario::RunConfig;
use crate::world::{ArmAsset, SimError, World, WorldSpec};
use causal_probe_core::batch::Environments;
use causal_probe_core::hal::{self, ControlClock, ErrorKind, JointServos, ObjectSensor, TrialSetup};
use causal_probe_link::plant::{Dispatcher, Event, Plant};
use causal_probe_link::protocol::{Reply, Request, Snapshot, Truth, WireKind};
use causal_probe_link::{Endpoint, LinkIoError, LinkStats, frame};
use std::cell::RefCell;
use std::sync::Arc;
use std::time::Instant;

/// One simulated rover behind a link.
pub struct SimPlant {
    config: RunConfig,
    asset: Arc<ArmAsset>,
    spec: WorldSpec,
    bench: Option<SimBench>,
    presented: Option<Environment>,
    world: Option<World>,
    pacer: Option<Pacer>,
    setup: u32,
    /// Trials started.
    pub trials: u64,
}

impl SimPlant {
    /// A plant for `config`; `realtime` paces ticks at the plan's rate.
    pub fn new(config: RunConfig, asset: Arc<ArmAsset>, realtime: bool) -> Self {
        let pacer = realtime.then(|| Pacer::new(f64::from(config.plan().dt)));
        let spec = WorldSpec {
            asset: Arc::clone(&asset),
            scenario: Arc::new(config.clone()),
        };
        Self {
            setup: super::setup_id(&config),
            config,
            asset,
            spec,
            bench: None,
            presented: None,
            world: None,
            pacer,
            trials: 0,
        }
    }

    /// The real-time pacer, when pacing.
    pub fn pacer(&self) -> Option<&Pacer> {
        self.pacer.as_ref()
    }

    fn world(&mut self) -> Result<&mut World, ErrorKind> {
        self.world.as_mut().ok_or_else(|| refuse("no trial started"))
    }

    fn snapshot(world: &mut World, period_us: Option<u32>) -> Snapshot {
        let kind = |e: SimError| WireKind::from(hal::Error::kind(&e));
        Snapshot {
            joints: world.joint_state().map(|j| (j.angles, j.rates)).map_err(kind),
            object: world.object_position().map_err(kind),
            period_us,
        }
    }
}

/// Logs a refused request and returns its kind.
fn refuse(why: &str) -> ErrorKind {
    eprintln!("plant: refused: {why}");
    ErrorKind::InvalidConfig
}

/// Logs a simulation error and returns its kind.
fn sim_error(e: &SimError) -> ErrorKind {
    let kind = hal::Error::kind(e);
    eprintln!("plant: {e} ({kind})");
    kind
}

impl Plant for SimPlant {
    fn clock(&self) -> (u16, bool) {
        let hz = (1.0 / self.config.plan().dt).round() as u16;
        (hz, self.pacer.is_some())
    }

    fn setup(&self) -> u32 {
        self.setup
    }

    fn begin(&mut self, seed: u64) {
        self.bench = SimBench::with_asset(&self.config, Arc::clone(&self.asset), seed)
            .map_err(|e| eprintln!("plant: begin: {e}"))
            .ok();
        (self.presented, self.world) = (None, None);
    }

    fn draw(&mut self, count: u16) -> Result<(), ErrorKind> {
        let bench = self.bench.as_mut().ok_or_else(|| refuse("draw before begin"))?;
        self.presented = None;
        bench.draw(usize::from(count)).map_err(|e| {
            eprintln!("plant: draw {count}: {e}");
            hal::Error::kind(&e)
        })
    }

    fn present(&mut self, index: u16) -> Result<(Option<u8>, Option<Truth>), ErrorKind> {
        let bench = self.bench.as_ref().ok_or_else(|| refuse("present before begin"))?;
        let env = *bench
            .environments()
            .get(usize::from(index))
            .ok_or_else(|| refuse(&format!("object {index} was not drawn")))?;
        self.presented = Some(env);
        let truth = Truth {
            factor: env.factor,
            noise_seed: env.seed,
        };
        Ok((Some(env.class), Some(truth)))
    }

    fn start_trial(&mut self, angles: [f32; 3]) -> Result<Snapshot, ErrorKind> {
        let env = self.presented.ok_or_else(|| refuse("trial before an object was presented"))?;
        let mut world = World::new(self.spec.clone(), env.params);
        world.start_trial(&angles).map_err(|e| sim_error(&e))?;
        self.trials += 1;
        if let Some(p) = &mut self.pacer {
            p.start();
        }
        let snap = Self::snapshot(&mut world, None);
        self.world = Some(world);
        Ok(snap)
    }

    fn command(&mut self, angles: [f32; 3]) -> Result<(), ErrorKind> {
        if !angles.iter().all(|a| a.is_finite()) {
            return Err(ErrorKind::NonFinite);
        }
        // A hold commanded after a fault, before the next trial, has no arm to move yet.
        match self.world.as_mut() {
            Some(w) => w.command_angles(&angles).map_err(|e| sim_error(&e)),
            None => Ok(()),
        }
    }

    fn tick(&mut self) -> Result<Snapshot, ErrorKind> {
        let period = self.pacer.as_mut().map(Pacer::wait);
        let world = self.world()?;
        world.wait_tick().map_err(|e| sim_error(&e))?;
        Ok(Self::snapshot(world, period))
    }
}

/// Serves one connection until the flight side closes it; returns the link's counts. I/O
/// errors end the connection and are logged; a plant exit injected by `faults`
/// (`exit_after`) ends the process. With a `recorder`, every frame and every logged line is
/// recorded too.
pub fn serve_connection(
    stream: Stream,
    plant: &mut SimPlant,
    faults: &mut LinkFaults,
    started: Instant,
    recorder: Option<&mut LinkRecorder>,
) -> LinkStats {
    let mut ep = Endpoint::new(Accepted(stream));
    let mut dispatcher = Dispatcher::default();
    let rec = RefCell::new(recorder);
    let log = |warning: bool, what: &str| {
        eprintln!("plant: [{:.3} s] {what}", started.elapsed().as_secs_f64());
        if let Some(r) = rec.borrow_mut().as_mut() {
            r.event(warning, what);
        }
    };
    loop {
        let before = ep.stats.bytes_in;
        let (seq, req) = match ep.recv::<Request>() {
            Ok(m) => m,
            Err(LinkIoError::Frame(e)) => {
                log(true, &format!("dropped a bad frame: {e:?}"));
                continue;
            }
            Err(LinkIoError::Closed) => return ep.stats,
            Err(LinkIoError::Io(e)) if matches!(e.0.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                log(true, "the flight side sent nothing within the idle timeout: connection dropped");
                return ep.stats;
            }
            Err(LinkIoError::Io(e)) => {
                log(true, &format!("connection failed: {e}"));
                return ep.stats;
            }
        };
        if let Some(r) = rec.borrow_mut().as_mut() {
            r.frame(Dir::In, seq, ep.stats.bytes_in - before, request_name(&req));
        }
        if faults.drop_request() {
            log(true, &format!("injected: dropped request {seq} ({req:?})"));
            continue;
        }
        let (reply, event) = dispatcher.handle(plant, seq, req);
        log_event(&log, seq, &event, &mut ep.stats, plant.setup);
        if let Some(reply) = reply {
            send(&mut ep, seq, &reply, faults, &log, &rec);
        }
    }
}

fn log_event(log: &impl Fn(bool, &str), seq: u16, event: &Event, stats: &mut LinkStats, plant_setup: u32) {
    match event {
        Event::Served => {}
        Event::Hello => {
            stats.resyncs += 1;
            log(false, &format!("handshake (seq {seq})"));
        }
        Event::Version(v) => log(
            true,
            &format!(
                "refused a flight side of protocol version {v} (this plant speaks {})",
                causal_probe_link::VERSION
            ),
        ),
        Event::Gap { expected, got } => {
            stats.gaps += 1;
            log(true, &format!("sequence gap: expected {expected}, got {got}"));
        }
        Event::Setup(theirs) => log(
            true,
            &format!("refused a flight side expecting setup {theirs:08x}: this plant simulates {plant_setup:08x} (another scenario)"),
        ),
        Event::Refused(k) => log(true, &format!("request {seq} refused: {k}")),
        Event::Duplicate => {
            stats.duplicates += 1;
            log(
                true,
                &format!("request {seq} came twice: answered with its reply again, not served again"),
            );
        }
    }
}

/// Encodes and sends `reply`, through the injected faults, recording the frame sent.
fn send(
    ep: &mut Endpoint<Accepted>,
    seq: u16,
    reply: &Reply,
    faults: &mut LinkFaults,
    log: &impl Fn(bool, &str),
    rec: &RefCell<Option<&mut LinkRecorder>>,
) {
    let mut f = [0u8; frame::MAX_FRAME];
    let Ok(n) = frame::encode(seq, reply, &mut f) else {
        log(true, &format!("reply {seq} does not fit a frame"));
        return;
    };
    let action = faults.on_reply(&mut f[..n]);
    if let Some(what) = action.logged() {
        log(true, &format!("injected: {what} (reply {seq})"));
    }
    if action.dropped() {
        return;
    }
    if let Err(e) = ep.send_raw(&f[..n]) {
        log(true, &format!("reply {seq} not sent: {e:?}"));
        return;
    }
    if let Some(r) = rec.borrow_mut().as_mut() {
        r.frame(Dir::Out, seq, n as u64, reply_name(reply));
    }
    faults.after_reply();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Factor, Scenario};

    #[test]
    fn regression_a_non_finite_command_is_refused_by_the_plant() {
        let config = Scenario::reference(Factor::Mass).resolve().unwrap();
        let asset = crate::runner::load_asset(config.scenario()).unwrap();
        let mut plant = SimPlant::new(config, asset, false);
        for bad in [[f32::NAN, 0.0, 0.0], [0.0, f32::INFINITY, 0.0], [0.0, 0.0, f32::NEG_INFINITY]] {
            assert_eq!(plant.command(bad), Err(ErrorKind::NonFinite), "{bad:?}");
        }
        assert_eq!(plant.command([0.0, 0.5, -1.0]), Ok(()), "no trial yet: a finite hold is accepted");
    }
}
