//! JIT kernels against the same laws hand-written with nalgebra fixed-size types, and
//! against the reference interpreter, in one run (the machines are noisy: compare the
//! medians of one run, not absolute times across runs).
//!
//! `cargo bench -p servolaw-compiler --bench kernels` — laws: the reformulated operational-space law at 6 and
//! 7 joints, computed torque at 7, PID at 6.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servolaw_compiler::ir::Layout;
use servolaw_compiler::pipeline::{compile, Options, Sources};
use servolaw_compiler::{Interpreter, Kernel};
use std::hint::black_box;

const SETS: usize = 64;

fn program(file: &str, n: usize) -> servolaw_compiler::ir::Program {
    let path = format!("{}/../algorithms/{file}.law", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("shipped law");
    let src = Sources::new(&path, &text, servolaw_stdlib::SOURCES);
    let mut options = Options::default();
    options.sizes.insert("n".into(), n);
    compile(&src, &options)
        .expect("shipped laws compile")
        .program
}

/// Random input buffers for a layout (values in [-1, 1]).
fn inputs(layout: &Layout, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    (0..SETS)
        .map(|_| {
            (0..layout.input_len)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect()
        })
        .collect()
}

fn slot<'a>(layout: &Layout, buf: &'a [f64], name: &str) -> &'a [f64] {
    let s = layout.input(name).expect("port");
    &buf[s.offset as usize..(s.offset + s.len) as usize]
}

fn vecn<const N: usize>(l: &Layout, b: &[f64], name: &str) -> SVector<f64, N> {
    SVector::from_column_slice(slot(l, b, name))
}

fn matn<const R: usize, const C: usize>(l: &Layout, b: &[f64], name: &str) -> SMatrix<f64, R, C> {
    SMatrix::from_row_slice(slot(l, b, name))
}

/// A block-diagonal selection matrix as its two 3×3 blocks.
fn blocks(l: &Layout, b: &[f64], name: &str) -> (Matrix3<f64>, Matrix3<f64>) {
    let w = slot(l, b, name);
    (
        Matrix3::from_row_slice(&w[..9]),
        Matrix3::from_row_slice(&w[9..]),
    )
}

fn blockmul(s: &(Matrix3<f64>, Matrix3<f64>), v: &Vector6<f64>) -> Vector6<f64> {
    let top = s.0 * Vector3::new(v[0], v[1], v[2]);
    let bot = s.1 * Vector3::new(v[3], v[4], v[5]);
    Vector6::new(top[0], top[1], top[2], bot[0], bot[1], bot[2])
}

/// The operational-space law's inputs as a hand-written controller would hold them.
struct OpSpace<const N: usize> {
    zd: Vector6<f64>,
    zd_dot: Vector6<f64>,
    zd_ddot: Vector6<f64>,
    fd: Vector6<f64>,
    s: (Matrix3<f64>, Matrix3<f64>),
    sp: (Matrix3<f64>, Matrix3<f64>),
    kp: Vector6<f64>,
    kv: Vector6<f64>,
    kpf: Vector6<f64>,
    kvf: Vector6<f64>,
    z: Vector6<f64>,
    z_dot: Vector6<f64>,
    f_z: Vector6<f64>,
    j: SMatrix<f64, 6, N>,
    lambda: SMatrix<f64, 6, 6>,
    b: SVector<f64, N>,
    g: SVector<f64, N>,
}

impl<const N: usize> OpSpace<N> {
    fn from(l: &Layout, w: &[f64]) -> Self {
        OpSpace {
            zd: vecn(l, w, "zd"),
            zd_dot: vecn(l, w, "zd_dot"),
            zd_ddot: vecn(l, w, "zd_ddot"),
            fd: vecn(l, w, "fd"),
            s: blocks(l, w, "S"),
            sp: blocks(l, w, "Sp"),
            kp: vecn(l, w, "Kp"),
            kv: vecn(l, w, "Kv"),
            kpf: vecn(l, w, "Kpf"),
            kvf: vecn(l, w, "Kvf"),
            z: vecn(l, w, "z"),
            z_dot: vecn(l, w, "z_dot"),
            f_z: vecn(l, w, "f_z"),
            j: matn(l, w, "J"),
            lambda: matn(l, w, "Lambda"),
            b: vecn(l, w, "b"),
            g: vecn(l, w, "g"),
        }
    }

