//! Rectilinear grids, per-axis out-of-grid policies, and the interpolation weights.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What a look-up does with a coordinate outside its axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OutOfGrid {
    /// Hold the value at the nearest edge (JSBSim's only behaviour). The look-up is still
    /// counted as out of grid.
    #[default]
    Clamp,
    /// Continue the edge cell's linear trend.
    Extrapolate,
    /// Refuse: a simulation stops with an error at the first such look-up.
    Error,
}

impl OutOfGrid {
    /// The policy's name as written in model files.
    pub fn as_str(self) -> &'static str {
        match self {
            OutOfGrid::Clamp => "clamp",
            OutOfGrid::Extrapolate => "extrapolate",
            OutOfGrid::Error => "error",
        }
    }
}

/// How values between nodes are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Multilinear (the default; exact at nodes and for multilinear functions).
    #[default]
    Linear,
    /// Tensor-product cubic Hermite with finite-difference slopes (one-sided at the
    /// edges). Exact at nodes and for linear functions, smooth in between.
    Cubic,
}

impl Interpolation {
    /// The method's name as written in model files.
    pub fn as_str(self) -> &'static str {
        match self {
            Interpolation::Linear => "linear",
            Interpolation::Cubic => "cubic",
        }
    }
}

/// Errors in the definition of a grid.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GridError {
    /// Fewer than two nodes.
    #[error("axis `{axis}` needs at least 2 nodes, got {count}")]
    TooFewNodes {
        /// Axis name.
        axis: String,
        /// Number of nodes given.
        count: usize,
    },
    /// A node is NaN or infinite.
    #[error("axis `{axis}` node {index} is not a finite number")]
    NonFiniteNode {
        /// Axis name.
        axis: String,
        /// Zero-based node index.
        index: usize,
    },
    /// Nodes not strictly increasing.
    #[error("axis `{axis}` is not strictly increasing at node {index} ({prev} then {next})")]
    NotIncreasing {
        /// Axis name.
        axis: String,
        /// Zero-based index of the offending node.
        index: usize,
        /// The node before it.
        prev: f64,
        /// The offending node.
        next: f64,
    },
    /// Value count does not match the grid.
    #[error("table has {got} values but its grid needs {expected}")]
    WrongSize {
        /// Values the grid needs.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A table value is NaN or infinite.
    #[error("table value {index} is not a finite number")]
    NonFiniteValue {
        /// Flat index of the value.
        index: usize,
    },
}

/// One axis of a rectilinear grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    name: String,
    nodes: Vec<f64>,
    /// First and last node and the last cell index, kept beside the nodes so the hot
    /// look-up reads three plain fields instead of indexing the vector.
    lo: f64,
    hi: f64,
    last_cell: usize,
    /// `(first node, 1 / spacing)` when the nodes are evenly spaced, which makes the
    /// cell search O(1) instead of a binary search.
    uniform: Option<(f64, f64)>,
    policy: OutOfGrid,
}

/// Where a coordinate falls on an axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    /// Lower node of the cell.
    pub index: usize,
    /// Position inside the cell, 0 at `index`, 1 at `index + 1`; outside [0, 1] only
    /// under [`OutOfGrid::Extrapolate`].
    pub frac: f64,
    /// The coordinate was outside the axis.
    pub outside: bool,
}

impl Axis {
    /// Builds an axis, checking that the nodes are finite and strictly increasing.
    pub fn new(name: &str, nodes: Vec<f64>, policy: OutOfGrid) -> Result<Self, GridError> {
        if nodes.len() < 2 {
            return Err(GridError::TooFewNodes {
                axis: name.into(),
                count: nodes.len(),
            });
        }
        for (i, v) in nodes.iter().enumerate() {
            if !v.is_finite() {
                return Err(GridError::NonFiniteNode {
                    axis: name.into(),
                    index: i,
                });
            }
        }
        for i in 1..nodes.len() {
            if nodes[i] <= nodes[i - 1] {
                return Err(GridError::NotIncreasing {
                    axis: name.into(),
                    index: i,
                    prev: nodes[i - 1],
                    next: nodes[i],
                });
            }
        }
        let n = nodes.len();
        let step = (nodes[n - 1] - nodes[0]) / (n - 1) as f64;
        let uniform = nodes
            .iter()
            .enumerate()
            .all(|(i, &v)| (v - (nodes[0] + step * i as f64)).abs() <= 1e-9 * step)
            .then_some((nodes[0], 1.0 / step));
        Ok(Self {
            name: name.into(),
            lo: nodes[0],
            hi: nodes[n - 1],
            last_cell: n - 2,
            nodes,
            uniform,
            policy,
        })
    }

