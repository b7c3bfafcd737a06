//! Checks that every [`ControlLaw`] must pass, for the tests of each law (the paper's, the blend, the
//! rivals): call them from a law's tests with a few sensed states it can act on.
//!
//! - [`check_output_is_pure`]: `output` twice at one state gives identical torques and signals, also
//!   after an output at another state in between (scratch from one call does not leak into the next);
//! - [`check_update_ignores_output`]: a law's state after `update` does not depend on how often `output`
//!   was called before it (a continuous servo calls it at every integrator stage, rejected ones too);
//! - [`check_allocation_free`]: neither `output` nor `update` touches the heap once the law is built,
//!   counted by a [`CountingAllocator`] that the test binary installs as its global allocator;
//! - [`check_failure_leaves_tau`]: a failed `output` (a NaN or infinite reading, or a torque that
//!   overflows) writes nothing into `tau`, and the law goes on: the next good call gives what it gives
//!   without the failure.
//!
//! Each returns `Err` with a message naming the first difference, so a test can `unwrap` it.
#![allow(non_snake_case)]

use crate::controllers::{ControlFailure, ControlLaw, Sensed};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One output's torques and signals (or its failure).
type Outcome = Result<(Vec<f64>, Vec<f64>), ControlFailure>;

fn output_of(law: &mut dyn ControlLaw, s: &Sensed) -> Outcome {
    let mut tau = vec![0.0; law.dof() - 1];
    let mut sig = vec![0.0; law.signal_names().len()];
    law.output(s, &mut tau, &mut sig)?;
    Ok((tau, sig))
}

/// Bitwise equality of two outputs (NaN equals NaN, so that a NaN signal does not hide a difference).
fn same(x: &Outcome, y: &Outcome) -> bool {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    match (x, y) {
        (Ok((ta, sa)), Ok((tb, sb))) => bits(ta) == bits(tb) && bits(sa) == bits(sb),
        (Err(a), Err(b)) => a.to_string() == b.to_string(),
        _ => false,
    }
}

fn describe(x: &Outcome) -> String {
    match x {
        Ok((tau, sig)) => format!("τ = {tau:?}, signals = {sig:?}"),
        Err(e) => format!("failure: {e}"),
    }
}

/// A sensed state owned, for building perturbed copies.
fn perturbed(s: &Sensed, by: f64) -> (Vec<f64>, Vec<f64>) {
    let q = s.q.iter().map(|x| x + by).collect();
    let qd = s.qd.iter().map(|x| x - 2.0 * by).collect();
    (q, qd)
}

/// `output` at `s` twice, then at a perturbed state, then at `s` again: all three outputs at `s` must
/// be identical (bit for bit), and the signals must have the length `signal_names` says.
pub fn check_output_is_pure(law: &mut dyn ControlLaw, s: &Sensed) -> Result<(), String> {
    let first = output_of(law, s);
    let second = output_of(law, s);
    if !same(&first, &second) {
        return Err(format!(
            "{}: output at t = {} changed between two calls:\n  first  {}\n  second {}",
            law.kind(),
            s.t,
            describe(&first),
            describe(&second)
        ));
    }
    let (q, qd) = perturbed(s, 1e-3);
    let other = Sensed {
        t: s.t + 1e-4,
        q: &q,
        qd: &qd,
    };
    let _ = output_of(law, &other);
    let third = output_of(law, s);
    if !same(&first, &third) {
        return Err(format!(
            "{}: output at t = {} changed after an output at another state:\n  before {}\n  after  {}",
            law.kind(),
            s.t,
            describe(&first),
            describe(&third)
        ));
    }
    Ok(())
}

/// Two laws from `make` are driven through the same `states` with `update(s, dt)` at each; one of them
/// also gets `output` calls before each update (at the state and at a perturbed one, as integrator
/// stages would). Their outputs at every state must be identical: `output` leaves nothing behind that
/// `update` would see.
pub fn check_update_ignores_output<L: ControlLaw>(
    mut make: impl FnMut() -> L,
    states: &[Sensed],
    dt: f64,
) -> Result<(), String> {
    let (mut quiet, mut busy) = (make(), make());
    for (k, s) in states.iter().enumerate() {
        let (q, qd) = perturbed(s, 1e-3);
        let stage = Sensed {
            t: s.t + 0.5 * dt,
            q: &q,
            qd: &qd,
        };
        let _ = output_of(&mut busy, &stage);
        let _ = output_of(&mut busy, s);
        let _ = output_of(&mut busy, &stage);
        let a = output_of(&mut quiet, s);
        let b = output_of(&mut busy, s);
        if !same(&a, &b) {
            return Err(format!(
                "{}: at state {k} (t = {}), the law that was also asked for other outputs gives\n  {}\n  instead of\n  {}",
                quiet.kind(),
                s.t,
                describe(&b),
                describe(&a)
            ));
        }
        let ra = quiet.update(s, dt).map_err(|e| e.to_string());
        let rb = busy.update(s, dt).map_err(|e| e.to_string());
        if ra != rb {
            return Err(format!(
                "{}: update at state {k} gave {ra:?} and {rb:?}",
                quiet.kind()
            ));
        }
    }
    Ok(())
}

