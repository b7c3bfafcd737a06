//! The measuring stick of `benches/floor.rs` computes what the library computes: its lean passes
//! against `momentum_rows`, `Balance::update` and `eq49` on chains of the benchmark's lengths and
//! more, so that a change to either shows here and the floor's figures stay a floor of the same work.

#[path = "../benches/common/lean_chain.rs"]
mod lean_chain;
use lean_chain::{Case, Lean};

#[test]
fn the_lean_passes_compute_what_the_library_computes() {
    for n in [5, 8, 13, 32, 64, 256] {
        let case = Case::chain(n);
        let mut lean = Lean::new(&case.m, &case.motion);
        case.check(&mut lean);
        // and again at the same state: the passes keep nothing of the tick before
        case.check(&mut lean);
    }
}
