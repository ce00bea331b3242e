//! 3-D surfaces over a grid, in MATLAB's default view.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::heatmap::check_grid;
use super::*;

/// MATLAB's default 3-D view: azimuth -37.5 deg, elevation 30 deg.
pub(super) const AZIMUTH_DEG: f64 = -37.5;
pub(super) const ELEVATION_DEG: f64 = 30.0;
/// Height of the plot box relative to its (unit) width and depth, close to MATLAB's.
pub(super) const BOX_HEIGHT: f64 = 0.75;

/// Orthographic projection from the unit plot box to pixels.
pub(super) struct View {
    pub(super) right: [f64; 3],
    pub(super) up: [f64; 3],
    pub(super) toward: [f64; 3],
    pub(super) scale: f64,
    pub(super) origin: (f64, f64),
}

pub(super) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl View {
    pub(super) fn new(az_deg: f64, el_deg: f64) -> Self {
        let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
        // Same conventions as MATLAB's `view(az, el)`: az = 0 looks along +y.
        View {
            right: [az.cos(), az.sin(), 0.0],
            up: [-el.sin() * az.sin(), el.sin() * az.cos(), el.cos()],
            toward: [el.cos() * az.sin(), -el.cos() * az.cos(), el.sin()],
            scale: 1.0,
            origin: (0.0, 0.0),
        }
    }

    /// Scales and centres the projection so the plot box fills `x0..x1, y0..y1`.
    pub(super) fn fit(&mut self, corners: &[[f64; 3]], (x0, x1): (f64, f64), (y0, y1): (f64, f64)) {
        let a = finite_extent(corners.iter().map(|&c| dot(c, self.right))).unwrap_or((0.0, 1.0));
        let b = finite_extent(corners.iter().map(|&c| dot(c, self.up))).unwrap_or((0.0, 1.0));
        self.scale = ((x1 - x0) / (a.1 - a.0)).min((y1 - y0) / (b.1 - b.0));
        let cx = 0.5 * (x0 + x1) - self.scale * 0.5 * (a.0 + a.1);
        let cy = 0.5 * (y0 + y1) + self.scale * 0.5 * (b.0 + b.1);
        self.origin = (cx, cy);
    }

    pub(super) fn px(&self, p: [f64; 3]) -> (i32, i32) {
        let (x, y) = self.pxf(p);
        (x.round() as i32, y.round() as i32)
    }

    pub(super) fn pxf(&self, p: [f64; 3]) -> (f64, f64) {
        (
            self.origin.0 + self.scale * dot(p, self.right),
            self.origin.1 - self.scale * dot(p, self.up),
        )
    }

    /// Larger is nearer the viewer.
    pub(super) fn depth(&self, p: [f64; 3]) -> f64 {
        dot(p, self.toward)
    }
}

/// Text anchor that keeps a label on the outer side of a point displaced by `(dx, dy)` pixels.
pub(super) fn outward_anchor(dx: f64, dy: f64) -> Pos {
    let n = dx.hypot(dy).max(1e-9);
    let h = if dx / n > 0.35 {
        HPos::Left
    } else if dx / n < -0.35 {
        HPos::Right
    } else {
        HPos::Center
    };
    let v = if dy / n > 0.35 {
        VPos::Top
    } else if dy / n < -0.35 {
        VPos::Bottom
    } else {
        VPos::Center
    };
    Pos::new(h, v)
}

