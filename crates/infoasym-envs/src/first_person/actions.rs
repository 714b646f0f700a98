//! DeepMind Lab's action space made discrete.
//!
//! Lab's actions are seven integer axes (`docs/users/actions.md`, in this order): look left/right
//! and look down/up in mouse pixels per frame, strafe left/right, move back/forward, fire, jump,
//! crouch. The paper's flat set of **648** actions is "the cartesian product of atomic actions
//! along seven axes"; 648 = 3⁴·2³ is only reachable with {−, 0, +} on each signed axis and {0, 1}
//! on each button (`../shared/notes/vision-discrete-stats.md` §2.2), so [`ActionSet::Lab648`] is
//! that product. [`ActionSet::Human9`] is IMPALA's human-engineered set (scalable_agent's
//! `DEFAULT_ACTION_SET`): forward, backward, strafe left, strafe right, look left, look right,
//! look left + forward, look right + forward, fire. The look magnitudes are not published for
//! the 648 set; both sets use IMPALA's ±20 pixels per frame unless a task file says otherwise.

use serde::{Deserialize, Serialize};

/// One Lab action: the seven axes' values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LabAction {
    /// `LOOK_LEFT_RIGHT_PIXELS_PER_FRAME`: negative turns left.
    pub look_left_right: i32,
    /// `LOOK_DOWN_UP_PIXELS_PER_FRAME`: negative looks down, positive up (as the axis name reads).
    pub look_down_up: i32,
    /// `STRAFE_LEFT_RIGHT` ∈ {−1, 0, 1}.
    pub strafe_left_right: i32,
    /// `MOVE_BACK_FORWARD` ∈ {−1, 0, 1}.
    pub move_back_forward: i32,
    /// `FIRE` ∈ {0, 1}.
    pub fire: i32,
    /// `JUMP` ∈ {0, 1}.
    pub jump: i32,
    /// `CROUCH` ∈ {0, 1}.
    pub crouch: i32,
}

/// The names of the seven axes, in Lab's order (the columns of a marginal table).
pub const AXES: [&str; 7] =
    ["look_left_right", "look_down_up", "strafe_left_right", "move_back_forward", "fire", "jump", "crouch"];

/// Which discrete action set a task uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionSet {
    /// All 3⁴·2³ = 648 combinations of the seven axes.
    #[default]
    Lab648,
    /// IMPALA's 9 human-engineered actions.
    Human9,
}

impl ActionSet {
    /// Number of actions.
    pub fn len(self) -> usize {
        match self {
            ActionSet::Lab648 => 648,
            ActionSet::Human9 => 9,
        }
    }

    /// Never true (every set has actions); for clippy's `len` convention.
    pub fn is_empty(self) -> bool {
        false
    }

    /// The Lab action of index `i` (< [`ActionSet::len`]), looks scaled by `look` pixels.
    ///
    /// Lab648's index is mixed-radix in Lab's axis order, the last axis fastest:
    /// `i = ((((((lr·3 + du)·3 + strafe)·3 + move)·2 + fire)·2 + jump)·2 + crouch`, with the
    /// signed axes' digits 0, 1, 2 meaning −, 0, +.
    pub fn decode(self, i: usize, look: i32) -> LabAction {
        match self {
            ActionSet::Lab648 => {
                let mut rest = i;
                let mut digit = |radix: usize| {
                    let d = rest % radix;
                    rest /= radix;
                    d as i32
                };
                let crouch = digit(2);
                let jump = digit(2);
                let fire = digit(2);
                let mv = digit(3) - 1;
                let strafe = digit(3) - 1;
                let du = digit(3) - 1;
                let lr = digit(3) - 1;
                LabAction {
                    look_left_right: lr * look,
                    look_down_up: du * look,
                    strafe_left_right: strafe,
                    move_back_forward: mv,
                    fire,
                    jump,
                    crouch,
                }
            }
            ActionSet::Human9 => {
                let a = |lr: i32, strafe: i32, mv: i32, fire: i32| LabAction {
                    look_left_right: lr * look,
                    strafe_left_right: strafe,
                    move_back_forward: mv,
                    fire,
                    ..LabAction::default()
                };
                match i {
                    0 => a(0, 0, 1, 0),
                    1 => a(0, 0, -1, 0),
                    2 => a(0, -1, 0, 0),
                    3 => a(0, 1, 0, 0),
                    4 => a(-1, 0, 0, 0),
                    5 => a(1, 0, 0, 0),
                    6 => a(-1, 0, 1, 0),
                    7 => a(1, 0, 1, 0),
                    _ => a(0, 0, 0, 1),
                }
            }
        }
    }

    /// The value labels of each axis ("−", "0", "+" or "0", "1"), for marginal tables.
    pub fn axis_values(axis: usize) -> &'static [&'static str] {
        if axis < 4 { &["-", "0", "+"] } else { &["0", "1"] }
    }

    /// The marginal probability of every value of every axis under `probs` (one probability per
    /// action): `out[axis][value]`, values ordered as [`ActionSet::axis_values`]. This is how the
    /// paper reads the learned default's forward bias (P(move = +) ≈ 0.7).
    pub fn marginals(self, probs: &[f32]) -> Vec<Vec<f64>> {
        let mut out: Vec<Vec<f64>> = (0..7).map(|a| vec![0.0; Self::axis_values(a).len()]).collect();
        for (i, &p) in probs.iter().enumerate().take(self.len()) {
            let a = self.decode(i, 1);
            let signed = [a.look_left_right, a.look_down_up, a.strafe_left_right, a.move_back_forward];
            for (axis, v) in signed.iter().enumerate() {
                out[axis][(v.signum() + 1) as usize] += f64::from(p);
            }
            for (axis, v) in [a.fire, a.jump, a.crouch].iter().enumerate() {
                out[4 + axis][*v as usize] += f64::from(p);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn lab648_is_the_full_product_once() {
        let all: BTreeSet<_> = (0..648)
            .map(|i| {
                let a = ActionSet::Lab648.decode(i, 20);
                (a.look_left_right, a.look_down_up, a.strafe_left_right, a.move_back_forward, a.fire, a.jump, a.crouch)
            })
            .collect();
        assert_eq!(all.len(), 648);
        assert!(all.iter().all(|a| [-20, 0, 20].contains(&a.0) && [-20, 0, 20].contains(&a.1)));
        // Index 0 is every signed axis at − and every button off; the last is all + and all on.
        assert_eq!(ActionSet::Lab648.decode(0, 20).move_back_forward, -1);
        let last = ActionSet::Lab648.decode(647, 20);
        assert_eq!((last.look_left_right, last.move_back_forward, last.crouch), (20, 1, 1));
    }

    #[test]
    fn uniform_marginals_are_uniform_per_axis() {
        let m = ActionSet::Lab648.marginals(&[1.0 / 648.0; 648]);
        for (axis, values) in m.iter().enumerate() {
            for p in values {
                assert!((p - 1.0 / values.len() as f64).abs() < 1e-6, "axis {axis}: {values:?}");
            }
        }
        // Human9: forward appears in actions 0, 6, 7; backward in 1.
        let h = ActionSet::Human9.marginals(&[1.0 / 9.0; 9]);
        assert!((h[3][2] - 3.0 / 9.0).abs() < 1e-6 && (h[3][0] - 1.0 / 9.0).abs() < 1e-6);
    }
}
