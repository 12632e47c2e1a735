//! Fault injection for the emulators: what a bad cable, a noisy line or a loose servo wire does.

use std::str::FromStr;
use std::time::Duration;

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// One fault, as written on the command line.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// `drop:P`: drop a reply with probability P.
    Drop(f64),
    /// `corrupt:P`: corrupt a reply (bad checksum, or a wrong packet id) with probability P.
    Corrupt(f64),
    /// `garbage:P`: send random bytes before a reply with probability P.
    Garbage(f64),
    /// `delay:MS`: answer MS milliseconds late.
    Delay(Duration),
    /// `silent:ID`: servo (or joint) ID stops answering and moving: the paper's loose wire.
    Silent(u8),
    /// `silent`: the whole arm stops answering.
    SilentAll,
}

/// A fault specification that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct FaultSpecError {
    /// What is wrong with it, quoting it.
    pub reason: String,
}

impl FromStr for Fault {
    type Err = FaultSpecError;

    fn from_str(s: &str) -> Result<Self, FaultSpecError> {
        let bad = |reason: String| FaultSpecError { reason };
        let (kind, arg) = s.split_once(':').map_or((s, None), |(k, a)| (k, Some(a)));
        let prob = |a: Option<&str>| -> Result<f64, FaultSpecError> {
            let p: f64 = a
                .ok_or_else(|| bad(format!("`{kind}` needs a probability, e.g. {kind}:0.1")))?
                .parse()
                .map_err(|_| bad(format!("bad probability in `{s}`")))?;
            if (0.0..=1.0).contains(&p) {
                Ok(p)
            } else {
                Err(bad(format!("probability in `{s}` must be in 0–1")))
            }
        };
        match kind {
            "drop" => Ok(Fault::Drop(prob(arg)?)),
            "corrupt" => Ok(Fault::Corrupt(prob(arg)?)),
            "garbage" => Ok(Fault::Garbage(prob(arg)?)),
            "delay" => {
                let ms: u64 = arg
                    .ok_or_else(|| bad("`delay` needs milliseconds, e.g. delay:50".into()))?
                    .parse()
                    .map_err(|_| bad(format!("bad milliseconds in `{s}`")))?;
                Ok(Fault::Delay(Duration::from_millis(ms)))
            }
            "silent" => match arg {
                None => Ok(Fault::SilentAll),
                Some(id) => Ok(Fault::Silent(
                    id.parse().map_err(|_| bad(format!("bad id in `{s}`")))?,
                )),
            },
            _ => Err(bad(format!(
                "unknown fault `{s}` (drop:P, corrupt:P, garbage:P, delay:MS, silent:ID, silent)"
            ))),
        }
    }
}

/// A set of faults and the random stream that decides when they strike.
#[derive(Debug, Clone)]
pub struct FaultPlan {
    /// Probability a reply is lost.
    pub drop: f64,
    /// Probability a reply is corrupted.
    pub corrupt: f64,
    /// Probability garbage bytes precede a reply.
    pub garbage: f64,
    /// Extra delay of every reply.
    pub delay: Duration,
    /// Servos (joints) that answer nothing.
    pub silent: Vec<u8>,
    /// The whole arm answers nothing.
    pub silent_all: bool,
    rng: SmallRng,
}

impl Default for FaultPlan {
    fn default() -> Self {
        FaultPlan::new(&[], 0)
    }
}

impl FaultPlan {
    /// A plan of `faults`, striking at random from `seed`.
    pub fn new(faults: &[Fault], seed: u64) -> Self {
        let mut plan = FaultPlan {
            drop: 0.0,
            corrupt: 0.0,
            garbage: 0.0,
            delay: Duration::ZERO,
            silent: Vec::new(),
            silent_all: false,
            rng: SmallRng::seed_from_u64(seed),
        };
        for f in faults {
            plan.add(f.clone());
        }
        plan
    }

    /// Add a fault now (a fault scheduled for later arrives this way).
    pub fn add(&mut self, fault: Fault) {
        match fault {
            Fault::Drop(p) => self.drop = p,
            Fault::Corrupt(p) => self.corrupt = p,
            Fault::Garbage(p) => self.garbage = p,
            Fault::Delay(d) => self.delay = d,
            Fault::Silent(id) => self.silent.push(id),
            Fault::SilentAll => self.silent_all = true,
        }
    }

    /// Clear every fault (a test repairing the wire).
    pub fn clear(&mut self) {
        *self = FaultPlan {
            rng: self.rng.clone(),
            ..FaultPlan::default()
        };
    }

    /// Whether servo (joint) `id` is silent.
    pub fn is_silent(&self, id: u8) -> bool {
        self.silent_all || self.silent.contains(&id)
    }

    fn strikes(&mut self, p: f64) -> bool {
        p > 0.0 && self.rng.random::<f64>() < p
    }

    /// Whether this reply is dropped, garbage precedes it, or it is corrupted.
    pub(crate) fn strike_drop(&mut self) -> bool {
        self.strikes(self.drop)
    }

    pub(crate) fn strike_garbage(&mut self) -> bool {
        self.strikes(self.garbage)
    }

    pub(crate) fn strike_corrupt(&mut self) -> bool {
        self.strikes(self.corrupt)
    }

    pub(crate) fn garbage_bytes(&mut self) -> Vec<u8> {
        let n = self.rng.random_range(1..12);
        (0..n).map(|_| self.rng.random::<u8>()).collect()
    }

    pub(crate) fn rng(&mut self) -> &mut SmallRng {
        &mut self.rng
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_cli_forms() {
        assert_eq!("drop:0.25".parse(), Ok(Fault::Drop(0.25)));
        assert_eq!("delay:50".parse(), Ok(Fault::Delay(Duration::from_millis(50))));
        assert_eq!("silent:2".parse(), Ok(Fault::Silent(2)));
        assert_eq!("silent".parse(), Ok(Fault::SilentAll));
        assert!("drop:2".parse::<Fault>().is_err());
        assert!("melt".parse::<Fault>().is_err());
    }
}
