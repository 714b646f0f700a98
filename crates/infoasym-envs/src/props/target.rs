//! Target locations. They are points on the floor, not colliders: "reaching" is an xy distance test.

use rand::Rng;
use rapier3d::prelude::Vector;

/// A set of targets on the floor.
#[derive(Debug, Clone, Default)]
pub struct Targets {
    /// World positions (z = 0).
    pub positions: Vec<Vector>,
}

impl Targets {
    /// Samples `k` targets uniformly in the `[-half, half]²` square, at least `min_sep` apart from
    /// each other and from every point in `avoid` (rejection sampling, then best effort).
    pub fn sample(k: usize, half: f32, min_sep: f32, avoid: &[Vector], rng: &mut impl Rng) -> Self {
        let mut positions: Vec<Vector> = Vec::with_capacity(k);
        for _ in 0..k {
            let mut best = Vector::ZERO;
            let mut best_gap = f32::NEG_INFINITY;
            for _ in 0..64 {
                let p = Vector::new(rng.random_range(-half..=half), rng.random_range(-half..=half), 0.0);
                let gap = positions.iter().chain(avoid).map(|q| xy_distance(p, *q)).fold(f32::INFINITY, f32::min);
                if gap >= min_sep {
                    best = p;
                    break;
                }
                if gap > best_gap {
                    best_gap = gap;
                    best = p;
                }
            }
            positions.push(best);
        }
        Targets { positions }
    }
}

/// Distance in the floor plane.
pub fn xy_distance(a: Vector, b: Vector) -> f32 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
}
