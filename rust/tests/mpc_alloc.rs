//! Heap allocations of the MPC hot path, counted with a counting global allocator.
//! Our update path (validation + value writing + clarabel update_*) must not allocate; clarabel's
//! solve() allocates a fixed small amount for its timers, independent of the iteration count.

#[path = "../../benches/common/mpc_instances.rs"]
mod mpc_instances;

use proprio_safe::mpc::{Mpc, MpcConfig};

/// Allocations clarabel 0.11.1 makes per solve() (its timer tree), measured on this code.
const CLARABEL_ALLOCATIONS_PER_SOLVE: u64 = 1;

#[test]
fn update_path_makes_no_heap_allocation() {
    let mut mpc = Mpc::new(MpcConfig::default()).unwrap();
    let dt = mpc.config().dt;
    for seed in 0..50 {
        mpc_instances::fill_instance(seed, mpc.input_mut(), dt);
        let info = allocation_counter::measure(|| {
            mpc.update().unwrap();
        });
        assert_eq!(info.count_total, 0, "instance {seed}");
    }
}

#[test]
fn solve_allocates_a_constant_amount_independent_of_iterations() {
    let mut mpc = Mpc::new(MpcConfig::default()).unwrap();
    let dt = mpc.config().dt;
    // The first solve creates clarabel's timer tree once.
    mpc_instances::fill_instance(1000, mpc.input_mut(), dt);
    mpc.solve().unwrap();
    let mut iterations = Vec::new();
    for seed in 0..100 {
        mpc_instances::fill_instance(seed, mpc.input_mut(), dt);
        let mut iters = 0;
        let info = allocation_counter::measure(|| {
            iters = mpc.solve().unwrap().iterations;
        });
        assert_eq!(
            info.count_total, CLARABEL_ALLOCATIONS_PER_SOLVE,
            "instance {seed} ({iters} iterations)"
        );
        assert_eq!(info.count_current, 0, "instance {seed} leaked");
        iterations.push(iters);
    }
    let (lo, hi) = (iterations.iter().min(), iterations.iter().max());
    println!("allocations per solve: {CLARABEL_ALLOCATIONS_PER_SOLVE}, iterations {lo:?}..{hi:?}");
    // The instances must exercise different iteration counts for the claim to mean anything.
    assert!(lo < hi);
}
