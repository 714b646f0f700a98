//! Loss building blocks: the Retrace target ([`retrace`]) and the regulariser terms ([`kl`]).

pub mod kl;
pub mod retrace;
