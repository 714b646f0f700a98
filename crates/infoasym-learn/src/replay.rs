//! FIFO replay of sequences with a capacity in transitions (paper: 1e6), uniform sampling.

use crate::adder::Sequence;
use rand::Rng;
use std::collections::VecDeque;
use std::io::{Read, Write};

/// Marks the image section of a written replay.
pub const PIXELS: &[u8; 8] = b"PIXELS01";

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

    /// Bytes the stored sequences hold (observations, images, actions and the rest).
    pub fn bytes(&self) -> usize {
        self.sequences
            .iter()
            .map(|s| {
                4 * (s.obs.len()
                    + s.actions.len()
                    + s.rewards.len()
                    + s.bootstrap.len()
                    + s.log_mu.len()
                    + s.mask.len())
                    + s.pixels.len()
            })
            .sum()
    }

    /// Writes the replay in a little-endian binary layout (for checkpoints): capacity, count,
    /// each sequence's six `f32` fields, then — only when some sequence holds images — the
    /// marker [`PIXELS`] and each sequence's bytes. A replay without images is written exactly
    /// as before images existed.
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
        if self.sequences.iter().any(|s| !s.pixels.is_empty()) {
            w.write_all(PIXELS)?;
            for s in &self.sequences {
                w.write_all(&(s.pixels.len() as u64).to_le_bytes())?;
                w.write_all(&s.pixels)?;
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
            replay.insert(Sequence { obs, pixels: Vec::new(), actions, rewards, bootstrap, log_mu, mask });
        }
        // The optional image section.
        let mut marker = [0u8; 8];
        match r.read_exact(&mut marker) {
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(replay),
            Err(e) => return Err(e),
            Ok(()) if &marker != PIXELS => {
                return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, "unknown section after the replay"));
            }
            Ok(()) => {}
        }
        for s in replay.sequences.iter_mut() {
            let mut u = [0u8; 8];
            r.read_exact(&mut u)?;
            let len = u64::from_le_bytes(u) as usize;
            if len > (1 << 30) {
                return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, "implausible image section length"));
            }
            s.pixels = vec![0u8; len];
            r.read_exact(&mut s.pixels)?;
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
            pixels: Vec::new(),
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
        // With images: the byte section follows, and reads back.
        let mut with_pixels = Replay::new(5);
        with_pixels.insert(Sequence { pixels: vec![7, 255, 0, 128], ..seq(2) });
        let mut bytes = Vec::new();
        with_pixels.write_to(&mut bytes).unwrap();
        assert_eq!(Replay::read_from(&mut bytes.as_slice()).unwrap(), with_pixels);
        assert!(Replay::read_from(&mut &bytes[..bytes.len() - 1]).is_err(), "truncated image section");
    }
}
