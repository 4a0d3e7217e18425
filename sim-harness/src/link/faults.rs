//! Link faults injected at the plant (`plant --link-fault NAME=VALUE`): requests that never
//! arrive, replies lost, corrupted or late, and a plant that dies after a number of replies.
//! Seeded, so a test run is the same run every time.

use causal_probe_core::rng;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Duration;

/// The injection rates and events, all off by default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkFaultsConfig {
    /// Seed of the injection stream.
    pub seed: u64,
    /// Probability per request that it is lost before the plant reads it.
    pub drop_request: f64,
    /// Probability per reply that it is lost.
    pub drop_reply: f64,
    /// Probability per reply that one byte of it is flipped.
    pub corrupt_reply: f64,
    /// Probability per reply that it is sent `delay_ms` late.
    pub delay_reply: f64,
    /// How late a delayed reply is (ms).
    pub delay_ms: u64,
    /// The plant exits (as if it crashed) after this many replies; 0: never.
    pub exit_after: u64,
}

impl LinkFaultsConfig {
    /// Parses `NAME=VALUE` settings over the defaults.
    ///
    /// # Errors
    /// The setting, and what is wrong with its name or value.
    pub fn parse(settings: &[String]) -> Result<Self, String> {
        let mut c = Self {
            delay_ms: 1000,
            ..Self::default()
        };
        for s in settings {
            let (name, value) = s
                .split_once('=')
                .ok_or_else(|| format!("--link-fault {s:?}: expected NAME=VALUE"))?;
            let bad = |what: &str| format!("--link-fault {name}={value}: {what}");
            let p = || -> Result<f64, String> {
                let v: f64 = value.parse().map_err(|_| bad("not a number"))?;
                if (0.0..=1.0).contains(&v) {
                    Ok(v)
                } else {
                    Err(bad("a probability must be in [0, 1]"))
                }
            };
            let n = || value.parse::<u64>().map_err(|_| bad("not a whole number"));
            match name {
                "seed" => c.seed = n()?,
                "drop_request" => c.drop_request = p()?,
                "drop_reply" => c.drop_reply = p()?,
                "corrupt_reply" => c.corrupt_reply = p()?,
                "delay_reply" => c.delay_reply = p()?,
                "delay_ms" => c.delay_ms = n()?,
                "exit_after" => c.exit_after = n()?,
                _ => {
                    return Err(bad(
                        "unknown name (seed, drop_request, drop_reply, corrupt_reply, delay_reply, delay_ms, exit_after)",
                    ));
                }
            }
        }
        Ok(c)
    }
}

/// What happened to one reply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplyFault {
    /// Sent as it was.
    None,
    /// Not sent.
    Dropped,
    /// Sent with byte `0` flipped.
    Corrupted(usize),
    /// Sent late by this many ms.
    Delayed(u64),
}

impl ReplyFault {
    /// A line for the log, for a fault.
    pub fn logged(self) -> Option<String> {
        match self {
            Self::None => None,
            Self::Dropped => Some("dropped the reply".into()),
            Self::Corrupted(i) => Some(format!("flipped byte {i} of the reply")),
            Self::Delayed(ms) => Some(format!("delayed the reply by {ms} ms")),
        }
    }

    /// True when the reply is not sent.
    pub fn dropped(self) -> bool {
        self == Self::Dropped
    }
}

/// The injection stream (every decision draws the same numbers whatever it decides).
#[derive(Clone, Debug)]
pub struct LinkFaults {
    config: LinkFaultsConfig,
    rng: Xoshiro256PlusPlus,
    replies: u64,
    /// Faults injected so far: dropped requests, dropped, corrupted and delayed replies.
    pub injected: [u64; 4],
}

impl LinkFaults {
    /// The stream of `config`.
    pub fn new(config: LinkFaultsConfig) -> Self {
        let rng = Xoshiro256PlusPlus::seed_from_u64(config.seed ^ 0x11AF_A017);
        Self {
            config,
            rng,
            replies: 0,
            injected: [0; 4],
        }
    }

    fn chance(&mut self, p: f64) -> bool {
        let u = rng::unit(&mut self.rng);
        p > 0.0 && f64::from(u) < p
    }

    /// True when the request just read is to be lost.
    pub fn drop_request(&mut self) -> bool {
        let p = self.config.drop_request;
        let hit = self.chance(p);
        self.injected[0] += u64::from(hit);
        hit
    }

    /// Decides the fate of reply frame `frame` (delimiter included): corrupts it in place, or
    /// sleeps for a delay, and says what it did.
    pub fn on_reply(&mut self, frame: &mut [u8]) -> ReplyFault {
        let (pd, pc, pl, ms) = (
            self.config.drop_reply,
            self.config.corrupt_reply,
            self.config.delay_reply,
            self.config.delay_ms,
        );
        let (drop, corrupt, delay) = (self.chance(pd), self.chance(pc), self.chance(pl));
        let at = rng::index(&mut self.rng, frame.len().saturating_sub(1).max(1));
        if drop {
            self.injected[1] += 1;
            return ReplyFault::Dropped;
        }
        if corrupt {
            self.injected[2] += 1;
            if let Some(b) = frame.get_mut(at) {
                // Never 0 (a new delimiter): the frame keeps its length and fails its CRC.
                *b ^= if *b == 0x5A { 0xA5 } else { 0x5A };
            }
            return ReplyFault::Corrupted(at);
        }
        if delay {
            self.injected[3] += 1;
            std::thread::sleep(Duration::from_millis(ms));
            return ReplyFault::Delayed(ms);
        }
        ReplyFault::None
    }

    /// Counts a reply sent; exits the process (code 3, no clean-up, like a crash) after
    /// `exit_after` replies.
    pub fn after_reply(&mut self) {
        self.replies += 1;
        if self.config.exit_after > 0 && self.replies >= self.config.exit_after {
            eprintln!("plant: injected: exiting after {} replies", self.replies);
            std::process::exit(3);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_parse_or_name_what_is_wrong() {
        let c = LinkFaultsConfig::parse(&["drop_reply=0.01".into(), "exit_after=500".into(), "seed=3".into()]).unwrap();
        assert_eq!((c.drop_reply, c.exit_after, c.seed, c.delay_ms), (0.01, 500, 3, 1000));
        for (bad, says) in [
            ("drop_reply=2", "[0, 1]"),
            ("drop=0.1", "unknown name"),
            ("exit_after=-1", "whole number"),
            ("corrupt_reply", "NAME=VALUE"),
        ] {
            let e = LinkFaultsConfig::parse(&[bad.into()]).unwrap_err();
            assert!(e.contains(says) && e.contains(bad.split('=').next().unwrap()), "{e}");
        }
    }

    #[test]
    fn a_corrupted_reply_keeps_its_frame_and_fails_its_crc() {
        let mut f = LinkFaults::new(LinkFaultsConfig {
            corrupt_reply: 1.0,
            ..LinkFaultsConfig::default()
        });
        let mut buf = [0u8; causal_probe_link::frame::MAX_FRAME];
        let reply = causal_probe_link::Reply::Drawn { count: 16 };
        for seq in 0..200u16 {
            let n = causal_probe_link::frame::encode(seq, &reply, &mut buf).unwrap();
            assert!(matches!(f.on_reply(&mut buf[..n]), ReplyFault::Corrupted(i) if i < n - 1));
            assert!(!buf[..n - 1].contains(&0) && buf[n - 1] == 0);
            let r: Result<(u16, causal_probe_link::Reply), _> = causal_probe_link::frame::decode(&mut buf[..n - 1]);
            assert!(r.is_err(), "seq {seq}: {r:?}");
        }
    }
}
