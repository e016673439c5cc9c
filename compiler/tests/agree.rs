//! Randomised agreement: the JIT agrees with the interpreter bit for bit, and
//! `optimize` never changes what the interpreter computes, over 10 000 random programs
//! fed special values (NaN, ±∞, ±0, subnormals) and ordinary ones.

mod common;

use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servolaw_compiler::{optimize, verify, Kernel};

#[test]
fn jit_and_optimizer_agree_with_interpreter_on_10000_random_programs() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5e40_1255);
    for case in 0..10_000 {
        let size = rng.random_range(4..28);
        let p = random_program(&mut rng, size);
        verify(&p).unwrap_or_else(|e| panic!("case {case}: generator made a bad program: {e}"));
        let cycles: Vec<Vec<f64>> = (0..3)
            .map(|_| random_vec(&mut rng, p.layout.input_len))
            .collect();
        let state0 = random_vec(&mut rng, p.layout.state_len);
        let reference = trace(&p, None, &cycles, &state0);

        let k = Kernel::compile(&p).unwrap_or_else(|e| panic!("case {case}: {e}\n{p:#?}"));
        let jit = trace(&p, Some(&k), &cycles, &state0);
        assert!(
            same_all(&reference, &jit),
            "case {case}: JIT differs\n{p:#?}\n{cycles:?}\n{reference:?}\n{jit:?}"
        );

        let q = optimize(p.clone());
        verify(&q).unwrap_or_else(|e| panic!("case {case}: optimize broke the IR: {e}"));
        assert!(
            q.insts.len() <= p.insts.len(),
            "case {case}: optimize grew the program"
        );
        let opt = trace(&q, None, &cycles, &state0);
        assert!(
            same_all(&reference, &opt),
            "case {case}: optimize changed results\n{p:#?}\n{q:#?}\n{cycles:?}"
        );
        if case % 8 == 0 {
            let kq = Kernel::compile(&q).expect("optimized programs compile");
            assert!(
                same_all(&reference, &trace(&q, Some(&kq), &cycles, &state0)),
                "case {case}: JIT of optimized differs"
            );
        }
    }
}

#[test]
fn optimize_reaches_a_fixed_point() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..500 {
        let size = rng.random_range(4..40);
        let q = optimize(random_program(&mut rng, size));
        let r = optimize(q.clone());
        assert_eq!(
            format!("{q:?}"),
            format!("{r:?}"),
            "case {case}: second optimize changed the program"
        );
    }
}
