//! Heap allocations of the MPC hot path, counted with a counting global allocator.
//! Our update path (validation + value writing + clarabel update_*) must not allocate; clarabel's
//! solve() allocates a fixed small amount for its timers, independent of the iteration count.
//! The reduced formulations allocate when they build a pattern's solver (first use) only.

#[path = "../../benches/common/mpc_instances.rs"]
mod mpc_instances;

use proprio_safe::mpc::{Mpc, MpcConfig, MpcFormulation};

/// Allocations clarabel 0.11.1 makes per solve() (its timer tree), measured on this code.
const CLARABEL_ALLOCATIONS_PER_SOLVE: u64 = 1;

/// The full formulation: one pattern, set up in `Mpc::new`, so no warm-up is needed (the
/// default, sparse, is checked after a warm-up below). Without the predicted active set, so that
/// every solve is clarabel's (the active-set path is checked on its own below).
fn full() -> MpcConfig {
    MpcConfig {
        formulation: MpcFormulation::Full,
        active_set: false,
        ..MpcConfig::default()
    }
}

#[test]
fn update_path_makes_no_heap_allocation() {
    let mut mpc = Mpc::new(full()).unwrap();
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
    let mut mpc = Mpc::new(full()).unwrap();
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

/// The reduced formulations build one solver per contact/CBF pattern on first use; after a
/// warm-up over the instances' patterns, update and solve allocate exactly as the full one.
#[test]
fn reduced_formulations_allocate_nothing_after_warm_up_over_the_patterns() {
    for formulation in [MpcFormulation::Sparse, MpcFormulation::Condensed] {
        let mut mpc = Mpc::new(MpcConfig {
            formulation,
            active_set: false,
            ..MpcConfig::default()
        })
        .unwrap();
        let dt = mpc.config().dt;
        for seed in 0..100 {
            mpc_instances::fill_instance(seed, mpc.input_mut(), dt);
            mpc.solve().unwrap();
        }
        let builds = mpc.cache_stats().unwrap().builds;
        for seed in 0..100 {
            mpc_instances::fill_instance(seed, mpc.input_mut(), dt);
            let info = allocation_counter::measure(|| {
                mpc.update().unwrap();
            });
            assert_eq!(
                info.count_total, 0,
                "{formulation:?} update, instance {seed}"
            );
            let info = allocation_counter::measure(|| {
                mpc.solve().unwrap();
            });
            assert_eq!(
                info.count_total, CLARABEL_ALLOCATIONS_PER_SOLVE,
                "{formulation:?} solve, instance {seed}"
            );
            assert_eq!(
                info.count_current, 0,
                "{formulation:?} instance {seed} leaked"
            );
        }
        assert_eq!(
            mpc.cache_stats().unwrap().builds,
            builds,
            "{formulation:?} rebuilt"
        );
    }
}

/// A solve answered from the predicted active set (the same instance again: its guess is
/// exact) makes no allocation at all, in every formulation; a rejected guess costs clarabel's.
#[test]
fn a_solve_from_the_predicted_active_set_allocates_nothing() {
    for formulation in [
        MpcFormulation::Full,
        MpcFormulation::Sparse,
        MpcFormulation::Condensed,
    ] {
        let mut mpc = Mpc::new(MpcConfig {
            formulation,
            ..MpcConfig::default()
        })
        .unwrap();
        let dt = mpc.config().dt;
        let mut hits = 0;
        for seed in 0..40 {
            mpc_instances::fill_instance(seed, mpc.input_mut(), dt);
            mpc.solve().unwrap();
            let mut from_active_set = false;
            let info = allocation_counter::measure(|| {
                from_active_set = mpc.solve().unwrap().from_active_set;
            });
            let expected = if from_active_set {
                0
            } else {
                CLARABEL_ALLOCATIONS_PER_SOLVE
            };
            assert_eq!(
                info.count_total, expected,
                "{formulation:?} instance {seed}"
            );
            assert_eq!(info.count_current, 0, "{formulation:?} {seed} leaked");
            hits += usize::from(from_active_set);
        }
        // Degenerate rows (multiplier and slack both near zero) can make the guess fail; the
        // repeated instance must still be answered from it in most cases. The condensed QP's
        // dense, badly conditioned KKT system rarely refines to the acceptance tolerance
        // (docs/mpc_qp.md), so it only has to be allocation-free when it is.
        let least = if formulation == MpcFormulation::Condensed {
            1
        } else {
            32
        };
        assert!(
            hits >= least,
            "{formulation:?}: {hits} of 40 from the active set"
        );
    }
}

/// The receding-horizon sequence of the benchmark, solved in order by the default MPC (sparse,
/// predicted active set): after a warm-up most solves come from the active set and allocate
/// nothing; the others allocate clarabel's fixed amount.
#[test]
fn a_receding_sequence_allocates_only_clarabels_amount_on_its_interior_point_solves() {
    let mut mpc = Mpc::new(MpcConfig::default()).unwrap();
    let dt = mpc.config().dt;
    // The contact schedule's phase at the re-solves drifts through every offset (16 ms does not
    // divide the 0.34 s period), so the warm-up is long enough to build every pattern.
    for step in 0..1000 {
        mpc_instances::fill_receding(step, mpc.input_mut(), dt);
        mpc.solve().unwrap();
    }
    let mut hits = 0;
    let mut first_uses = 0;
    for step in 1000..1200 {
        mpc_instances::fill_receding(step, mpc.input_mut(), dt);
        let builds = mpc.cache_stats().unwrap().builds;
        let mut from_active_set = false;
        let info = allocation_counter::measure(|| {
            from_active_set = mpc.solve().unwrap().from_active_set;
        });
        if mpc.cache_stats().unwrap().builds > builds {
            // A pattern seen for the first time (a contact switch falling on a step boundary
            // within rounding): building its solver allocates, as documented.
            first_uses += 1;
            continue;
        }
        let expected = if from_active_set {
            0
        } else {
            CLARABEL_ALLOCATIONS_PER_SOLVE
        };
        assert_eq!(info.count_total, expected, "step {step}");
        assert_eq!(info.count_current, 0, "step {step} leaked");
        hits += usize::from(from_active_set);
    }
    // The phase drifts through ever new rounding cases; most solves must still be steady state.
    assert!(
        first_uses < 20,
        "{first_uses} new patterns after the warm-up"
    );
    println!(
        "receding sequence: {hits} of 200 solves from the active set, {first_uses} first uses"
    );
    assert!(hits >= 100, "{hits} of 200 from the active set");
}
