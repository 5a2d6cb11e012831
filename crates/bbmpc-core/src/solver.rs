//! Bounded bracketing root finders: bisection (the paper's Algorithm 1 and §3.2.2), a
//! safeguarded Illinois method, and safeguarded Newton on an analytic derivative.
//!
//! Every search starts from a [`Bracket`] (an interval whose end values differ in sign) and
//! goes through one of two entry points: [`Solver::solve`] for a plain function and
//! [`Solver::solve_with_derivative`] for one that also returns its derivative. Every iterate
//! stays inside the bracket and every loop stops after `max_iterations` evaluations.

use crate::error::{Error, Result};
use crate::{c, max, min, Real};

/// Root-finder settings: stop when the bracket is narrower than `tolerance`, or after
/// `max_iterations` evaluations, whichever comes first (a firmware-friendly worst case).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solver<T> {
    /// Width of the final bracket, in the unit of the searched variable.
    pub tolerance: T,
    /// Hard upper bound on the number of function evaluations inside the loop.
    pub max_iterations: u32,
    /// Which root finder to use.
    pub method: Method,
}

/// Which bracketing root finder a search uses. All keep every iterate inside the bracket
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
    /// searches that supply one ([`Solver::solve_with_derivative`]); a bisection step
    /// whenever Newton would leave the bracket or stops halving it. Searches without a
    /// derivative use Illinois.
    #[default]
    Newton,
}

/// The outcome of a root search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root<T> {
    /// The root estimate (the midpoint of the final bracket, or the last iterate).
    pub x: T,
    /// How many function evaluations the search spent (the bracket's end values excluded).
    pub iterations: u32,
    /// Whether the bracket shrank below the tolerance (false: stopped by `max_iterations`).
    pub converged: bool,
}

/// An interval `[lo, hi]` (lo ≤ hi) with the function's values at both ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bracket<T> {
    /// Lower end.
    pub lo: T,
    /// f(lo).
    pub f_lo: T,
    /// Upper end.
    pub hi: T,
    /// f(hi).
    pub f_hi: T,
}

impl<T: Real> Bracket<T> {
    /// A bracket whose end values the caller already has (saves two evaluations).
    /// [`Error::NonFinite`] for a non-finite end, [`Error::NoBracket`] if `lo > hi`.
    pub fn new(lo: T, f_lo: T, hi: T, f_hi: T) -> Result<Self> {
        finite_ends(lo, hi)?;
        if lo > hi {
            return Err(Error::NoBracket);
        }
        Ok(Bracket { lo, f_lo, hi, f_hi })
    }

    /// Evaluates `f` at both ends of `[a, b]` (in either order).
    ///
    /// ```
    /// use bbmpc_core::{Bracket, Solver};
    /// let b = Bracket::evaluate(|x: f64| x * x - 2.0, 2.0, 0.0).unwrap();
    /// assert_eq!((b.lo, b.f_lo, b.hi, b.f_hi), (0.0, -2.0, 2.0, 2.0));
    /// let r = Solver::new(1e-10, 100).solve(|x| x * x - 2.0, b).unwrap();
    /// assert!((r.x - 2f64.sqrt()).abs() < 1e-10 && r.converged);
    /// ```
    pub fn evaluate<F: FnMut(T) -> T>(mut f: F, a: T, b: T) -> Result<Self> {
        finite_ends(a, b)?;
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let (f_lo, f_hi) = (f(lo), f(hi));
        Ok(Bracket { lo, f_lo, hi, f_hi })
    }

    /// The root itself if an end already is one, `None` if a search is needed, or
    /// [`Error::NoBracket`] if the end values do not differ in sign.
    fn trivial_root(&self) -> Result<Option<Root<T>>> {
        let (flo, fhi) = (self.f_lo, self.f_hi);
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
            return done(self.lo);
        }
        if fhi == T::zero() {
            return done(self.hi);
        }
        if (flo > T::zero()) == (fhi > T::zero()) {
            return Err(Error::NoBracket);
        }
        Ok(None)
    }
}

fn finite_ends<T: Real>(a: T, b: T) -> Result<()> {
    if a.is_finite() && b.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite { field: "bracket" })
    }
}

impl<T: Real> Default for Solver<T> {
    /// 0.1 ms (1/20 of a 512 Hz tick) with at most 64 evaluations per search.
    fn default() -> Self {
        Solver::new(c(1e-4), 64)
    }
}

/// The most evaluations a search may be allowed (firmware budgets a tick from it: see the
/// README's worst case).
pub const MAX_ITERATIONS: u32 = 256;

impl<T: Real> Solver<T> {
    /// Checks the settings: tolerance 1e-15…1 (in the searched variable's unit), 1…256
    /// iterations ([`MAX_ITERATIONS`]).
    ///
    /// ```
    /// use bbmpc_core::{Error, Solver};
    /// assert!(Solver::new(1e-6_f64, 64).validate().is_ok());
    /// assert!(matches!(Solver::new(1e-6_f64, 0).validate(), Err(Error::OutOfRange { field: "max_iterations", .. })));
    /// assert!(matches!(Solver::new(f64::NAN, 8).validate(), Err(Error::NonFinite { field: "tolerance" })));
    /// ```
    pub fn validate(&self) -> Result<()> {
        crate::error::in_range(
            "tolerance",
            self.tolerance,
            1e-15,
            1.0,
            "1e-15 <= tolerance <= 1",
        )?;
        if !(1..=MAX_ITERATIONS).contains(&self.max_iterations) {
            return Err(Error::OutOfRange {
                field: "max_iterations",
                expected: "1 <= max_iterations <= 256",
            });
        }
        Ok(())
    }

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

