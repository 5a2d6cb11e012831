//! The two horizontal axes of the heading frame, and per-axis data indexed by them.

use core::ops::{Index, IndexMut};

/// Horizontal axis of the heading frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum AxisId {
    /// Longitudinal (pitch) axis.
    X = 0,
    /// Lateral (roll) axis.
    Y = 1,
}

impl AxisId {
    /// Both axes, x first.
    pub const ALL: [AxisId; 2] = [AxisId::X, AxisId::Y];

    /// The other horizontal axis.
    pub const fn other(self) -> AxisId {
        match self {
            AxisId::X => AxisId::Y,
            AxisId::Y => AxisId::X,
        }
    }
}

/// One value per horizontal axis, indexed by [`AxisId`] (so no index can be out of range).
///
/// ```
/// use bbmpc_core::{AxisId, PerAxis};
/// let mut e = PerAxis::new(1.0_f64, -2.0);
/// e[AxisId::Y] += 0.5;
/// assert_eq!(e.map(f64::abs).y, 1.5);
/// assert_eq!(e[AxisId::X.other()], -1.5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PerAxis<V> {
    /// Longitudinal (pitch) axis.
    pub x: V,
    /// Lateral (roll) axis.
    pub y: V,
}

impl<V> PerAxis<V> {
    /// From the x and y values.
    pub const fn new(x: V, y: V) -> Self {
        PerAxis { x, y }
    }

    /// The same value on both axes.
    pub fn splat(v: V) -> Self
    where
        V: Copy,
    {
        PerAxis { x: v, y: v }
    }

    /// Applies `f` to each axis' value.
    pub fn map<W, F: FnMut(V) -> W>(self, mut f: F) -> PerAxis<W> {
        PerAxis {
            x: f(self.x),
            y: f(self.y),
        }
    }

    /// Builds a value per axis from `f(axis)`.
    pub fn from_fn<F: FnMut(AxisId) -> V>(mut f: F) -> Self {
        PerAxis {
            x: f(AxisId::X),
            y: f(AxisId::Y),
        }
    }
}

impl<V> Index<AxisId> for PerAxis<V> {
    type Output = V;
    fn index(&self, axis: AxisId) -> &V {
        match axis {
            AxisId::X => &self.x,
            AxisId::Y => &self.y,
        }
    }
}

impl<V> IndexMut<AxisId> for PerAxis<V> {
    fn index_mut(&mut self, axis: AxisId) -> &mut V {
        match axis {
            AxisId::X => &mut self.x,
            AxisId::Y => &mut self.y,
        }
    }
}
