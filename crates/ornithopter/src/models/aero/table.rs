//! A three-dimensional table of three outputs (thrust, lift, moment).

use crate::models::aero::grid::Axis;

use crate::models::aero::grid::GridError;

use crate::models::aero::grid::Interpolation;

/// Bit set in [`TableLookup::outside`] for each axis the coordinate fell outside of.
pub const OUTSIDE_AXIS: [u8; 3] = [1, 2, 4];

/// The result of one look-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableLookup {
    /// The interpolated outputs, in the table's order.
    pub values: [f64; 3],
    /// Bit `k` set: the coordinate was outside axis `k` (see [`OUTSIDE_AXIS`]).
    pub outside: u8,
}

/// Values of three outputs on a rectilinear grid of three axes.
///
/// Node values are stored interleaved (`[out0, out1, out2]` per node) with the last axis
/// varying fastest, so one look-up touches few cache lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Table3 {
    axes: [Axis; 3],
    values: Vec<[f64; 3]>,
    interpolation: Interpolation,
}

impl Table3 {
    /// Builds a table; `values` are in row-major order with the last axis fastest.
    pub fn new(
        axes: [Axis; 3],
        values: Vec<[f64; 3]>,
        interpolation: Interpolation,
    ) -> Result<Self, GridError> {
        let expected = axes.iter().map(Axis::len).product::<usize>();
        if values.len() != expected {
            return Err(GridError::WrongSize {
                expected,
                got: values.len(),
            });
        }
        if let Some(index) = values.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(GridError::NonFiniteValue { index });
        }
        Ok(Self {
            axes,
            values,
            interpolation,
        })
    }

    /// The first node value beyond the physical range of `crate::limits`
    /// (|force| > `MAX_FORCE_N`, |moment| > `MAX_MOMENT_NM`) or not finite: its node
    /// coordinates (duty %, aoa rad, airspeed m/s), component (0 thrust, 1 lift, 2
    /// moment) and value (N or N m).
    pub fn first_implausible(&self) -> Option<([f64; 3], usize, f64)> {
        use crate::limits::MAX_FORCE_N;
        use crate::limits::MAX_MOMENT_NM;
        let limit = [MAX_FORCE_N, MAX_FORCE_N, MAX_MOMENT_NM];
        let n = [self.axes[0].len(), self.axes[1].len(), self.axes[2].len()];
        self.values.iter().enumerate().find_map(|(f, v)| {
            let c = (0..3).find(|&c| !v[c].is_finite() || v[c].abs() > limit[c])?;
            let (i, j, k) = (f / (n[1] * n[2]), (f / n[2]) % n[1], f % n[2]);
            let x = [
                self.axes[0].nodes()[i],
                self.axes[1].nodes()[j],
                self.axes[2].nodes()[k],
            ];
            Some((x, c, v[c]))
        })
    }

    /// The three axes.
    pub fn axes(&self) -> &[Axis; 3] {
        &self.axes
    }
    /// Mutable axes (to change policies).
    pub fn axes_mut(&mut self) -> &mut [Axis; 3] {
        &mut self.axes
    }
    /// Node values, last axis fastest.
    pub fn values(&self) -> &[[f64; 3]] {
        &self.values
    }
    /// Mutable node values.
    pub fn values_mut(&mut self) -> &mut [[f64; 3]] {
        &mut self.values
    }
    /// The interpolation method.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }
    /// Sets the interpolation method.
    pub fn set_interpolation(&mut self, m: Interpolation) {
        self.interpolation = m;
    }

    /// Flat index of node `(i, j, k)`.
    #[inline]
    pub fn flat(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.axes[1].len() + j) * self.axes[2].len() + k
    }

    /// The coordinates of node `(i, j, k)`.
    pub fn node(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.axes[0].nodes()[i],
            self.axes[1].nodes()[j],
            self.axes[2].nodes()[k],
        ]
    }

    /// Interpolates at `x`, applying each axis's out-of-grid policy and flagging every
    /// axis that `x` fell outside of.
    #[inline]
    pub fn lookup(&self, x: [f64; 3]) -> TableLookup {
        let l0 = self.axes[0].locate(x[0]);
        let l1 = self.axes[1].locate(x[1]);
        let l2 = self.axes[2].locate(x[2]);
        let outside = (l0.outside as u8) | ((l1.outside as u8) << 1) | ((l2.outside as u8) << 2);
        let values = match self.interpolation {
            Interpolation::Linear => self.trilinear(l0, l1, l2),
            Interpolation::Cubic => self.tensor4(l0, l1, l2),
        };
        TableLookup { values, outside }
    }

    #[inline]
    fn trilinear(
        &self,
        l0: crate::models::aero::grid::Located,
        l1: crate::models::aero::grid::Located,
        l2: crate::models::aero::grid::Located,
    ) -> [f64; 3] {
        let n2 = self.axes[2].len();
        let n1 = self.axes[1].len();
        let base = (l0.index * n1 + l1.index) * n2 + l2.index;
        let s1 = n2;
        let s0 = n1 * n2;
        let (t0, t1, t2) = (l0.frac, l1.frac, l2.frac);
        // One bounds check for the whole cell, then plain indexing inside it.
        let v = &self.values[base..=base + s0 + s1 + 1];
        let (c000, c001) = (v[0], v[1]);
        let (c010, c011) = (v[s1], v[s1 + 1]);
        let (c100, c101) = (v[s0], v[s0 + 1]);
        let (c110, c111) = (v[s0 + s1], v[s0 + s1 + 1]);
        let mut out = [0.0; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
            let a00 = lerp(c000[c], c001[c], t2);
            let a01 = lerp(c010[c], c011[c], t2);
            let a10 = lerp(c100[c], c101[c], t2);
            let a11 = lerp(c110[c], c111[c], t2);
            *o = lerp(lerp(a00, a01, t1), lerp(a10, a11, t1), t0);
        }
        out
    }

    fn tensor4(
        &self,
        l0: crate::models::aero::grid::Located,
        l1: crate::models::aero::grid::Located,
        l2: crate::models::aero::grid::Located,
    ) -> [f64; 3] {
        let m = self.interpolation;
        let (i0, w0) = self.axes[0].weights(l0, m);
        let (i1, w1) = self.axes[1].weights(l1, m);
        let (i2, w2) = self.axes[2].weights(l2, m);
        let mut out = [0.0; 3];
        for a in 0..4 {
            if w0[a] == 0.0 {
                continue;
            }
            for b in 0..4 {
                let wab = w0[a] * w1[b];
                if wab == 0.0 {
                    continue;
                }
                for c in 0..4 {
                    let w = wab * w2[c];
                    if w == 0.0 {
                        continue;
                    }
                    let v = &self.values[self.flat(i0[a], i1[b], i2[c])];
                    out[0] += w * v[0];
                    out[1] += w * v[1];
                    out[2] += w * v[2];
                }
            }
        }
        out
    }
}

