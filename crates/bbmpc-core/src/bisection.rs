//! Bounded bracketing root finders: bisection (paper Algorithm 1 and §3.2.2) and a
//! safeguarded Illinois method that needs far fewer evaluations on the same brackets.

use crate::error::{Error, Result};
use crate::{c, Real};

/// Root-finder settings: stop when the bracket is narrower than `tolerance`, or after
/// `max_iterations` evaluations, whichever comes first (a firmware-friendly worst case).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solver<T> {
    /// Width of the final bracket, in the unit of the searched variable.
    pub tolerance: T,
    /// Hard upper bound on the number of function evaluations inside the loop.
    pub max_iterations: u32,
    /// Bisection or Illinois.
    pub method: Method,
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

impl<T: Real> Default for Solver<T> {
    /// 0.1 ms (1/20 of a 512 Hz tick) with at most 64 evaluations per search.
    fn default() -> Self {
        Solver::new(c(1e-4), 64)
    }
}

impl<T: Real> Solver<T> {
    /// Newton where a derivative is supplied, Illinois elsewhere, with this tolerance and bound.
    pub fn new(tolerance: T, max_iterations: u32) -> Self {
        Solver {
            tolerance,
            max_iterations,
            method: Method::Newton,
        }
    }

    /// The same settings with another method.
    pub fn with_method(self, method: Method) -> Self {
        Solver { method, ..self }
    }

    /// Finds `x` in `[lo, hi]` with `f(x) = 0` using the configured [`Method`] (Newton
    /// needs a derivative, so here it means Illinois).
    pub fn solve<F: FnMut(T) -> T>(&self, f: F, lo: T, hi: T) -> Result<Root<T>> {
        match self.method {
            Method::Bisection => self.solve_bisection(f, lo, hi),
            Method::Illinois | Method::Newton => self.solve_illinois(f, lo, hi),
        }
    }

    /// Like [`Solver::solve_known`] for a function that also returns its derivative,
    /// `fdf(x) = (f(x), f'(x))`; only [`Method::Newton`] uses the derivative.
    ///
    /// ```
    /// use bbmpc_core::{Method, Solver};
    /// let s = Solver::new(1e-12_f64, 50).with_method(Method::Newton);
    /// let r = s.solve_known_with_derivative(|x| (x * x - 2.0, 2.0 * x), 0.0, -2.0, 2.0, 2.0).unwrap();
    /// assert!((r.x - 2f64.sqrt()).abs() < 1e-12 && r.iterations < 10);
    /// ```
    pub fn solve_known_with_derivative<F: FnMut(T) -> (T, T)>(
        &self,
        mut fdf: F,
        lo: T,
        flo: T,
        hi: T,
        fhi: T,
    ) -> Result<Root<T>> {
        if self.method != Method::Newton {
            return self.solve_known(|x| fdf(x).0, lo, flo, hi, fhi);
        }
        let (lo, hi) = match ordered(lo, hi)? {
            o if o == (lo, hi) => o,
            _ => return Err(Error::NoBracket),
        };
        if let Some(root) = check_bracket(lo, flo, hi, fhi)? {
            return Ok(root);
        }
        // Orient so that f(xl) < 0 < f(xh).
        let (mut xl, mut xh) = if flo < T::zero() { (lo, hi) } else { (hi, lo) };
        let half: T = c(0.5);
        let mut x = (lo + hi) * half;
        let mut dx_old = (hi - lo).abs();
        let mut dx = dx_old;
        let (mut f, mut df) = fdf(x);
        let mut iterations = 1;
        while iterations < self.max_iterations {
            let newton_leaves = ((x - xh) * df - f) * ((x - xl) * df - f) > T::zero();
            let too_slow = (f + f).abs() > (dx_old * df).abs();
            if newton_leaves || too_slow || !(df.is_finite() && f.is_finite()) {
                dx_old = dx;
                dx = (xh - xl) * half;
                x = xl + dx;
            } else {
                dx_old = dx;
                dx = f / df;
                x -= dx;
            }
            if dx.abs() <= self.tolerance * half {
                return Ok(Root {
                    x,
                    iterations,
                    converged: true,
                });
            }
            (f, df) = fdf(x);
            iterations += 1;
            if f == T::zero() {
                return Ok(Root {
                    x,
                    iterations,
                    converged: true,
                });
            }
            if f < T::zero() {
                xl = x;
            } else {
                xh = x;
            }
        }
        Ok(Root {
            x,
            iterations,
            converged: (xh - xl).abs() <= self.tolerance,
        })
    }

    /// Bisection: finds `x` in `[lo, hi]` with `f(x) = 0`, given `f(lo)` and `f(hi)` of
    /// opposite sign (or one of them zero), returning [`Error::NoBracket`] otherwise.
    ///
    /// ```
    /// use bbmpc_core::Solver;
    /// let b = Solver::new(1e-10_f64, 100);
    /// let r = b.solve_bisection(|x| x * x - 2.0, 0.0, 2.0).unwrap();
    /// assert!((r.x - 2f64.sqrt()).abs() < 1e-10);
    /// assert!(r.converged && r.iterations <= 35);
    /// ```
    pub fn solve_bisection<F: FnMut(T) -> T>(&self, mut f: F, lo: T, hi: T) -> Result<Root<T>> {
        let (lo, hi) = ordered(lo, hi)?;
        let (flo, fhi) = (f(lo), f(hi));
        self.bisection_known(f, lo, flo, hi, fhi)
    }

