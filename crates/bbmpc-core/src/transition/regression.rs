//! The paper's regression of the transition losses (Eq. 6), fitted on flight data.

use crate::error::{finite, Result};
use crate::transition::LinearLoss;
use crate::{c, Real};

/// One set of the paper's Eq. 6 estimators, each `[ξ0, ξΔΘ, ξvi]` (ΔΘ in rad, v_i in m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegressionSet<T> {
    /// Δt [s] coefficients.
    pub dt: [T; 3],
    /// Δy [m] coefficients (distance along the direction of motion).
    pub dy: [T; 3],
    /// Δv [m/s] coefficients.
    pub dv: [T; 3],
}

impl<T: Real> RegressionSet<T> {
    /// All-zero coefficients.
    pub fn zero() -> Self {
        RegressionSet {
            dt: [T::zero(); 3],
            dy: [T::zero(); 3],
            dv: [T::zero(); 3],
        }
    }

    /// Folds a rotation angle ΔΘ [rad] into the constant term.
    pub fn at_angle(&self, delta_angle: T) -> LinearLoss<T> {
        let fold = |x: [T; 3]| [x[0] + x[1] * delta_angle, x[2]];
        LinearLoss {
            dt: fold(self.dt),
            dx: fold(self.dy),
            dv: fold(self.dv),
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        for x in self.dt.iter().chain(self.dy.iter()).chain(self.dv.iter()) {
            finite("transition coefficient", *x)?;
        }
        Ok(())
    }
}

/// The thesis code's coefficients fitted on a Parrot Bebop: (forward, backward, sideways).
pub(crate) fn bebop_sets<T: Real>() -> [RegressionSet<T>; 3] {
    let set = |a: [f64; 3], b: [f64; 3], d: [f64; 3]| RegressionSet {
        dt: a.map(c),
        dy: b.map(c),
        dv: d.map(c),
    };
    [
        set(
            [0.29214, -0.029929, -0.011755],
            [0.18533, 0.11240, 0.15589],
            [-0.13115, 0.58683, -0.094136],
        ),
        set(
            [0.28162, 0.021950, 0.0064251],
            [-0.049065, 0.15575, 0.19982],
            [0.21017, 0.64337, -0.098452],
        ),
        set(
            [0.27521, 0.0070686, 0.0026711],
            [-0.0077151, 0.078312, 0.29351],
            [0.064811, -0.27669, -0.10613],
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_folds_angle() {
        let [forward, ..] = bebop_sets::<f64>();
        let l = forward.at_angle(1.2).at(3.0);
        assert!((l.dt - (0.29214 - 0.029929 * 1.2 - 0.011755 * 3.0)).abs() < 1e-12);
        assert!((l.dx - (0.18533 + 0.11240 * 1.2 + 0.15589 * 3.0)).abs() < 1e-12);
    }
}
