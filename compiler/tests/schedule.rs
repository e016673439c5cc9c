//! The demand-order schedule changes where values are computed, never what: on random
//! programs (special values included) the scheduled program verifies, stores the same
//! words in the same order, and computes the same bits on the interpreter and the JIT.

mod common;

use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servolaw_compiler::ir::{Inst, Program};
use servolaw_compiler::passes::schedule::schedule;
use servolaw_compiler::{optimize, verify, Kernel};

/// The (buffer, offset) of every store, in order.
fn stores(p: &Program) -> Vec<String> {
    p.insts
        .iter()
        .filter_map(|i| match i {
            Inst::Store { buf, offset, .. } => Some(format!("{buf:?}[{offset}]")),
            _ => None,
        })
        .collect()
}

#[test]
fn schedule_keeps_results_and_store_order_on_3000_random_programs() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5c4e_d01e);
    let (mut moved, mut reloaded) = (0usize, 0usize);
    for case in 0..3_000 {
        let size = rng.random_range(4..40);
        let p = optimize(random_program(&mut rng, size));
        let q = schedule(p.clone());
        verify(&q).unwrap_or_else(|e| panic!("case {case}: schedule broke the IR: {e}\n{p}\n{q}"));
        assert_eq!(stores(&p), stores(&q), "case {case}: store order changed");
        assert_eq!(q.insts.len(), q.spans.len(), "case {case}: side tables");
        assert_eq!(q.insts.len(), q.term_of.len(), "case {case}: side tables");
        moved += usize::from(p.insts != q.insts);
        reloaded += usize::from(q.insts.len() > p.insts.len());
        let cycles: Vec<Vec<f64>> = (0..3)
            .map(|_| random_vec(&mut rng, p.layout.input_len))
            .collect();
        let state0 = random_vec(&mut rng, p.layout.state_len);
        let want = trace(&p, None, &cycles, &state0);
        assert!(
            same_all(&want, &trace(&q, None, &cycles, &state0)),
            "case {case}: schedule changed results\n{p}\n{q}"
        );
        if case % 8 == 0 {
            let k = Kernel::compile(&q).expect("scheduled programs compile");
            assert!(
                same_all(&want, &trace(&q, Some(&k), &cycles, &state0)),
                "case {case}: JIT of the schedule differs"
            );
        }
    }
    // The generator's programs must exercise both moves and reloads for this to test them.
    assert!(
        moved > 300 && reloaded > 300,
        "moved {moved}, reloaded {reloaded}"
    );
}