impl Table3 {
    /// Interpolates at `x` like [`Table3::lookup`] and also returns the exact gradient of
    /// the interpolant: `grad[c][k]` is the derivative of output `c` with respect to
    /// coordinate `k`, per unit of that axis.
    ///
    /// Both interpolants are differentiable inside a cell (multilinear: each output is a
    /// product of linear factors; cubic: of Hermite polynomials), so the gradient is the
    /// tensor product of the weights with one factor replaced by its derivative. On a
    /// cell face the multilinear gradient is the one-sided value of the cell the look-up
    /// uses; outside a clamped axis the derivative along it is zero.
    pub fn lookup_with_gradient(&self, x: [f64; 3]) -> (TableLookup, [[f64; 3]; 3]) {
        let l = [
            self.axes[0].locate(x[0]),
            self.axes[1].locate(x[1]),
            self.axes[2].locate(x[2]),
        ];
        let outside =
            (l[0].outside as u8) | ((l[1].outside as u8) << 1) | ((l[2].outside as u8) << 2);
        let m = self.interpolation;
        let (i0, w0, d0) = self.axes[0].weights_and_slopes(l[0], m);
        let (i1, w1, d1) = self.axes[1].weights_and_slopes(l[1], m);
        let (i2, w2, d2) = self.axes[2].weights_and_slopes(l[2], m);
        let mut values = [0.0; 3];
        let mut grad = [[0.0; 3]; 3];
        for a in 0..4 {
            for b in 0..4 {
                for c in 0..4 {
                    let w = w0[a] * w1[b] * w2[c];
                    let g = [
                        d0[a] * w1[b] * w2[c],
                        w0[a] * d1[b] * w2[c],
                        w0[a] * w1[b] * d2[c],
                    ];
                    if w == 0.0 && g == [0.0; 3] {
                        continue;
                    }
                    let v = &self.values[self.flat(i0[a], i1[b], i2[c])];
                    for o in 0..3 {
                        values[o] += w * v[o];
                        for k in 0..3 {
                            grad[o][k] += g[k] * v[o];
                        }
                    }
                }
            }
        }
        (TableLookup { values, outside }, grad)
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // parallel arrays read clearer by index
mod tests {
    use super::*;
    use crate::models::aero::grid::OutOfGrid;
    use proptest::prelude::*;

    fn grid(f: impl Fn([f64; 3]) -> [f64; 3], m: Interpolation) -> Table3 {
        let a0 = Axis::new(
            "d",
            vec![50.0, 60.0, 70.0, 80.0, 90.0, 100.0],
            OutOfGrid::Clamp,
        )
        .unwrap();
        let a1 = Axis::new("a", vec![-1.2, -0.5, 0.0, 0.3, 0.9, 1.5], OutOfGrid::Clamp).unwrap();
        let a2 = Axis::new(
            "v",
            vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0],
            OutOfGrid::Clamp,
        )
        .unwrap();
        let mut vals = Vec::new();
        for &d in a0.nodes() {
            for &a in a1.nodes() {
                for &v in a2.nodes() {
                    vals.push(f([d, a, v]));
                }
            }
        }
        Table3::new([a0, a1, a2], vals, m).unwrap()
    }

    fn wiggly(x: [f64; 3]) -> [f64; 3] {
        [
            (x[0] * 0.1).sin() + x[1] * x[2],
            x[1].cos() * x[2] * x[2],
            x[0] * 0.01 - x[1] * x[1] * x[1],
        ]
    }

    #[test]
    fn val_exact_at_nodes_for_both_methods() {
        for m in [Interpolation::Linear, Interpolation::Cubic] {
            let t = grid(wiggly, m);
            for i in 0..6 {
                for j in 0..6 {
                    for k in 0..7 {
                        let x = t.node(i, j, k);
                        let got = t.lookup(x).values;
                        let want = wiggly(x);
                        for c in 0..3 {
                            assert!((got[c] - want[c]).abs() < 1e-12, "{m:?} {x:?}");
                        }
                    }
                }
            }
        }
    }

    proptest! {
        #[test]
        fn val_linear_functions_are_reproduced(
            d in 50.0f64..100.0, a in -1.2f64..1.5, v in 0.0f64..3.0, cubic in any::<bool>()
        ) {
            let lin = |x: [f64; 3]| [1.0 + 2.0 * x[0] - 3.0 * x[1] + 0.5 * x[2], -x[2], 0.1 * x[0] + x[1]];
            let m = if cubic { Interpolation::Cubic } else { Interpolation::Linear };
            let t = grid(lin, m);
            let got = t.lookup([d, a, v]);
            let want = lin([d, a, v]);
            prop_assert_eq!(got.outside, 0);
            for c in 0..3 {
                prop_assert!((got.values[c] - want[c]).abs() < 1e-9);
            }
        }

        #[test]
        fn val_multilinear_stays_within_the_cell_corners(
            d in 50.0f64..100.0, a in -1.2f64..1.5, v in 0.0f64..3.0
        ) {
            let t = grid(wiggly, Interpolation::Linear);
            let got = t.lookup([d, a, v]).values;
            let l = [t.axes[0].locate(d), t.axes[1].locate(a), t.axes[2].locate(v)];
            for c in 0..3 {
                let mut lo = f64::INFINITY;
                let mut hi = f64::NEG_INFINITY;
                for di in 0..2 { for dj in 0..2 { for dk in 0..2 {
                    let val = t.values[t.flat(l[0].index + di, l[1].index + dj, l[2].index + dk)][c];
                    lo = lo.min(val);
                    hi = hi.max(val);
                }}}
                prop_assert!(got[c] >= lo - 1e-12 && got[c] <= hi + 1e-12);
            }
        }
    }

    #[test]
    fn val_gradient_matches_central_differences_inside_cells() {
        for m in [Interpolation::Linear, Interpolation::Cubic] {
            let t = grid(wiggly, m);
            // Points away from cell faces, where both interpolants are smooth.
            for x in [[63.0, 0.17, 1.23], [88.0, -0.8, 0.31], [51.5, 1.1, 2.77]] {
                let (look, g) = t.lookup_with_gradient(x);
                let plain = t.lookup(x).values;
                for c in 0..3 {
                    assert!((look.values[c] - plain[c]).abs() < 1e-12, "{m:?}");
                }
                for k in 0..3 {
                    let h = 1e-6;
                    let (mut xp, mut xm) = (x, x);
                    xp[k] += h;
                    xm[k] -= h;
                    let (fp, fm) = (t.lookup(xp).values, t.lookup(xm).values);
                    for c in 0..3 {
                        let fd = (fp[c] - fm[c]) / (2.0 * h);
                        assert!(
                            (g[c][k] - fd).abs() < 1e-6 * fd.abs().max(1.0),
                            "{m:?} x {x:?} out {c} axis {k}: exact {} fd {fd}",
                            g[c][k]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn val_gradient_is_zero_along_a_clamped_axis_outside_it() {
        let t = grid(wiggly, Interpolation::Linear);
        let (_, g) = t.lookup_with_gradient([120.0, 0.17, 1.23]);
        assert!(g.iter().all(|row| row[0] == 0.0));
        assert!(g.iter().any(|row| row[1] != 0.0));
    }

    #[test]
    fn val_out_of_grid_is_flagged_per_axis_and_clamped() {
        let t = grid(wiggly, Interpolation::Linear);
        let r = t.lookup([120.0, 0.0, 1.0]);
        assert_eq!(r.outside, OUTSIDE_AXIS[0]);
        assert_eq!(r.values, t.lookup([100.0, 0.0, 1.0]).values);
        let r = t.lookup([70.0, 2.0, -1.0]);
        assert_eq!(r.outside, OUTSIDE_AXIS[1] | OUTSIDE_AXIS[2]);
    }

    #[test]
    fn val_extrapolation_continues_the_edge_trend() {
        let lin = |x: [f64; 3]| [x[2] * 2.0, 0.0, 0.0];
        let mut t = grid(lin, Interpolation::Linear);
        t.axes_mut()[2].set_policy(OutOfGrid::Extrapolate);
        let r = t.lookup([60.0, 0.0, 4.0]);
        assert!((r.values[0] - 8.0).abs() < 1e-12);
        assert_eq!(r.outside, OUTSIDE_AXIS[2]);
    }

    #[test]
    fn regress_wrong_size_and_nan_are_refused() {
        let a = || Axis::new("a", vec![0.0, 1.0], OutOfGrid::Clamp).unwrap();
        assert_eq!(
            Table3::new([a(), a(), a()], vec![[0.0; 3]; 7], Interpolation::Linear).unwrap_err(),
            GridError::WrongSize {
                expected: 8,
                got: 7
            }
        );
        let mut v = vec![[0.0; 3]; 8];
        v[5][1] = f64::NAN;
        assert_eq!(
            Table3::new([a(), a(), a()], v, Interpolation::Linear).unwrap_err(),
            GridError::NonFiniteValue { index: 5 }
        );
    }
}