impl SurfacePlot {
    pub(super) fn checked(&self) -> Result<(Span, Span, Span), PlotError> {
        let what = format!("surface \"{}\"", self.title);
        check_grid(&what, &self.xs, &self.ys, &self.z)?;
        if self.xs.len() < 2 || self.ys.len() < 2 {
            return Err(PlotError::Empty(format!(
                "{what} needs at least a 2 by 2 grid"
            )));
        }
        let has_patch = (0..self.ys.len() - 1).any(|j| {
            (0..self.xs.len() - 1).any(|i| {
                [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
                    .iter()
                    .all(|&(i, j)| self.z[j][i].is_finite())
            })
        });
        if !has_patch {
            return Err(PlotError::Empty(format!("{what} has no finite patch")));
        }
        let xr = finite_extent(self.xs.iter().copied()).unwrap_or((0.0, 1.0));
        let yr = finite_extent(self.ys.iter().copied()).unwrap_or((0.0, 1.0));
        let zr = finite_extent(self.z.iter().flatten().copied()).unwrap_or((0.0, 1.0));
        let check = |n: &str, r: (f64, f64)| {
            if r.1 > r.0 {
                Ok(r)
            } else {
                Err(PlotError::Invalid(format!(
                    "{what}: {n} grid has zero extent"
                )))
            }
        };
        Ok((check("x", xr)?, check("y", yr)?, zr))
    }
}

impl Figure for SurfacePlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let (xr, yr, zdata) = self.checked()?;
        let zdata_c = if zdata.1 > zdata.0 {
            zdata
        } else {
            pad_range(zdata, 0.05)
        };
        // Like MATLAB, the vertical axis ends on round ticks while x and y stay tight.
        let zstep = nice_step(zdata_c.1 - zdata_c.0, 5);
        let zr = (
            (zdata_c.0 / zstep - 1e-9).floor() * zstep,
            (zdata_c.1 / zstep + 1e-9).ceil() * zstep,
        );
        // The lowest z label would sit on the corner where the y labels end; skip it.
        let zt_ticks: Vec<f64> = ticks_every(zr.0, zr.1, zstep)
            .into_iter()
            .filter(|&z| z > zr.0 + 0.5 * zstep)
            .collect();
        let h = BOX_HEIGHT;
        let to_box = |x: f64, y: f64, z: f64| {
            [
                normalized(x, xr) - 0.5,
                normalized(y, yr) - 0.5,
                (normalized(z, zr) - 0.5) * h,
            ]
        };

        let body = frame(root, &self.title, self.note.as_deref())?;
        let (w, _) = body.dim_in_pixel();
        let (main, side) = body.split_horizontally(w.saturating_sub(COLORBAR_WIDTH));
        let (mw, mh) = main.dim_in_pixel();

        let mut view = View::new(AZIMUTH_DEG, ELEVATION_DEG);
        let corners: Vec<[f64; 3]> = (0..8)
            .map(|k| {
                let s = |bit: usize| if k & bit != 0 { 0.5 } else { -0.5 };
                [s(1), s(2), s(4) * h]
            })
            .collect();
        // Room for z ticks and label on the left, x and y ticks and labels below.
        view.fit(
            &corners,
            (110.0, mw as f64 - 40.0),
            (10.0, mh as f64 - 45.0),
        );

