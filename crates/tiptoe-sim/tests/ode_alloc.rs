//! `Dopri5::integrate` and `Dop853::integrate` make no heap allocation: a counting global allocator (counting only on the thread
//! that asks for it, so the test harness's own allocations do not count) wraps the integration calls.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use tiptoe_sim::ode::{Control, Dopri5Settings, Integrator, Method, OdeSystem, Outcome};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note() {
    // `try_with`: the thread-local may already be gone while a thread shuts down.
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Two-body problem with `μ = 1`, state `(x, y, vx, vy)`.
struct Kepler;

impl OdeSystem for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let r3 = r2 * r2.sqrt();
        dydt[0] = y[2];
        dydt[1] = y[3];
        dydt[2] = -y[0] / r3;
        dydt[3] = -y[1] / r3;
        Control::Continue
    }
}

#[test]
fn ode_integrate_does_not_allocate() {
    // The counter works: a Box made while counting is counted.
    COUNTING.with(|c| c.set(true));
    let b = std::hint::black_box(Box::new(1.0_f64));
    COUNTING.with(|c| c.set(false));
    drop(b);
    assert!(ALLOCATIONS.swap(0, Ordering::Relaxed) >= 1);

    for method in [Method::Dopri5, Method::Dop853] {
        let mut ode =
            Integrator::new(method, 4, Dopri5Settings::default()).expect("valid settings");
        let e: f64 = 0.5;
        let mut y = [1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()];
        let mut samples = 0_usize;

        COUNTING.with(|c| c.set(true));
        // One free-running orbit, with dense output sampled inside every step ...
        let first = ode.integrate(
            &mut Kepler,
            0.0,
            2.0 * std::f64::consts::PI,
            &mut y,
            |step| {
                let mut out = [0.0; 4];
                let mid = 0.5 * (step.t_old() + step.t_new());
                if step.interpolate(mid, &mut out).is_ok() {
                    samples += 1;
                }
                Control::Continue
            },
        );
        // ... then zero-order-hold style: one call per 1 ms control period.
        let mut t = 2.0 * std::f64::consts::PI;
        let mut held = Ok(Outcome::Completed);
        for _ in 0..1000 {
            held = ode.integrate(&mut Kepler, t, t + 1e-3, &mut y, |_| Control::Continue);
            if held != Ok(Outcome::Completed) {
                break;
            }
            t += 1e-3;
        }
        COUNTING.with(|c| c.set(false));

        assert_eq!(first, Ok(Outcome::Completed));
        assert_eq!(held, Ok(Outcome::Completed));
        assert!(samples > 10);
        assert_eq!(
            ALLOCATIONS.load(Ordering::Relaxed),
            0,
            "heap allocations during integrate ({method:?})"
        );
    }
}
