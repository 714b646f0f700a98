//! The adder: cuts each actor's stream of transitions into sequences of K transitions.
//!
//! Sequences never cross episode boundaries. A sequence stores K+1 observations (the last one is
//! the observation after the K-th transition, the bootstrap state); when an episode ends after
//! k < K transitions the sequence is padded and `mask` marks the real ones. Consecutive sequences
//! of an episode share their boundary observation, like acme's sequence adder with period K.

use crate::packing::ObsPacking;
use infoasym_spec::EpisodeEnd;

/// K transitions of one episode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sequence {
    /// The observations' vector values, `[(K+1) × vector_dim]` (the full observations when
    /// there is no image group).
    pub obs: Vec<f32>,
    /// The observations' image values as bytes, `[(K+1) × pixel_dim]` (empty without images;
    /// see [`ObsPacking`]).
    pub pixels: Vec<u8>,
    /// Actions as sampled (before clipping), `[K × A]`.
    pub actions: Vec<f32>,
    /// Rewards, `[K]`.
    pub rewards: Vec<f32>,
    /// Bootstrap flags (1 running or truncated, 0 terminated or failed), `[K]`.
    pub bootstrap: Vec<f32>,
    /// Behaviour log-probabilities log μ(a_t | x_t), `[K]`.
    pub log_mu: Vec<f32>,
    /// 1 for real transitions, 0 for padding, `[K]`.
    pub mask: Vec<f32>,
}

impl Sequence {
    /// Real transitions in the sequence.
    pub fn len(&self) -> usize {
        self.mask.iter().filter(|&&m| m > 0.0).count()
    }

    /// True when the sequence holds no real transition.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The full observation at time index `t` (0..=K) into `out`.
    pub fn observation(&self, packing: &ObsPacking, t: usize, out: &mut Vec<f32>) {
        let (v, p) = (packing.vector_dim(), packing.pixel_dim());
        packing.join(&self.obs[t * v..(t + 1) * v], &self.pixels[t * p..(t + 1) * p], out);
    }
}

/// Accumulates one actor's transitions.
#[derive(Debug, Clone)]
pub struct SequenceAdder {
    k: usize,
    packing: ObsPacking,
    action_dim: usize,
    current: Option<Sequence>,
    steps: usize,
}

impl SequenceAdder {
    /// An adder for sequences of `k` transitions of `obs_dim`-wide vector observations.
    pub fn new(k: usize, obs_dim: usize, action_dim: usize) -> Self {
        Self::packed(k, ObsPacking::plain(obs_dim), action_dim)
    }

    /// An adder storing observations as `packing` says (images as bytes).
    pub fn packed(k: usize, packing: ObsPacking, action_dim: usize) -> Self {
        SequenceAdder { k, packing, action_dim, current: None, steps: 0 }
    }

    fn start(&mut self, obs: &[f32]) {
        let (k, a) = (self.k, self.action_dim);
        let (v, p) = (self.packing.vector_dim(), self.packing.pixel_dim());
        let mut s = Sequence {
            obs: vec![0.0; (k + 1) * v],
            pixels: vec![0; (k + 1) * p],
            actions: vec![0.0; k * a],
            rewards: vec![0.0; k],
            bootstrap: vec![0.0; k],
            log_mu: vec![0.0; k],
            mask: vec![0.0; k],
        };
        self.packing.split(obs, &mut s.obs[..v], &mut s.pixels[..p]);
        self.current = Some(s);
        self.steps = 0;
    }

    /// Adds the transition (obs, action, log μ) → (reward, next_obs, end); returns a finished
    /// sequence when K transitions are collected or the episode ended.
    pub fn add(
        &mut self,
        obs: &[f32],
        action: &[f32],
        log_mu: f32,
        reward: f32,
        next_obs: &[f32],
        end: EpisodeEnd,
    ) -> Option<Sequence> {
        if self.current.is_none() {
            self.start(obs);
        }
        let (t, a) = (self.steps, self.action_dim);
        let (v, p) = (self.packing.vector_dim(), self.packing.pixel_dim());
        let s = self.current.as_mut()?;
        s.actions[t * a..(t + 1) * a].copy_from_slice(action);
        s.rewards[t] = reward;
        s.bootstrap[t] = end.bootstrap();
        s.log_mu[t] = log_mu;
        s.mask[t] = 1.0;
        self.packing.split(next_obs, &mut s.obs[(t + 1) * v..(t + 2) * v], &mut s.pixels[(t + 1) * p..(t + 2) * p]);
        self.steps += 1;
        if self.steps == self.k || end.is_end() {
            let done = self.current.take();
            if !end.is_end() {
                self.start(next_obs);
            }
            return done;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_sequences_and_pads_at_episode_end() {
        let mut adder = SequenceAdder::new(3, 1, 1);
        let mut out = Vec::new();
        let ends = [EpisodeEnd::Running; 4].into_iter().chain([EpisodeEnd::Terminated]);
        for (t, end) in ends.enumerate() {
            let t = t as f32;
            if let Some(s) = adder.add(&[t], &[t], 0.0, t, &[t + 1.0], end) {
                out.push(s);
            }
        }
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].obs, vec![0.0, 1.0, 2.0, 3.0]);
        assert_eq!(out[0].mask, vec![1.0; 3]);
        assert_eq!(out[1].obs, vec![3.0, 4.0, 5.0, 0.0], "boundary obs shared, final obs kept");
        assert_eq!(out[1].mask, vec![1.0, 1.0, 0.0]);
        assert_eq!(out[1].bootstrap, vec![1.0, 0.0, 0.0], "termination does not bootstrap");
    }
}
