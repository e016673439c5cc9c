//! After start-up a servo cycle allocates nothing: `ServoLevel::step` on the
//! Panda (7 joints) for pd, computed_torque and operational_space, with points
//! arriving every 10 ms and the model updated every 5 cycles. A counting global
//! allocator counts only on this thread and only inside `step`.

#[path = "servo_util.rs"]
mod util;

use servolaw_runtime::world_model::feed::Sample;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use util::*;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: forwards every call unchanged to the system allocator; the counting
// touches only const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as our caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as our caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as our caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

fn note() {
    let _ = ARMED.try_with(|a| {
        if a.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs 2000 closed-loop cycles of `law` and counts allocations inside `step`.
fn count_steps(law_name: &str, world: bool) -> u64 {
    let mut s = servo(law_name);
    let mut p = plant();
    let x0 = [0.4, 0.0, 0.5, 0.0, 0.0, 0.0];
    let mut total = 0;
    for k in 0..2000u64 {
        if world {
            if k.is_multiple_of(10) {
                let t = (k + 10) as f64 * s.period();
                let mut x = x0;
                x[0] += 0.01 * t;
                let mut cmd = world_point(law_name, t, &x);
                cmd.time_stamp.synch_flag = k == 0;
                s.submit(&cmd).expect("world point");
            }
        } else {
            feed_points(&mut s, law_name, k);
        }
        let t = k as f64 * s.period();
        let (q, qd, w) = sample(&p);
        let smp = Sample {
            q: &q,
            qd: &qd,
            wrench: w,
            tau_theta: None,
            fresh: true,
        };
        COUNT.with(|c| c.set(0));
        ARMED.with(|a| a.set(true));
        let mut tau = [0.0; 7];
        tau.copy_from_slice(&s.step(t, &smp).tau);
        ARMED.with(|a| a.set(false));
        let n = COUNT.with(|c| c.get());
        if k >= 2 {
            total += n;
        }
        p.step(&tau, s.period()).expect("plant");
    }
    total
}

#[test]
fn alloc_free_cycles_pd() {
    assert_eq!(count_steps("pd", false), 0);
}

#[test]
fn alloc_free_cycles_computed_torque() {
    assert_eq!(count_steps("computed_torque", false), 0);
}

#[test]
fn alloc_free_cycles_operational_space() {
    assert_eq!(count_steps("operational_space", true), 0);
}
