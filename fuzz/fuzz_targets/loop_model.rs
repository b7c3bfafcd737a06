//! Loop model files (TOML): parsing never panics; a loop model that parses is usable (closing its
//! loops at a few configurations taken from the input, its dynamics, balance model and forward
//! dynamics return values or errors, never panic or hang) and reads back from the TOML it writes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tiptoe_core::{Balance, LoopModel, LoopWorkspace};

fn exercise(lm: &LoopModel, seed: &[u8]) {
    let m = lm.dof();
    let mut lws = LoopWorkspace::new(lm);
    let zero = vec![0.0; m];
    // configurations from the input's last bytes: each a coordinate of up to ±1.27 rad (or m)
    let mut y = zero.clone();
    for (v, b) in y.iter_mut().zip(seed.iter().rev()) {
        *v = f64::from(*b as i8) / 100.0;
    }
    for state in [&zero, &y] {
        if lm.assemble(&mut lws, state, &zero).is_ok() {
            let _ = lm.at(&mut lws, state, state);
            if let Ok(motion) = lm.default_motion() {
                let mut b = Balance::new(motion.n3());
                let _ = b.update_loops(lm, &lws, &motion, state);
            }
            let _ = lm.forward_dynamics(&lws, &vec![0.1; m - 1]);
            let _ = lm.balanced_y1(&mut lws, state);
        }
    }
    let text = lm.to_toml_string();
    let back = LoopModel::from_toml_str(&text, "<written>")
        .unwrap_or_else(|e| panic!("a loop model's own TOML does not read back: {e}\n{text}"));
    assert_eq!(back.loops, lm.loops, "{text}");
    assert_eq!(back.dependent, lm.dependent, "{text}");
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(lm) = LoopModel::from_toml_str(text, "fuzz.toml") {
        exercise(&lm, data);
    }
});
