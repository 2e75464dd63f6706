//! Horner with scaling and squaring (paper §4.3, eq. 4; Goldsztejn & Neumaier
//! 2014): enclose `exp(X / 2^s)` by the Horner form plus its remainder, then
//! square `s` times with the exact square, which loses no dependency inside
//! a squaring.

use crate::interval::Interval;
use crate::matrix::square_into_outward;

/// Squares the column-major n x n enclosure `e` in place, `s` times.
pub(crate) fn square_repeatedly(e: &mut Vec<Interval>, n: usize, s: u32) {
    let mut buf = vec![Interval::ZERO; n * n];
    for _ in 0..s {
        if crate::interrupt::requested() {
            break; // the caller returns Error::Interrupted
        }
        square_into_outward(e, &mut buf, n);
        std::mem::swap(e, &mut buf);
    }
}