    /// Jᵀ{S[f_d + K_pf(f_d − f_x)] + Λ(S K_vf ẋ + S′[K_p(x_d − x) + K_v(ẋ_d − ẋ) + ẍ_d])} + b + g
    fn tau(&self) -> SVector<f64, N> {
        let force = self.fd + self.kpf.component_mul(&(self.fd - self.f_z));
        let motion = self.kp.component_mul(&(self.zd - self.z))
            + self.kv.component_mul(&(self.zd_dot - self.z_dot))
            + self.zd_ddot;
        let inner =
            blockmul(&self.s, &self.kvf.component_mul(&self.z_dot)) + blockmul(&self.sp, &motion);
        let braces = blockmul(&self.s, &force) + self.lambda * inner;
        self.j.transpose() * braces + self.b + self.g
    }
}

fn bench_opspace<const N: usize>(c: &mut Criterion, name: &str) {
    let p = program("operational_space", N);
    let mut rng = ChaCha8Rng::seed_from_u64(N as u64);
    let sets = inputs(&p.layout, &mut rng);
    let hand: Vec<OpSpace<N>> = sets.iter().map(|w| OpSpace::from(&p.layout, w)).collect();
    run_group(c, name, &p, &sets, |i| black_box(&hand[i]).tau());
}

fn bench_computed_torque(c: &mut Criterion) {
    const N: usize = 7;
    let p = program("computed_torque", N);
    let mut rng = ChaCha8Rng::seed_from_u64(70);
    let sets = inputs(&p.layout, &mut rng);
    type V = SVector<f64, N>;
    let l = &p.layout;
    let hand: Vec<[V; 9]> = sets
        .iter()
        .map(|w| {
            [
                "zd",
                "zd_dot",
                "zd_ddot",
                "Kp",
                "Kv",
                "z",
                "z_dot",
                "tau_cent",
                "tau_gravity",
            ]
            .map(|n| vecn::<N>(l, w, n))
        })
        .collect();
    let m: Vec<SMatrix<f64, N, N>> = sets.iter().map(|w| matn(l, w, "M")).collect();
    run_group(c, "computed_torque_7", &p, &sets, |i| {
        let [zd, zd_dot, zd_ddot, kp, kv, z, z_dot, cent, grav] = black_box(&hand[i]);
        let servo = kp.component_mul(&(zd - z)) + kv.component_mul(&(zd_dot - z_dot)) + zd_ddot;
        black_box(&m[i]) * servo + cent + grav
    });
}

fn bench_pid(c: &mut Criterion) {
    const N: usize = 6;
    let p = program("pid", N);
    let mut rng = ChaCha8Rng::seed_from_u64(60);
    let sets = inputs(&p.layout, &mut rng);
    let l = &p.layout;
    let hand: Vec<[SVector<f64, N>; 8]> = sets
        .iter()
        .map(|w| {
            ["zd", "zd_dot", "zd_ddot", "Kp", "Kv", "Ki", "z", "z_dot"].map(|n| vecn::<N>(l, w, n))
        })
        .collect();
    let dt = 1.0 / p.rate_hz;
    let mut sum = SVector::<f64, N>::zeros();
    run_group(c, "pid_6", &p, &sets, move |i| {
        let [zd, zd_dot, zd_ddot, kp, kv, ki, z, z_dot] = black_box(&hand[i]);
        let e = zd - z;
        sum += e * dt;
        kp.component_mul(&e)
            + kv.component_mul(&(zd_dot - z_dot))
            + ki.component_mul(&sum)
            + zd_ddot
    });
}

/// Times the JIT kernel, the nalgebra version and the interpreter on the same inputs.
fn run_group<R>(
    c: &mut Criterion,
    name: &str,
    p: &servolaw_compiler::ir::Program,
    sets: &[Vec<f64>],
    mut hand: impl FnMut(usize) -> R,
) {
    let kernel = Kernel::compile(p).expect("kernel");
    let mut interp = Interpreter::new(p).expect("interpreter");
    let mut state = p.layout.state_init.clone();
    let mut out = vec![0.0; p.layout.output_len as usize];
    let mut g = c.benchmark_group(name);
    let mut i = 0;
    g.bench_function(BenchmarkId::new("jit", ""), |b| {
        b.iter(|| {
            i = (i + 1) % SETS;
            kernel.eval(black_box(&sets[i]), &mut state, &mut out).ok();
            black_box(&out);
        })
    });
    g.bench_function(BenchmarkId::new("nalgebra", ""), |b| {
        b.iter(|| {
            i = (i + 1) % SETS;
            black_box(hand(i));
        })
    });
    g.bench_function(BenchmarkId::new("interp", ""), |b| {
        b.iter(|| {
            i = (i + 1) % SETS;
            interp.eval(black_box(&sets[i]), &mut state, &mut out).ok();
            black_box(&out);
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_opspace::<6>(c, "operational_space_6");
    bench_opspace::<7>(c, "operational_space_7");
    bench_computed_torque(c);
    bench_pid(c);
}

criterion_group!(kernels, benches);
criterion_main!(kernels);
