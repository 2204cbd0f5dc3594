//! 3×3 blocks of a matrix at offsets known only at run time, with no reachable panic.
//!
//! nalgebra asserts that a view lies inside its matrix, and copying a view out goes through an
//! iterator that checks its length; the optimiser cannot always prove either of a computed
//! offset (at `opt-level = "s"` it keeps the loops that compute them, so the assertions and
//! their panics stay). These test the bounds themselves, which makes nalgebra's assertion
//! provably true, and copy without the iterator. A block not wholly inside the matrix reads
//! as zeros and is not written: no caller asks for one (every layout
//! keeps its blocks inside the state), and on the metal a panic is a reboot in flight
//! (docs/EMBEDDED.md; `scripts/embedded` links the core with every feature against
//! `panic-never`).

use crate::scalar::Real;
use nalgebra::{Matrix3, SMatrix};

/// The block of rows `i..i + 3` and columns `j..j + 3` (zeros unless wholly inside).
#[inline]
pub(crate) fn get3<T: Real, const R: usize, const C: usize>(
    m: &SMatrix<T, R, C>,
    i: usize,
    j: usize,
) -> Matrix3<T> {
    if i + 3 <= R && j + 3 <= C {
        // The view's assertion is the test above. Copied by `from_fn`, not `into_owned`,
        // whose iterator checks its length where the optimiser cannot see it.
        let v = m.fixed_view::<3, 3>(i, j);
        Matrix3::from_fn(|r, c| v[(r, c)])
    } else {
        Matrix3::zeros()
    }
}

/// Writes `b` into rows `i..i + 3` and columns `j..j + 3` (nothing unless wholly inside).
#[inline]
pub(crate) fn set3<T: Real, const R: usize, const C: usize>(
    m: &mut SMatrix<T, R, C>,
    i: usize,
    j: usize,
    b: &Matrix3<T>,
) {
    if i + 3 <= R && j + 3 <= C {
        m.fixed_view_mut::<3, 3>(i, j).copy_from(b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_wholly_inside_are_read_and_written_and_others_are_not() {
        let mut m = SMatrix::<f64, 6, 9>::from_fn(|i, j| (10 * i + j) as f64);
        assert_eq!(get3(&m, 3, 6)[(2, 1)], 57.0);
        assert_eq!(get3(&m, 0, 0)[(1, 2)], 12.0);
        assert_eq!(get3(&m, 4, 6), Matrix3::zeros());
        assert_eq!(get3(&m, 3, 7), Matrix3::zeros());
        let before = m;
        set3(&mut m, 4, 0, &Matrix3::repeat(-1.0));
        set3(&mut m, 0, 7, &Matrix3::repeat(-1.0));
        assert_eq!(m, before);
        set3(&mut m, 3, 6, &Matrix3::repeat(-1.0));
        assert_eq!(
            m.fixed_view::<3, 3>(3, 6).into_owned(),
            Matrix3::repeat(-1.0)
        );
        assert_eq!((m[(2, 6)], m[(3, 5)]), (26.0, 35.0));
    }
}