        // Back panels: the walls on the far side of the viewer, plus the floor.
        let far = |c: f64| if c > 0.0 { -0.5 } else { 0.5 };
        let (fx, fy) = (far(view.toward[0]), far(view.toward[1]));
        let fz = if view.toward[2] > 0.0 {
            -0.5 * h
        } else {
            0.5 * h
        };
        let (nx, ny) = (-fx, -fy);
        let panel = RGBColor(246, 246, 246);
        let grid = RGBColor(215, 215, 215);
        let quad = |pts: [[f64; 3]; 4]| pts.iter().map(|&p| view.px(p)).collect::<Vec<_>>();
        let zb = -0.5 * h;
        let zt = 0.5 * h;
        for pts in [
            [
                [-0.5, -0.5, fz],
                [0.5, -0.5, fz],
                [0.5, 0.5, fz],
                [-0.5, 0.5, fz],
            ],
            [[fx, -0.5, zb], [fx, 0.5, zb], [fx, 0.5, zt], [fx, -0.5, zt]],
            [[-0.5, fy, zb], [0.5, fy, zb], [0.5, fy, zt], [-0.5, fy, zt]],
        ] {
            let poly = quad(pts);
            main.draw(&Polygon::new(poly.clone(), panel.filled()))?;
            let mut closed = poly;
            closed.push(closed[0]);
            main.draw(&PathElement::new(closed, RGBColor(170, 170, 170)))?;
        }
        let xt = nice_ticks(xr.0, xr.1, 5);
        let yt = nice_ticks(yr.0, yr.1, 5);
        let line = |a: [f64; 3], b: [f64; 3]| PathElement::new(vec![view.px(a), view.px(b)], grid);
        for &x in &xt {
            let bx = to_box(x, yr.0, zr.0)[0];
            main.draw(&line([bx, -0.5, fz], [bx, 0.5, fz]))?;
            main.draw(&line([bx, fy, zb], [bx, fy, zt]))?;
        }
        for &y in &yt {
            let by = to_box(xr.0, y, zr.0)[1];
            main.draw(&line([-0.5, by, fz], [0.5, by, fz]))?;
            main.draw(&line([fx, by, zb], [fx, by, zt]))?;
        }
        for &z in &zt_ticks {
            let bz = to_box(xr.0, yr.0, z)[2];
            main.draw(&line([fx, -0.5, bz], [fx, 0.5, bz]))?;
            main.draw(&line([-0.5, fy, bz], [0.5, fy, bz]))?;
        }

        // Patches, far to near (painter's algorithm): adequate for a height field seen
        // from above, which is all `surf` of a grid can produce.
        let (cols, rows) = (self.xs.len(), self.ys.len());
        let mut patches = Vec::with_capacity((cols - 1) * (rows - 1));
        for j in 0..rows - 1 {
            for i in 0..cols - 1 {
                let idx = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
                if idx.iter().any(|&(i, j)| !self.z[j][i].is_finite()) {
                    continue;
                }
                let p = idx.map(|(i, j)| to_box(self.xs[i], self.ys[j], self.z[j][i]));
                let mean_z = idx.iter().map(|&(i, j)| self.z[j][i]).sum::<f64>() / 4.0;
                let centre = [0, 1, 2].map(|a| p.iter().map(|q| q[a]).sum::<f64>() / 4.0);
                patches.push((view.depth(centre), p, mean_z));
            }
        }
        patches.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Black edges as in MATLAB while the mesh is coarse enough to read; on fine grids
        // they would blacken the surface, so patches are outlined in their own colour to
        // hide anti-aliasing seams.
        let edges = cols <= 60 && rows <= 60;
        for (_, p, mean_z) in &patches {
            let c = colormap(normalized(*mean_z, zdata_c));
            let mut poly: Vec<(i32, i32)> = p.iter().map(|&q| view.px(q)).collect();
            main.draw(&Polygon::new(poly.clone(), c.filled()))?;
            poly.push(poly[0]);
            let edge = if edges {
                RGBColor(30, 30, 30).mix(0.6)
            } else {
                c.to_rgba()
            };
            main.draw(&PathElement::new(poly, edge))?;
        }