/// At the good state `s`, `output` succeeds; then calls that must fail (q1 NaN, q̇2 infinite) and one
/// that may (q̇1 = 1e200, whose torque overflows) must leave a sentinel in `tau` untouched when they
/// fail and give only finite torques when they succeed; then `output` at `s` again must equal the first
/// output bit for bit (the failures left nothing behind).
pub fn check_failure_leaves_tau(law: &mut dyn ControlLaw, s: &Sensed) -> Result<(), String> {
    let first = output_of(law, s);
    if let Err(e) = &first {
        return Err(format!(
            "{}: output at the good state failed: {e}",
            law.kind()
        ));
    }
    let n = law.dof();
    let sentinel = 12345.678;
    let mut tau = vec![sentinel; n - 1];
    let mut sig = vec![0.0; law.signal_names().len()];
    let bad: [(&str, usize, bool, f64, bool); 3] = [
        ("q1 = NaN", 0, false, f64::NAN, true),
        ("q̇2 = inf", 1, true, f64::INFINITY, true),
        ("q̇1 = 1e200", 0, true, 1e200, false),
    ];
    for (what, j, velocity, value, must_fail) in bad {
        let (mut q, mut qd) = (s.q.to_vec(), s.qd.to_vec());
        if velocity {
            qd[j] = value;
        } else {
            q[j] = value;
        }
        tau.fill(sentinel);
        let r = law.output(
            &Sensed {
                t: s.t,
                q: &q,
                qd: &qd,
            },
            &mut tau,
            &mut sig,
        );
        match r {
            Err(_) if tau.iter().any(|&x| x.to_bits() != sentinel.to_bits()) => {
                return Err(format!(
                    "{}: the failed output at {what} wrote τ = {tau:?} into the caller's buffer",
                    law.kind()
                ))
            }
            Err(_) => {}
            Ok(()) if must_fail => {
                return Err(format!(
                    "{}: output at {what} succeeded with τ = {tau:?}",
                    law.kind()
                ))
            }
            Ok(()) if tau.iter().any(|x| !x.is_finite()) => {
                return Err(format!(
                    "{}: output at {what} returned Ok with τ = {tau:?}",
                    law.kind()
                ))
            }
            Ok(()) => {}
        }
    }
    let again = output_of(law, s);
    if !same(&first, &again) {
        return Err(format!(
            "{}: after the failures the output at the good state changed:\n  before {}\n  after  {}",
            law.kind(),
            describe(&first),
            describe(&again)
        ));
    }
    Ok(())
}

thread_local! {
    /// Allocations made by this thread through a [`CountingAllocator`].
    static THREAD_ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// A global allocator that counts allocations, for [`check_allocation_free`]. Install it in a test
/// binary: `#[global_allocator] static ALLOC: CountingAllocator = CountingAllocator::new();`. It
/// counts per thread (tests run in parallel threads), and in total.
#[derive(Debug)]
pub struct CountingAllocator {
    count: AtomicUsize,
}

impl CountingAllocator {
    /// A counter at zero.
    pub const fn new() -> Self {
        CountingAllocator {
            count: AtomicUsize::new(0),
        }
    }

    /// Allocations (and reallocations) so far in the current thread.
    pub fn count(&self) -> usize {
        THREAD_ALLOCATIONS.try_with(|c| c.get()).unwrap_or(0)
    }

    /// Allocations (and reallocations) so far in every thread.
    pub fn total(&self) -> usize {
        self.count.load(Ordering::SeqCst)
    }

    fn note(&self) {
        self.count.fetch_add(1, Ordering::Relaxed);
        let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    }
}

impl Default for CountingAllocator {
    fn default() -> Self {
        Self::new()
    }
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        self.note();
        // SAFETY: the caller's contract for `alloc` is passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract for `dealloc` is passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        self.note();
        // SAFETY: the caller's contract for `realloc` is passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Drive `law` through `states` (output, then update with `dt`, at each) and count the heap
/// allocations `counter` sees meanwhile in this thread: there must be none. Every output and update must
/// succeed (a failure may allocate its message). `counter` must be the test binary's global allocator.
pub fn check_allocation_free(
    law: &mut dyn ControlLaw,
    states: &[Sensed],
    dt: f64,
    counter: &CountingAllocator,
) -> Result<(), String> {
    let mut tau = vec![0.0; law.dof() - 1];
    let mut sig = vec![0.0; law.signal_names().len()];
    let before = counter.count();
    for s in states {
        if let Err(e) = law.output(s, &mut tau, &mut sig) {
            return Err(format!("{}: output at t = {} failed: {e}", law.kind(), s.t));
        }
        if let Err(e) = law.update(s, dt) {
            return Err(format!("{}: update at t = {} failed: {e}", law.kind(), s.t));
        }
    }
    let n = counter.count() - before;
    if n == 0 {
        Ok(())
    } else {
        Err(format!(
            "{}: {n} heap allocations in {} output + update periods",
            law.kind(),
            states.len()
        ))
    }
}
