//! The JIT's two-lane packing ([`servolaw_compiler::jit::slp`]) against the reference
//! interpreter: random programs shaped like lowered vector and matrix code — adjacent
//! and strided input words, elementwise chains, swapped and broadcast lanes,
//! matrix–vector products whose rows are neighbouring words or strided, state read at the top and written
//! at the bottom, outputs stored in any order — fed NaN, infinities, signed zeros and
//! subnormals. The JIT must agree bit for bit (any NaN equals any NaN), and the plans
//! must really use every kind of operand, or the test would prove nothing.

mod common;

use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servolaw_compiler::ir::{BinaryOp, CmpOp, Inst, Program, UnaryOp, Value};
use servolaw_compiler::jit::slp::{self, Operand, StoreRole};
use servolaw_compiler::{verify, Kernel};

const INPUTS: u32 = 96;

/// A random program over vectors of length `n`, built word by word as lowering does.
fn vector_program(rng: &mut impl Rng, n: usize) -> Program {
    let state = n as u32;
    let mut b = B::new(INPUTS, state, 2 * n as u32);
    let mut vecs: Vec<Vec<Value>> = Vec::new();
    // State is read before anything is stored (the IR's rule).
    vecs.push((0..state).map(|k| b.state(k)).collect());
    for _ in 0..rng.random_range(2..5) {
        vecs.push(input_vector(rng, &mut b, n, 1));
    }
    for step in 0..rng.random_range(3..12) {
        let v = vector_step(rng, &mut b, &vecs, n);
        if rng.random_bool(0.3) {
            b.name(&format!("v{step}"), v.clone());
        }
        vecs.push(v);
    }
    let out = vecs[vecs.len() - 1].clone();
    let other = vecs[rng.random_range(1..vecs.len())].clone();
    let mut order: Vec<usize> = (0..n).collect();
    if rng.random_bool(0.3) {
        order.reverse();
    }
    for &k in &order {
        b.out(k as u32, out[k]);
        b.out((n + k) as u32, other[k]);
    }
    let next = vecs[rng.random_range(1..vecs.len())].clone();
    for (k, v) in next.into_iter().enumerate() {
        b.set_state(k as u32, v);
    }
    b.finish()
}

/// `n` input words from a random base with the given stride.
fn input_vector(rng: &mut impl Rng, b: &mut B, n: usize, stride: u32) -> Vec<Value> {
    let base = rng.random_range(0..INPUTS - stride * n as u32);
    (0..n as u32).map(|k| b.input(base + stride * k)).collect()
}

/// One vector operation on earlier vectors.
fn vector_step(rng: &mut impl Rng, b: &mut B, vecs: &[Vec<Value>], n: usize) -> Vec<Value> {
    let pick = |rng: &mut dyn rand::RngCore| vecs[rng.random_range(0..vecs.len())].clone();
    let ops = [
        BinaryOp::Add,
        BinaryOp::Sub,
        BinaryOp::Mul,
        BinaryOp::Div,
        BinaryOp::Max,
    ];
    match rng.random_range(0..9) {
        0..=2 => {
            let (x, y) = (pick(rng), pick(rng));
            let op = ops[rng.random_range(0..ops.len())];
            (0..n).map(|k| b.bin(op, x[k], y[k])).collect()
        }
        3 => {
            let x = pick(rng);
            let op =
                [UnaryOp::Neg, UnaryOp::Abs, UnaryOp::Sqrt, UnaryOp::Sin][rng.random_range(0..4)];
            (0..n).map(|k| b.un(op, x[k])).collect()
        }
        4 => {
            // Lanes swapped in pairs, or one word broadcast.
            let (x, y) = (pick(rng), pick(rng));
            let j = rng.random_range(0..n);
            let swap = rng.random_bool(0.5);
            (0..n)
                .map(|k| {
                    let xk = if swap { x[(k ^ 1).min(n - 1)] } else { x[j] };
                    b.bin(BinaryOp::Mul, xk, y[k])
                })
                .collect()
        }
        5 => {
            // A strided input (a matrix column) or a constant vector.
            let x = pick(rng);
            let y = if rng.random_bool(0.5) {
                let stride = rng.random_range(2..8);
                input_vector(rng, b, n, stride)
            } else {
                let c = b.c(random_f64(rng));
                vec![c; n]
            };
            (0..n).map(|k| b.bin(BinaryOp::Sub, x[k], y[k])).collect()
        }
        6 | 7 => {
            let x = pick(rng);
            matvec(rng, b, &x, n)
        }
        _ => {
            let (x, y) = (pick(rng), pick(rng));
            (0..n)
                .map(|k| {
                    let c = b.cmp(CmpOp::Lt, x[k], y[k]);
                    b.select(c, x[k], y[k])
                })
                .collect()
        }
    }
}