        // Axes: x along the near edge at y = ny, y along the near edge at x = nx, z up the
        // vertical edge that is leftmost on screen.
        let axis = RGBColor(60, 60, 60);
        let tick_style = text(12.0);
        let label_style = text(15.0);
        let draw_axis = |a: [f64; 3],
                         b: [f64; 3],
                         out: [f64; 3],
                         ticks: &[(f64, [f64; 3])],
                         label: &str,
                         vertical: bool|
         -> Result<(), PlotError> {
            main.draw(&PathElement::new(vec![view.px(a), view.px(b)], axis))?;
            let o0 = view.pxf([0.0; 3]);
            let o1 = view.pxf(out);
            let (dx, dy) = (o1.0 - o0.0, o1.1 - o0.1);
            let n = dx.hypot(dy).max(1e-9);
            let (ux, uy) = (dx / n, dy / n);
            let pos = outward_anchor(dx, dy);
            let mut reach: f64 = 0.0;
            let span = match (ticks.first(), ticks.last()) {
                (Some(a), Some(b)) => b.0 - a.0,
                _ => 0.0,
            };
            for (v, p) in ticks {
                let (x, y) = view.pxf(*p);
                main.draw(&PathElement::new(
                    vec![
                        (x.round() as i32, y.round() as i32),
                        ((x + 5.0 * ux).round() as i32, (y + 5.0 * uy).round() as i32),
                    ],
                    axis,
                ))?;
                let s = tick_label(*v, span);
                let (tw, th) = main.estimate_text_size(&s, &tick_style)?;
                // How far the label extends along the outward direction, so the axis
                // title can clear the longest one.
                reach = reach.max((tw as f64 * ux).abs() + (th as f64 * uy).abs());
                main.draw(&Text::new(
                    s,
                    ((x + 9.0 * ux).round() as i32, (y + 9.0 * uy).round() as i32),
                    tick_style.pos(pos),
                ))?;
            }
            if !label.is_empty() {
                let mid = [0, 1, 2].map(|k| 0.5 * (a[k] + b[k]));
                let (x, y) = view.pxf(mid);
                let d = 16.0 + reach;
                let at = ((x + d * ux).round() as i32, (y + d * uy).round() as i32);
                let style = if vertical {
                    label_style
                        .transform(FontTransform::Rotate270)
                        .pos(Pos::new(HPos::Center, VPos::Bottom))
                } else {
                    label_style.pos(pos)
                };
                main.draw(&Text::new(label.to_string(), at, style))?;
            }
            Ok(())
        };
        let xticks: Vec<(f64, [f64; 3])> = xt
            .iter()
            .map(|&x| (x, [to_box(x, yr.0, zr.0)[0], ny, zb]))
            .collect();
        draw_axis(
            [-0.5, ny, zb],
            [0.5, ny, zb],
            [0.0, ny, 0.0],
            &xticks,
            &self.x_label,
            false,
        )?;
        let yticks: Vec<(f64, [f64; 3])> = yt
            .iter()
            .map(|&y| (y, [nx, to_box(xr.0, y, zr.0)[1], zb]))
            .collect();
        draw_axis(
            [nx, -0.5, zb],
            [nx, 0.5, zb],
            [nx, 0.0, 0.0],
            &yticks,
            &self.y_label,
            false,
        )?;
        let left = [[nx, fy], [fx, ny], [nx, ny], [fx, fy]]
            .into_iter()
            .min_by(|a, b| {
                view.pxf([a[0], a[1], 0.0])
                    .0
                    .total_cmp(&view.pxf([b[0], b[1], 0.0]).0)
            })
            .unwrap_or([nx, fy]);
        let (lx, ly) = (left[0], left[1]);
        // "Outward" for the z axis is straight left on screen.
        let out = [-view.right[0], -view.right[1], 0.0];
        let zticks: Vec<(f64, [f64; 3])> = zt_ticks
            .iter()
            .map(|&z| (z, [lx, ly, to_box(xr.0, yr.0, z)[2]]))
            .collect();
        let zout = [out[0], out[1], out[2]];
        draw_axis(
            [lx, ly, zb],
            [lx, ly, zt],
            zout,
            &zticks,
            &self.z_label,
            true,
        )?;

        // The bar spans the plot box's height on screen, as MATLAB's does.
        let (top, bottom) =
            finite_extent(corners.iter().map(|&c| view.pxf(c).1)).unwrap_or((30.0, 500.0));
        let main_y = main.get_base_pixel().1 - side.get_base_pixel().1;
        let bar = (main_y + top.round() as i32, main_y + bottom.round() as i32);
        draw_colorbar(&side, bar, zdata_c, &self.z_label)
    }
}
