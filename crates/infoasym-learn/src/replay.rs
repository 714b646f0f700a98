//! FIFO replay of sequences with a capacity in transitions (paper: 1e6), uniform sampling.

use crate::adder::Sequence;
use rand::Rng;
use std::collections::VecDeque;
use std::io::{Read, Write};

/// The replay buffer.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Replay {
    sequences: VecDeque<Sequence>,
    transitions: usize,
    capacity: usize,
}

impl Replay {
    /// An empty replay holding at most `capacity` transitions.
    pub fn new(capacity: usize) -> Self {
        Replay { sequences: VecDeque::new(), transitions: 0, capacity }
    }

    /// Real transitions stored.
    pub fn transitions(&self) -> usize {
        self.transitions
    }

    /// Sequences stored.
    pub fn len(&self) -> usize {
        self.sequences.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.sequences.is_empty()
    }

    /// Inserts a sequence, evicting the oldest beyond capacity.
    pub fn insert(&mut self, s: Sequence) {
        self.transitions += s.len();
        self.sequences.push_back(s);
        while self.transitions > self.capacity {
            match self.sequences.pop_front() {
                Some(old) => self.transitions -= old.len(),
                None => break,
            }
        }
    }

    /// `n` sequences drawn uniformly with replacement.
    pub fn sample<'a>(&'a self, n: usize, rng: &mut impl Rng) -> Vec<&'a Sequence> {
        (0..n).map(|_| &self.sequences[rng.random_range(0..self.sequences.len())]).collect()
    }

    /// Writes the replay in a little-endian binary layout (for checkpoints).
    pub fn write_to(&self, w: &mut impl Write) -> std::io::Result<()> {
        w.write_all(&(self.capacity as u64).to_le_bytes())?;
        w.write_all(&(self.sequences.len() as u64).to_le_bytes())?;
        for s in &self.sequences {
            for v in [&s.obs, &s.actions, &s.rewards, &s.bootstrap, &s.log_mu, &s.mask] {
                w.write_all(&(v.len() as u64).to_le_bytes())?;
                for x in v.iter() {
                    w.write_all(&x.to_le_bytes())?;
                }
            }
        }
        Ok(())
    }

    /// Reads what [`Replay::write_to`] wrote.
    pub fn read_from(r: &mut impl Read) -> std::io::Result<Self> {
        let mut u = [0u8; 8];
        let mut read_u64 = |r: &mut dyn Read| -> std::io::Result<u64> {
            r.read_exact(&mut u)?;
            Ok(u64::from_le_bytes(u))
        };
        let capacity = read_u64(r)? as usize;
        let n = read_u64(r)? as usize;
        let mut replay = Replay::new(capacity);
        for _ in 0..n {
            let mut fields: Vec<Vec<f32>> = Vec::with_capacity(6);
            for _ in 0..6 {
                let len = read_u64(r)? as usize;
                if len > (1 << 28) {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidData,
                        "implausible replay field length",
                    ));
                }
                let mut bytes = vec![0u8; len * 4];
                r.read_exact(&mut bytes)?;
                fields.push(bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect());
            }
            let mask = fields.pop().unwrap_or_default();
            let log_mu = fields.pop().unwrap_or_default();
            let bootstrap = fields.pop().unwrap_or_default();
            let rewards = fields.pop().unwrap_or_default();
            let actions = fields.pop().unwrap_or_default();
            let obs = fields.pop().unwrap_or_default();
            replay.insert(Sequence { obs, actions, rewards, bootstrap, log_mu, mask });
        }
        Ok(replay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(n: usize) -> Sequence {
        Sequence {
            obs: vec![n as f32; 4],
            actions: vec![0.5; 3],
            rewards: vec![1.0; 3],
            bootstrap: vec![1.0; 3],
            log_mu: vec![-1.0; 3],
            mask: (0..3).map(|i| if i < n { 1.0 } else { 0.0 }).collect(),
        }
    }

    #[test]
    fn fifo_by_transitions_and_round_trip() {
        let mut r = Replay::new(5);
        r.insert(seq(3));
        r.insert(seq(2));
        assert_eq!(r.transitions(), 5);
        r.insert(seq(1));
        assert_eq!((r.len(), r.transitions()), (2, 3), "oldest evicted");
        let mut bytes = Vec::new();
        r.write_to(&mut bytes).unwrap();
        assert_eq!(Replay::read_from(&mut bytes.as_slice()).unwrap(), r);
        assert!(Replay::read_from(&mut &bytes[..bytes.len() - 3]).is_err(), "truncated checkpoint is an error");
    }
}