/// `A x` for an n×n input matrix whose rows are neighbouring words, or `Aᵀ x`, each row
/// summed left to right.
fn matvec(rng: &mut impl Rng, b: &mut B, x: &[Value], n: usize) -> Vec<Value> {
    let base = rng.random_range(0..INPUTS - (n * n) as u32);
    let transposed = rng.random_bool(0.5);
    (0..n)
        .map(|i| {
            let mut acc: Option<Value> = None;
            for (m, &xm) in x.iter().enumerate() {
                let (r, c) = if transposed { (m, i) } else { (i, m) };
                let a = b.input(base + (r * n + c) as u32);
                let t = b.bin(BinaryOp::Mul, a, xm);
                acc = Some(match acc {
                    Some(s) => b.bin(BinaryOp::Add, s, t),
                    None => t,
                });
            }
            acc.expect("n > 0")
        })
        .collect()
}

/// What the plans used, summed over all programs.
#[derive(Default, Debug)]
struct Coverage {
    packs: usize,
    pack_operands: usize,
    splats: usize,
    gathers: usize,
    /// Gathers of two lanes of packs (one shuffle), as row sums of products paired
    /// along the rows take them.
    shuffles: usize,
    store_pairs: usize,
}

fn cover(p: &Program, c: &mut Coverage) {
    let plan = slp::plan(p);
    for (id, [a, _]) in plan.packs() {
        c.packs += 1;
        let arity = p.insts[a.0 as usize].args().count();
        for k in 0..arity {
            match plan.operand(p, id, k) {
                Some(Operand::Pack(_)) => c.pack_operands += 1,
                Some(Operand::Splat(_)) => c.splats += 1,
                Some(Operand::Gather(x, y)) => {
                    c.gathers += 1;
                    if plan.lane(x).is_some() && plan.lane(y).is_some() {
                        c.shuffles += 1;
                    }
                }
                None => {}
            }
        }
    }
    c.store_pairs += (0..p.insts.len())
        .filter(|&i| matches!(plan.store_role(i), StoreRole::Pair { .. }))
        .count();
}

#[test]
fn packed_kernels_agree_with_the_interpreter_on_2000_vector_programs() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x51f2);
    let mut coverage = Coverage::default();
    for case in 0..2000 {
        let n = rng.random_range(1..9);
        let p = vector_program(&mut rng, n);
        verify(&p).unwrap_or_else(|e| panic!("case {case}: bad program: {e}"));
        cover(&p, &mut coverage);
        let cycles: Vec<Vec<f64>> = (0..3).map(|_| random_vec(&mut rng, INPUTS)).collect();
        let state0 = random_vec(&mut rng, p.layout.state_len);
        let k = Kernel::compile(&p).unwrap_or_else(|e| panic!("case {case}: {e}"));
        let (want, got) = (
            trace(&p, None, &cycles, &state0),
            trace(&p, Some(&k), &cycles, &state0),
        );
        let agree = same_all(&want, &got);
        assert!(agree, "case {case}: JIT differs\n{p}\n{want:?}\n{got:?}");
    }
    let c = &coverage;
    assert!(
        c.packs > 20_000
            && c.pack_operands > 20_000
            && c.splats > 5_000
            && c.gathers > 5_000
            && c.shuffles > 800
            && c.store_pairs > 2_000,
        "the programs hardly exercised packing: {c:?}"
    );
}

/// `y = A (2x)` for a 4×4 `A` whose entry (i, k) is input word `word(i, k)` and `x` in
/// words 16..20, each row summed left to right; the program and its four row sums.
fn four_by_four_product(word: impl Fn(u32, u32) -> u32) -> (Program, Vec<Value>) {
    let mut b = B::new(20, 0, 4);
    let x: Vec<Value> = (16..20).map(|k| b.input(k)).collect();
    let two = b.c(2.0);
    let x2: Vec<Value> = x.iter().map(|&w| b.bin(BinaryOp::Mul, w, two)).collect();
    b.name("x2", x2.clone());
    let mut rows = Vec::new();
    for i in 0..4 {
        let mut acc: Option<Value> = None;
        for (k, &xk) in x2.iter().enumerate() {
            let a = b.input(word(i, k as u32));
            let t = b.bin(BinaryOp::Mul, a, xk);
            acc = Some(acc.map_or(t, |s| b.bin(BinaryOp::Add, s, t)));
        }
        rows.push(acc.expect("four products"));
    }
    for (i, &r) in rows.iter().enumerate() {
        b.out(i as u32, r);
    }
    (b.finish(), rows)
}

