//! Heap allocations per learner update at the learner bench's three sizes, fused layers and the
//! composed graph of earlier builds side by side (issue 29: "no per-update allocation in steady
//! state — count allocations per update in the bench").
//!
//! The count needs a counting global allocator, so this is its own bench binary: the system
//! allocator wrapped by `stats_alloc` (the learner bench keeps mimalloc for its timings; the
//! number of allocations does not depend on the allocator). Steady state: counted over 20
//! updates after 3 warm-up updates. `LEARNER_SIZES=small,medium` restricts the sizes.
//!
//! `cargo bench --bench learner_allocations`

#![allow(clippy::unwrap_used)]

use infoasym::learn::adder::Sequence;
use infoasym::learn::batch::Batch;
use infoasym::learn::fused_dense::set_fusion;
use infoasym::learn::learning::{Learner, LearnerSetup};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[path = "common/learner_sizes.rs"]
mod learner_sizes;
use learner_sizes::{ACT, SIZES, TASK, agent, sequences, spec};

const COUNTED: usize = 20;

fn main() {
    let wanted = std::env::var("LEARNER_SIZES").unwrap_or_else(|_| "small,medium,paper".into());
    for size in SIZES.iter().filter(|s| wanted.split(',').any(|w| w == s.name)) {
        let seqs = sequences(size);
        let refs: Vec<&Sequence> = seqs.iter().collect();
        for fused in [true, false] {
            set_fusion(fused);
            let setup = LearnerSetup { obs_spec: &spec(size), action_dim: ACT, loaded_default: None, seed: 0 };
            let mut learner = Learner::new(agent(size, 1), setup).expect("learner");
            let (pi, d) = (learner.policy_input().expect("input"), learner.default_input().expect("input"));
            let batch = Batch::build(&refs, size.proprio + TASK, ACT, 0.99, &pi, &d).expect("batch");
            for _ in 0..3 {
                learner.update(&batch).expect("warm-up update");
            }
            let region = Region::new(GLOBAL);
            let counted = COUNTED.min(size.updates);
            for _ in 0..counted {
                std::hint::black_box(learner.update(&batch).expect("update"));
            }
            let change = region.change();
            println!(
                "learner_allocations[{}, anchor, {}]: {:.0} allocations/update, {:.2} MiB allocated/update, {:.0} reallocations/update",
                size.name,
                if fused { "fused layers" } else { "composed graph" },
                change.allocations as f64 / counted as f64,
                change.bytes_allocated as f64 / counted as f64 / (1024.0 * 1024.0),
                change.reallocations as f64 / counted as f64,
            );
        }
    }
    set_fusion(true);
}
