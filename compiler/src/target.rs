//! Target profiles: how many clock cycles each kind of operation costs on a processor,
//! so an op count can be turned into a time per servo cycle.
//!
//! The estimate is deliberately simple — a weighted sum of the counts, with no
//! pipelining, memory or call overhead — because that is how TN 1255 sizes its laws
//! (§8.3: "60 cycles per multiply and 20 cycles per addition" on an MC68020). It says
//! whether a law fits a processor with room to spare, not how long it really takes.

use crate::counts::OpCounts;
use serde::Serialize;

/// Cycles per operation of each kind (fractions allow throughput figures).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Cycles {
    pub mul: f64,
    pub add: f64,
    pub div: f64,
    pub sqrt: f64,
    pub transcendental: f64,
    pub cmp: f64,
    pub select: f64,
    pub fma: f64,
    pub other: f64,
}

/// A processor profile for time budgets (`budget 0.5 ms on mc68020;`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Target {
    /// The name laws use after `on`.
    pub name: &'static str,
    pub description: &'static str,
    pub clock_hz: f64,
    pub cycles: Cycles,
}

/// The MC68020 at 20 MHz of TN 1255. Multiply and add are the note's figures; the
/// others are MC68881 coprocessor timings rounded from its user's manual (FDIV ≈ 103,
/// FSQRT ≈ 107, FSIN/FETOX/FLOGN ≈ 390–530, FCMP ≈ 33, FABS/FNEG ≈ 35 clocks), with a
/// select taken as a compare-free branch plus move.
static MC68020: Target = Target {
    name: "mc68020",
    description: "Motorola MC68020 at 20 MHz (TN 1255 figures: 60 cycles a multiply, \
                  20 an add; other operations from MC68881 timings)",
    clock_hz: 20e6,
    cycles: Cycles {
        mul: 60.0,
        add: 20.0,
        div: 100.0,
        sqrt: 110.0,
        transcendental: 450.0,
        cmp: 30.0,
        select: 20.0,
        fma: 80.0,
        other: 20.0,
    },
};

/// A 3 GHz out-of-order x86-64/AArch64 core. Reciprocal-throughput-like figures for
/// scalar double precision, a rough estimate only: independent multiplies and adds
/// issue two a cycle, divides and square roots are partly pipelined, a libm call is a
/// few tens of cycles.
static MODERN: Target = Target {
    name: "modern",
    description: "a 3 GHz out-of-order core (rough throughput estimate: mul/add 0.5, \
                  div 4, sqrt 6, libm call 20 cycles)",
    clock_hz: 3e9,
    cycles: Cycles {
        mul: 0.5,
        add: 0.5,
        div: 4.0,
        sqrt: 6.0,
        transcendental: 20.0,
        cmp: 0.5,
        select: 0.5,
        fma: 0.5,
        other: 0.5,
    },
};

static ALL: [&Target; 2] = [&MC68020, &MODERN];

impl Target {
    /// Every built-in target, in a fixed order.
    pub fn all() -> &'static [&'static Target] {
        &ALL
    }

    /// The built-in target called `name`.
    pub fn by_name(name: &str) -> Option<&'static Target> {
        ALL.iter().copied().find(|t| t.name == name)
    }

    /// The built-in MC68020 profile.
    pub fn mc68020() -> &'static Target {
        &MC68020
    }

    /// The built-in modern-core profile.
    pub fn modern() -> &'static Target {
        &MODERN
    }

    /// The names of all built-in targets, comma-separated, for messages.
    pub fn names() -> String {
        ALL.iter().map(|t| t.name).collect::<Vec<_>>().join(", ")
    }

    /// Cycles the counted operations take on this target.
    pub fn cycles_for(&self, c: &OpCounts) -> f64 {
        let k = &self.cycles;
        c.mul as f64 * k.mul
            + c.add as f64 * k.add
            + c.div as f64 * k.div
            + c.sqrt as f64 * k.sqrt
            + c.transcendental as f64 * k.transcendental
            + c.cmp as f64 * k.cmp
            + c.select as f64 * k.select
            + c.fma as f64 * k.fma
            + c.other as f64 * k.other
    }
}

/// The estimated cycles and seconds per servo cycle of `counts` on `target`.
pub fn estimate(counts: &OpCounts, target: &Target) -> (f64, f64) {
    let cycles = target.cycles_for(counts);
    (cycles, cycles / target.clock_hz)
}
