//! One reusable, bounded bisection (paper Algorithm 1 and §3.2.2 use it twice).

use crate::error::{Error, Result};
use crate::{c, Real};

/// Bisection settings: stop when the bracket is narrower than `tolerance`, or after
/// `max_iterations` halvings, whichever comes first (a firmware-friendly worst case).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bisection<T> {
    /// Width of the final bracket, in the unit of the searched variable.
    pub tolerance: T,
    /// Hard upper bound on the number of function evaluations inside the loop.
    pub max_iterations: u32,
}

/// The outcome of a root search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root<T> {
    /// The midpoint of the final bracket.
    pub x: T,
    /// How many halvings were done.
    pub iterations: u32,
    /// Whether the bracket shrank below the tolerance (false: stopped by `max_iterations`).
    pub converged: bool,
}

impl<T: Real> Default for Bisection<T> {
    fn default() -> Self {
        Bisection {
            tolerance: c(1e-4),
            max_iterations: 64,
        }
    }
}

impl<T: Real> Bisection<T> {
    /// Finds `x` in `[lo, hi]` with `f(x) = 0`, given `f(lo)` and `f(hi)` of opposite sign
    /// (or one of them zero), returning [`Error::NoBracket`] otherwise.
    ///
    /// ```
    /// use bbmpc_core::Bisection;
    /// let b = Bisection { tolerance: 1e-10_f64, max_iterations: 100 };
    /// let r = b.solve(|x| x * x - 2.0, 0.0, 2.0).unwrap();
    /// assert!((r.x - 2f64.sqrt()).abs() < 1e-10);
    /// assert!(r.converged && r.iterations <= 35);
    /// ```
    pub fn solve<F: FnMut(T) -> T>(&self, mut f: F, lo: T, hi: T) -> Result<Root<T>> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(Error::NonFinite { field: "bracket" });
        }
        let (mut lo, mut hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        let flo = f(lo);
        let fhi = f(hi);
        if !(flo.is_finite() && fhi.is_finite()) {
            return Err(Error::NoBracket);
        }
        if flo == T::zero() {
            return Ok(Root {
                x: lo,
                iterations: 0,
                converged: true,
            });
        }
        if fhi == T::zero() {
            return Ok(Root {
                x: hi,
                iterations: 0,
                converged: true,
            });
        }
        if (flo > T::zero()) == (fhi > T::zero()) {
            return Err(Error::NoBracket);
        }
        let lo_positive = flo > T::zero();
        let half: T = c(0.5);
        let mut iterations = 0;
        while iterations < self.max_iterations {
            if hi - lo <= self.tolerance {
                return Ok(Root {
                    x: (lo + hi) * half,
                    iterations,
                    converged: true,
                });
            }
            let mid = (lo + hi) * half;
            let fm = f(mid);
            iterations += 1;
            if fm == T::zero() {
                return Ok(Root {
                    x: mid,
                    iterations,
                    converged: true,
                });
            }
            // A NaN midpoint value counts as "beyond the root": the bracket still shrinks.
            if (fm > T::zero()) == lo_positive {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Root {
            x: (lo + hi) * half,
            iterations,
            converged: hi - lo <= self.tolerance,
        })
    }
}