/// The kernel of `p` agrees bit for bit with the interpreter on 200 random input sets.
fn agrees_on_random_inputs(p: &Program, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let k = Kernel::compile(p).expect("compiles");
    for _ in 0..200 {
        let cycles = vec![random_vec(&mut rng, 20)];
        let (want, got) = (
            trace(p, None, &cycles, &[]),
            trace(p, Some(&k), &cycles, &[]),
        );
        assert!(same_all(&want, &got), "{want:?} vs {got:?}");
    }
}

/// `y = Jᵀ x` for a column-major 4×4 `J` (row i of `Jᵀ` is column i of `J`: words
/// `4i .. 4i+3`) and a packed `x`: the products pair along the rows (neighbouring
/// words), the row sums pair across rows, and the kernel still sums every row left to
/// right, as the interpreter does.
#[test]
fn transposed_products_pair_along_rows_and_sum_in_order() {
    let (p, _) = four_by_four_product(|i, k| i * 4 + k);
    let plan = slp::plan(&p);
    let along = plan.packs().any(|(_, [a, b])| {
        let loads = |v: Value| match p.insts[v.0 as usize] {
            Inst::Binary {
                op: BinaryOp::Mul,
                lhs,
                ..
            } => match p.insts[lhs.0 as usize] {
                Inst::Load { offset, .. } => Some(offset),
                _ => None,
            },
            _ => None,
        };
        matches!((loads(a), loads(b)), (Some(i), Some(j)) if j == i + 1 && i < 16)
    });
    assert!(along, "no products paired along a row:\n{p}");
    agrees_on_random_inputs(&p, 4);
}

/// `y = M x` for a column-major 4×4 `M` (word `4k + i` holds M[i, k]) and a packed `x`:
/// rows i and i+1 pair across, each pair of products reading two neighbouring words of
/// `M` (one vector load) and x[k] in both lanes, so no operand is gathered from two
/// places; every row is still summed left to right, as the interpreter does.
#[test]
fn column_major_products_pair_across_rows_without_gathers() {
    let (p, rows) = four_by_four_product(|i, k| k * 4 + i);
    let plan = slp::plan(&p);
    let (l0, l1) = (plan.lane(rows[0]), plan.lane(rows[1]));
    assert!(
        matches!((l0, l1), (Some(a), Some(b)) if a.pack == b.pack),
        "rows 0 and 1 are not one pack:\n{p}"
    );
    let mut gathers = 0;
    for (id, [a, _]) in plan.packs() {
        for k in 0..p.insts[a.0 as usize].args().count() {
            if let Some(Operand::Gather(..)) = plan.operand(&p, id, k) {
                gathers += 1;
            }
        }
    }
    assert_eq!(gathers, 0, "gathered operands in:\n{p}");
    agrees_on_random_inputs(&p, 5);
}

#[test]
fn plans_pair_only_same_operations_with_independent_lanes() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x51f3);
    for case in 0..300 {
        let n = rng.random_range(1..9);
        let p = vector_program(&mut rng, n);
        let plan = slp::plan(&p);
        for (_, [a, b]) in plan.packs() {
            let (ia, ib) = (p.insts[a.0 as usize], p.insts[b.0 as usize]);
            let same_op = match (ia, ib) {
                (Inst::Binary { op, .. }, Inst::Binary { op: op2, .. }) => op == op2,
                (Inst::Unary { op, .. }, Inst::Unary { op: op2, .. }) => op == op2,
                (
                    Inst::Load { buf, offset },
                    Inst::Load {
                        buf: b2,
                        offset: o2,
                    },
                ) => buf == b2 && o2 == offset + 1,
                _ => false,
            };
            assert!(same_op, "case {case}: {ia:?} paired with {ib:?}");
            assert!(
                !depends_on(&p, b, a) && !depends_on(&p, a, b),
                "case {case}: lanes {a:?} and {b:?} depend on each other"
            );
        }
    }
}

/// Whether `x` is computed from `y`.
fn depends_on(p: &Program, x: Value, y: Value) -> bool {
    let mut stack = vec![x];
    let mut seen = vec![false; p.insts.len()];
    while let Some(v) = stack.pop() {
        if v == y {
            return true;
        }
        if !std::mem::replace(&mut seen[v.0 as usize], true) {
            stack.extend(p.insts[v.0 as usize].args());
        }
    }
    false
}