    /// Solves on `[lo, hi]` (lo ≤ hi) whose end values are already known, with the
    /// configured method; saves two evaluations when the caller bracketed the root itself.
    pub fn solve_known<F: FnMut(T) -> T>(
        &self,
        f: F,
        lo: T,
        flo: T,
        hi: T,
        fhi: T,
    ) -> Result<Root<T>> {
        let (lo2, hi2) = ordered(lo, hi)?;
        if lo2 != lo || hi2 != hi {
            return Err(Error::NoBracket);
        }
        match self.method {
            Method::Bisection => self.bisection_known(f, lo, flo, hi, fhi),
            Method::Illinois | Method::Newton => self.illinois_known(f, lo, flo, hi, fhi),
        }
    }

    fn bisection_known<F: FnMut(T) -> T>(
        &self,
        mut f: F,
        lo: T,
        flo: T,
        hi: T,
        fhi: T,
    ) -> Result<Root<T>> {
        if let Some(root) = check_bracket(lo, flo, hi, fhi)? {
            return Ok(root);
        }
        let (mut lo, mut hi) = (lo, hi);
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

/// Checks a bracket is finite and returns it ordered.
fn ordered<T: Real>(lo: T, hi: T) -> Result<(T, T)> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(Error::NonFinite { field: "bracket" });
    }
    Ok(if lo <= hi { (lo, hi) } else { (hi, lo) })
}

/// Validates end values: an error if they do not bracket a root, the root itself if an end
/// already is one, `None` if a search is needed.
fn check_bracket<T: Real>(lo: T, flo: T, hi: T, fhi: T) -> Result<Option<Root<T>>> {
    if !(flo.is_finite() && fhi.is_finite()) {
        return Err(Error::NoBracket);
    }
    let done = |x| {
        Ok(Some(Root {
            x,
            iterations: 0,
            converged: true,
        }))
    };
    if flo == T::zero() {
        return done(lo);
    }
    if fhi == T::zero() {
        return done(hi);
    }
    if (flo > T::zero()) == (fhi > T::zero()) {
        return Err(Error::NoBracket);
    }
    Ok(None)
}

/// Which bracketing root finder a search uses. Both keep every iterate inside the bracket
/// and stop at the same tolerance and iteration bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Plain bisection (the paper's Algorithm 1): one bit per evaluation.
    Bisection,
    /// Illinois (modified regula falsi): superlinear on smooth monotone functions like the
    /// stop-point error, with a bisection step whenever an iterate would leave the bracket
    /// or the bracket fails to halve over two steps.
    Illinois,
    /// Safeguarded Newton on an analytic derivative (Numerical Recipes' `rtsafe`), for
    /// searches that supply one ([`Solver::solve_known_with_derivative`]); a bisection step
    /// whenever Newton would leave the bracket or stops halving it. Searches without a
    /// derivative use Illinois.
    #[default]
    Newton,
}

impl<T: Real> Solver<T> {
    /// Illinois root search on `[lo, hi]` (same contract as [`Solver::solve_bisection`]).
    ///
    /// ```
    /// use bbmpc_core::Solver;
    /// let b = Solver::new(1e-10_f64, 100);
    /// let r = b.solve_illinois(|x| x * x - 2.0, 0.0, 2.0).unwrap();
    /// assert!((r.x - 2f64.sqrt()).abs() < 1e-10);
    /// assert!(r.converged && r.iterations < 15);
    /// ```
    pub fn solve_illinois<F: FnMut(T) -> T>(&self, mut f: F, lo: T, hi: T) -> Result<Root<T>> {
        let (lo, hi) = ordered(lo, hi)?;
        let (flo, fhi) = (f(lo), f(hi));
        self.illinois_known(f, lo, flo, hi, fhi)
    }

    fn illinois_known<F: FnMut(T) -> T>(
        &self,
        mut f: F,
        lo: T,
        flo: T,
        hi: T,
        fhi: T,
    ) -> Result<Root<T>> {
        if let Some(root) = check_bracket(lo, flo, hi, fhi)? {
            return Ok(root);
        }
        let (mut a, mut b, mut fa, mut fb) = (lo, hi, flo, fhi);
        let half: T = c(0.5);
        let mut side = 0i8; // which end was replaced last: −1 = a, +1 = b
        let mut width_before = b - a;
        let mut iterations = 0;
        while iterations < self.max_iterations {
            let width = b - a;
            if width <= self.tolerance {
                return Ok(Root {
                    x: (a + b) * half,
                    iterations,
                    converged: true,
                });
            }
            let mut x = (a * fb - b * fa) / (fb - fa);
            // Safeguards: stay strictly inside, and force a bisection if the bracket has not
            // halved over the last two steps (keeps the worst case at bisection's).
            let stalled = iterations % 2 == 1 && width > width_before * half;
            if iterations % 2 == 1 {
                width_before = width;
            }
            if !(x > a && x < b) || stalled {
                x = (a + b) * half;
            } else {
                // Nudge away from an end by a fraction of the tolerance, so the far end moves too.
                let nudge = self.tolerance * c(0.25);
                x = x.max(a + nudge).min(b - nudge);
            }
            let fx = f(x);
            iterations += 1;
            if fx == T::zero() {
                return Ok(Root {
                    x,
                    iterations,
                    converged: true,
                });
            }
            if (fx > T::zero()) == (fb > T::zero()) {
                b = x;
                fb = fx;
                if side == 1 {
                    fa *= half;
                }
                side = 1;
            } else {
                a = x;
                fa = fx;
                if side == -1 {
                    fb *= half;
                }
                side = -1;
            }
        }
        Ok(Root {
            x: (a + b) * half,
            iterations,
            converged: b - a <= self.tolerance,
        })
    }
}
