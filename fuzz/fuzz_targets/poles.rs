//! Pole and zero lists (`--poles`, `--zeros`, `--motion-poles`, the scenario keys): parsing never
//! panics, and a design from poles that parse either succeeds with finite numbers or is an error.
//! The input is `poles|zeros|motion poles`.
#![no_main]
#![allow(non_snake_case)]

use libfuzzer_sys::fuzz_target;
use tiptoe_core::design::{Design, LinearPlant, MotionGains, PoleSet, ZeroSet};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut parts = text.splitn(3, '|');
    let (p, z, m) = (
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
    );
    let _ = MotionGains::parse(m);
    let zeros = if z.trim().is_empty() {
        Ok(ZeroSet::none())
    } else {
        ZeroSet::parse(z)
    };
    let (Ok(poles), Ok(zeros)) = (PoleSet::parse(p), zeros) else {
        return;
    };
    // the flywheel on a stick of the paper's §5: Y1 = 4, Y2 = -0.407747 (Tc = sqrt(-Y2/Y1))
    let (Y1, Y2): (f64, f64) = (4.0, -0.407_747);
    let Tc = (-Y2 / Y1).sqrt();
    for filtered in [true, false] {
        let d = if filtered {
            Design::new(&poles, &zeros, &LinearPlant::with_Tc(Y1, Y2, Tc))
        } else {
            Design::new_unfiltered(&poles, &zeros, &LinearPlant::with_Tc(Y1, Y2, Tc))
        };
        if let Ok(d) = d {
            let g = d.gains;
            assert!(
                [g.kdd, g.kd, g.kL, g.kq, d.alpha1, d.alpha2].iter().all(|x| x.is_finite()),
                "a design that succeeded has non-finite gains: {d:?}"
            );
        }
    }
});
