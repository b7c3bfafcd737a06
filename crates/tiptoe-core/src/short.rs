//! Copies of short slices without a library call.
//!
//! A `copy_from_slice` whose length is known only when running compiles to a call of the C library's
//! `memcpy`, which for the two to eight numbers of a balancing robot's state costs more than the copy:
//! the call, and the library's choice of a routine by size. A Fig 5 run makes about fourteen such
//! copies per evaluation of the closed loop (the sensed state, the controller's scratch and cache,
//! the plant's memo and torques); `memmove` was 5 % of its profile (`perf record`). [`copy`] moves up
//! to [`UNROLLED`] numbers one by one and hands longer slices to `copy_from_slice`. Measured on those
//! copies: the Fig 5 run at rel_tol 1e-5 about 6 % faster, `memmove` under 2 % of the profile.

/// The longest slice [`copy`] moves number by number: a state of four joints.
pub const UNROLLED: usize = 8;

/// `dst.copy_from_slice(src)`, without a library call for slices of up to [`UNROLLED`] numbers.
///
/// Panics, as `copy_from_slice` does, if the lengths differ.
#[inline(always)]
pub fn copy(dst: &mut [f64], src: &[f64]) {
    assert_eq!(dst.len(), src.len(), "copy: slices of different lengths");
    if src.len() <= UNROLLED {
        // a fixed-length copy of each possible length: no loop for the compiler to turn back into
        // a call
        macro_rules! by_length {
            ($($n:literal)*) => {
                match src.len() {
                    $($n => {
                        let d: &mut [f64; $n] = dst.try_into().unwrap();
                        *d = src.try_into().unwrap();
                    })*
                    _ => {}
                }
            };
        }
        by_length!(1 2 3 4 5 6 7 8);
    } else {
        dst.copy_from_slice(src);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_every_length_whole_and_nothing_else() {
        for n in 0..20 {
            let src: Vec<f64> = (0..n).map(|i| i as f64 + 0.5).collect();
            let mut dst = vec![-1.0; n + 2];
            copy(&mut dst[1..n + 1], &src);
            assert_eq!(dst[0], -1.0);
            assert_eq!(&dst[1..n + 1], &src[..]);
            assert_eq!(dst[n + 1], -1.0);
        }
    }

    #[test]
    #[should_panic(expected = "different lengths")]
    fn refuses_slices_of_different_lengths() {
        copy(&mut [0.0; 3], &[1.0; 2]);
    }
}