    /// Axis name (with its unit, e.g. `aoa_rad`).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The nodes.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    /// Always false: an axis has at least two nodes.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// First node.
    pub fn min(&self) -> f64 {
        self.lo
    }
    /// Last node.
    pub fn max(&self) -> f64 {
        self.hi
    }
    /// The out-of-grid policy.
    pub fn policy(&self) -> OutOfGrid {
        self.policy
    }
    /// Replaces the out-of-grid policy.
    pub fn set_policy(&mut self, policy: OutOfGrid) {
        self.policy = policy;
    }

    /// Finds the cell of `x` under the axis policy.
    #[inline(always)]
    pub fn locate(&self, x: f64) -> Located {
        let (lo, hi) = (self.lo, self.hi);
        let outside = !(x >= lo && x <= hi);
        let xc = if outside && self.policy != OutOfGrid::Extrapolate {
            // NaN lands on `lo`: callers detect non-finite states themselves.
            if x > hi {
                hi
            } else {
                lo
            }
        } else {
            x
        };
        match self.uniform {
            Some((x0, inv)) => {
                // Evenly spaced nodes: the cell and the fraction come from one multiply,
                // with no search and no division (this is the simulator's hot path).
                // Truncation equals floor for u > 0, and unlike `floor` it needs no libm
                // call on the baseline x86-64 target (no SSE4.1 rounding instruction).
                let u = (xc - x0) * inv;
                let index = if u <= 0.0 {
                    0
                } else {
                    (u as usize).min(self.last_cell)
                };
                Located {
                    index,
                    frac: u - index as f64,
                    outside,
                }
            }
            None => self.locate_search(xc, outside),
        }
    }

    fn locate_search(&self, xc: f64, outside: bool) -> Located {
        let n = self.nodes.len();
        let index = self.nodes.partition_point(|&v| v <= xc).clamp(1, n - 1) - 1;
        let a = self.nodes[index];
        let b = self.nodes[index + 1];
        Located {
            index,
            frac: (xc - a) / (b - a),
            outside,
        }
    }

    /// Interpolation weights over four consecutive nodes starting at the returned index
    /// (clamped so that all four exist or, for a two-node axis, repeated).
    #[inline]
    pub(crate) fn weights(&self, loc: Located, method: Interpolation) -> ([usize; 4], [f64; 4]) {
        let i = loc.index;
        let t = loc.frac;
        let n = self.nodes.len();
        if method == Interpolation::Linear || !(0.0..=1.0).contains(&t) {
            return ([i, i + 1, i + 1, i + 1], [1.0 - t, t, 0.0, 0.0]);
        }
        let x = &self.nodes;
        let h = x[i + 1] - x[i];
        let t2 = t * t;
        let t3 = t2 * t;
        let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
        let h10 = t3 - 2.0 * t2 + t;
        let h01 = -2.0 * t3 + 3.0 * t2;
        let h11 = t3 - t2;
        // Node slots: 0 -> i-1, 1 -> i, 2 -> i+1, 3 -> i+2.
        let mut w = [0.0, h00, h01, 0.0];
        if i > 0 {
            let c = h10 * h / (x[i + 1] - x[i - 1]);
            w[2] += c;
            w[0] -= c;
        } else {
            w[2] += h10;
            w[1] -= h10;
        }
        if i + 2 < n {
            let c = h11 * h / (x[i + 2] - x[i]);
            w[3] += c;
            w[1] -= c;
        } else {
            w[2] += h11;
            w[1] -= h11;
        }
        let im1 = i.saturating_sub(1);
        let ip2 = (i + 2).min(n - 1);
        ([im1, i, i + 1, ip2], w)
    }
}

