//! The losses of one update, each a pure function of tensors with its own unit test:
//! [`retrace`] (the critic's target), [`critic`] (squared error to it), [`actor`] (SVG(0) through
//! the target critic, plus the regulariser), [`kl`] (each scheme's regulariser: KL[π ‖ π0],
//! its flipped direction, or −H\[π\]) and [`distillation`] (π0 fit to π).

pub mod actor;
pub mod critic;
pub mod distillation;
pub mod kl;
pub mod retrace;
