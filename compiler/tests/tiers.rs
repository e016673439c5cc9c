//! Both JIT tiers agree bit for bit with the interpreter on random IR programs fed
//! special values, before and after `optimize`; and they really are different
//! machine code (else the quick tier would buy nothing).

mod common;

use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servolaw_compiler::{jit, optimize, Kernel, Tier};

#[test]
fn tiers_agree_with_the_interpreter_on_2000_random_programs() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7133_1255);
    for case in 0..2000 {
        let size = rng.random_range(4..40);
        let mut p = random_program(&mut rng, size);
        if case % 2 == 1 {
            p = optimize(p);
        }
        let cycles: Vec<Vec<f64>> = (0..3)
            .map(|_| random_vec(&mut rng, p.layout.input_len))
            .collect();
        let state0 = random_vec(&mut rng, p.layout.state_len);
        let reference = trace(&p, None, &cycles, &state0);
        for tier in Tier::ALL {
            let k = Kernel::compile_tier(&p, tier).unwrap_or_else(|e| panic!("case {case}: {e}"));
            assert_eq!(k.tier(), tier);
            let got = trace(&p, Some(&k), &cycles, &state0);
            assert!(
                same_all(&reference, &got),
                "case {case}: {tier:?} differs\n{p:#?}\n{cycles:?}\n{reference:?}\n{got:?}"
            );
        }
    }
}

/// A program with more live values than registers (40 products, all computed
/// before they are summed in reverse): the two allocators must differ.
#[test]
fn tiers_allocate_registers_differently() {
    use servolaw_compiler::ir::BinaryOp::{Add, Mul};
    let mut b = B::new(40, 0, 1);
    let xs: Vec<_> = (0..40).map(|i| b.input(i)).collect();
    let products: Vec<_> = (0..40)
        .map(|i| b.bin(Mul, xs[i], xs[(i * 7 + 3) % 40]))
        .collect();
    let mut acc = b.c(0.0);
    for &m in products.iter().rev() {
        acc = b.bin(Add, acc, m);
    }
    b.out(0, acc);
    let p = b.finish();
    let quick = jit::disasm_tier(&p, Tier::Quick).unwrap();
    let opt = jit::disasm_tier(&p, Tier::Optimised).unwrap();
    assert_ne!(quick, opt, "the tiers produced the same machine code");
    assert_eq!(
        jit::disasm(&p).unwrap(),
        opt,
        "disasm shows the optimised tier"
    );
}