impl Axis {
    /// Interpolation weights over four consecutive nodes (as [`Axis::weights`]) together
    /// with their derivatives with respect to the coordinate, per unit of the axis.
    ///
    /// The derivative is that of the interpolant inside the cell `loc` names; at a node
    /// the interpolant of [`Interpolation::Linear`] has a kink and this is the slope of
    /// the cell on the node's upper side (the cell `locate` picks). Outside the axis
    /// under [`OutOfGrid::Clamp`] or [`OutOfGrid::Error`] the value is held, so the
    /// slopes are zero; under [`OutOfGrid::Extrapolate`] they are the edge cell's.
    pub(crate) fn weights_and_slopes(
        &self,
        loc: Located,
        method: Interpolation,
    ) -> ([usize; 4], [f64; 4], [f64; 4]) {
        let (idx, w) = self.weights(loc, method);
        let i = loc.index;
        let t = loc.frac;
        let x = &self.nodes;
        let n = x.len();
        let h = x[i + 1] - x[i];
        if loc.outside && self.policy != OutOfGrid::Extrapolate {
            return (idx, w, [0.0; 4]);
        }
        if method == Interpolation::Linear || !(0.0..=1.0).contains(&t) {
            return (idx, w, [-1.0 / h, 1.0 / h, 0.0, 0.0]);
        }
        // d/dt of the cubic Hermite basis, then d/dx = (d/dt) / h.
        let t2 = t * t;
        let d00 = 6.0 * t2 - 6.0 * t;
        let d10 = 3.0 * t2 - 4.0 * t + 1.0;
        let d01 = -6.0 * t2 + 6.0 * t;
        let d11 = 3.0 * t2 - 2.0 * t;
        let mut d = [0.0, d00, d01, 0.0];
        if i > 0 {
            let c = d10 * h / (x[i + 1] - x[i - 1]);
            d[2] += c;
            d[0] -= c;
        } else {
            d[2] += d10;
            d[1] -= d10;
        }
        if i + 2 < n {
            let c = d11 * h / (x[i + 2] - x[i]);
            d[3] += c;
            d[1] -= c;
        } else {
            d[2] += d11;
            d[1] -= d11;
        }
        for v in &mut d {
            *v /= h;
        }
        (idx, w, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_locate_uniform_and_nonuniform_agree() {
        let u = Axis::new("a", vec![0.0, 0.5, 1.0, 1.5, 2.0], OutOfGrid::Clamp).unwrap();
        let nu = Axis::new("b", vec![0.0, 0.5, 1.0, 1.5, 2.0 + 1e-3], OutOfGrid::Clamp).unwrap();
        assert!(u.uniform.is_some());
        assert!(nu.uniform.is_none());
        for &x in &[0.0, 0.2, 0.5, 0.99, 1.0, 1.49, 1.9] {
            assert_eq!(u.locate(x).index, nu.locate(x).index, "x = {x}");
        }
        assert_eq!(u.locate(2.0).index, 3);
        assert!((u.locate(2.0).frac - 1.0).abs() < 1e-12);
    }

    #[test]
    fn val_policies_outside_the_axis() {
        let mut a = Axis::new("a", vec![0.0, 1.0, 2.0], OutOfGrid::Clamp).unwrap();
        let l = a.locate(3.0);
        assert!(l.outside && l.index == 1 && (l.frac - 1.0).abs() < 1e-12);
        a.set_policy(OutOfGrid::Extrapolate);
        let l = a.locate(3.0);
        assert!(l.outside && l.index == 1 && (l.frac - 2.0).abs() < 1e-12);
        let l = a.locate(-1.0);
        assert!(l.outside && l.index == 0 && (l.frac + 1.0).abs() < 1e-12);
    }

    #[test]
    fn regress_non_increasing_axis_is_refused_with_its_position() {
        let e = Axis::new("aoa_deg", vec![0.0, 10.0, 10.0], OutOfGrid::Clamp).unwrap_err();
        assert_eq!(
            e,
            GridError::NotIncreasing {
                axis: "aoa_deg".into(),
                index: 2,
                prev: 10.0,
                next: 10.0
            }
        );
    }
}