    /// The same settings with another tolerance.
    pub fn with_tolerance(self, tolerance: T) -> Self {
        Solver { tolerance, ..self }
    }

    /// Finds a root of `f` in `bracket` with the configured [`Method`] (Newton needs a
    /// derivative, so here it means Illinois).
    ///
    /// ```
    /// use bbmpc_core::{Bracket, Method, Solver};
    /// let f = |x: f64| x * x - 2.0;
    /// for m in [Method::Bisection, Method::Illinois] {
    ///     let s = Solver::new(1e-10, 100).with_method(m);
    ///     let r = s.solve(f, Bracket::evaluate(f, 0.0, 2.0).unwrap()).unwrap();
    ///     assert!((r.x - 2f64.sqrt()).abs() < 1e-10 && r.converged && r.iterations <= 35);
    /// }
    /// ```
    pub fn solve<F: FnMut(T) -> T>(&self, f: F, bracket: Bracket<T>) -> Result<Root<T>> {
        if let Some(root) = bracket.trivial_root()? {
            return Ok(root);
        }
        match self.method {
            Method::Bisection => Ok(self.bisection(f, bracket)),
            Method::Illinois | Method::Newton => Ok(self.illinois(f, bracket)),
        }
    }

    /// Finds a root of `fdf(x) = (f(x), f'(x))` in `bracket`; only [`Method::Newton`] uses
    /// the derivative, the other methods search `f` alone.
    ///
    /// ```
    /// use bbmpc_core::{Bracket, Solver};
    /// let s = Solver::new(1e-12_f64, 50);
    /// let b = Bracket::new(0.0, -2.0, 2.0, 2.0).unwrap();
    /// let r = s.solve_with_derivative(|x| (x * x - 2.0, 2.0 * x), b).unwrap();
    /// assert!((r.x - 2f64.sqrt()).abs() < 1e-12 && r.iterations < 10);
    /// ```
    pub fn solve_with_derivative<F: FnMut(T) -> (T, T)>(
        &self,
        mut fdf: F,
        bracket: Bracket<T>,
    ) -> Result<Root<T>> {
        if self.method != Method::Newton {
            return self.solve(|x| fdf(x).0, bracket);
        }
        if let Some(root) = bracket.trivial_root()? {
            return Ok(root);
        }
        Ok(self.newton(fdf, bracket))
    }

    /// Bisection on a validated bracket.
    fn bisection<F: FnMut(T) -> T>(&self, mut f: F, b: Bracket<T>) -> Root<T> {
        let (mut lo, mut hi) = (b.lo, b.hi);
        let lo_positive = b.f_lo > T::zero();
        let half: T = c(0.5);
        let mut iterations = 0;
        while iterations < self.max_iterations {
            if hi - lo <= self.tolerance {
                return Root {
                    x: (lo + hi) * half,
                    iterations,
                    converged: true,
                };
            }
            let mid = (lo + hi) * half;
            let fm = f(mid);
            iterations += 1;
            if fm == T::zero() {
                return Root {
                    x: mid,
                    iterations,
                    converged: true,
                };
            }
            // A NaN midpoint value counts as "beyond the root": the bracket still shrinks.
            if (fm > T::zero()) == lo_positive {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Root {
            x: (lo + hi) * half,
            iterations,
            converged: hi - lo <= self.tolerance,
        }
    }

    /// Illinois on a validated bracket.
    fn illinois<F: FnMut(T) -> T>(&self, mut f: F, br: Bracket<T>) -> Root<T> {
        let (mut a, mut b, mut fa, mut fb) = (br.lo, br.hi, br.f_lo, br.f_hi);
        let half: T = c(0.5);
        let mut side = 0i8; // which end was replaced last: −1 = a, +1 = b
        let mut width_before = b - a;
        let mut iterations = 0;
        while iterations < self.max_iterations {
            let width = b - a;
            if width <= self.tolerance {
                return Root {
                    x: (a + b) * half,
                    iterations,
                    converged: true,
                };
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
                x = min(max(x, a + nudge), b - nudge);
            }
            let fx = f(x);
            iterations += 1;
            if fx == T::zero() {
                return Root {
                    x,
                    iterations,
                    converged: true,
                };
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
        Root {
            x: (a + b) * half,
            iterations,
            converged: b - a <= self.tolerance,
        }
    }

    /// Safeguarded Newton (`rtsafe`) on a validated bracket.
    fn newton<F: FnMut(T) -> (T, T)>(&self, mut fdf: F, b: Bracket<T>) -> Root<T> {
        let (lo, hi) = (b.lo, b.hi);
        // Orient so that f(xl) < 0 < f(xh).
        let (mut xl, mut xh) = if b.f_lo < T::zero() {
            (lo, hi)
        } else {
            (hi, lo)
        };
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
                return Root {
                    x,
                    iterations,
                    converged: true,
                };
            }
            (f, df) = fdf(x);
            iterations += 1;
            if f == T::zero() {
                return Root {
                    x,
                    iterations,
                    converged: true,
                };
            }
            if f < T::zero() {
                xl = x;
            } else {
                xh = x;
            }
        }
        Root {
            x,
            iterations,
            converged: (xh - xl).abs() <= self.tolerance,
        }
    }
}
