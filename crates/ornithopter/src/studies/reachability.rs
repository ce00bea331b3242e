//! Backward reachable sets of the window traversal (report Figure 4.4).
//!
//! Two sets over a grid of start positions, each launched facing the window plane
//! (heading 0 in the scenario frame):
//!
//! - the **geometric** set: starts from which a path with turning radius at least
//!   `r_min` can cross the window plane inside the opening, computed from the geometry
//!   alone;
//! - the **closed-loop** set: starts from which the simulated camera-guided loop,
//!   without noise, goes through the window.
//!
//! # Geometry
//!
//! Start at lateral distance `a` outside the nearer usable edge of the opening and
//! distance `h` before the plane, heading perpendicular to it. Among paths of bounded
//! curvature, turning at the limit towards the opening and then flying straight
//! maximises the lateral displacement at the plane; its lateral reach
//! `r(1 - cos phi) + (h - r sin phi) tan phi` grows with the turn angle `phi`, so for
//! `h < r` the best is to turn all the way, reaching `r - sqrt(r^2 - h^2)`, and for
//! `h >= r` any displacement is reachable. Hence the start is infeasible exactly when
//! the nearer edge point lies strictly inside the minimum turning circle on the
//! window's side, centred `r` towards the window from the start:
//! `(r - a)^2 + h^2 < r^2` (with `a > 0`). Starts on or beyond the plane are infeasible.

use serde::Serialize;

use crate::studies::shard::Shard;
use crate::studies::window::scenario::WindowParams;

use crate::studies::window::yaw_plane::WindowSim;

/// Whether a start at `(x_m, y_m)` heading perpendicular to the window plane can
/// geometrically reach the opening with turning radius `min_radius_m`.
pub fn geometric_feasible(x_m: f64, y_m: f64, window: &WindowParams, min_radius_m: f64) -> bool {
    let h = window.plane_y_m - y_m;
    if h <= 0.0 {
        return false;
    }
    let a = (x_m - window.center_x_m).abs() - window.usable_half_width_m();
    if a <= 0.0 {
        return true;
    }
    let r = min_radius_m;
    (r - a).powi(2) + h * h >= r * r
}

/// One cell of the reachable-set study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReachCell {
    /// Start x, m.
    pub x_m: f64,
    /// Start y, m.
    pub y_m: f64,
    /// Geometrically able to reach the opening.
    pub geometric_feasible: bool,
    /// The noise-free closed loop goes through the window.
    pub closed_loop_success: bool,
    /// Outcome of the closed-loop flight (`success`, `left_view`, ...).
    pub outcome: &'static str,
}

/// Both sets on a grid of spacing `grid_m`, flights run in parallel (deterministic:
/// no randomness is involved).
pub fn reachable_set(
    sim: &WindowSim,
    grid_m: f64,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<ReachCell> {
    reachable_set_sharded(sim, grid_m, Shard::WHOLE, progress)
        .into_iter()
        .map(|(_, c)| c)
        .collect()
}

/// Shard `shard` of [`reachable_set`]: the cells of [`WindowSim::start_cells`] whose
/// index the shard owns, each with its index.
pub fn reachable_set_sharded(
    sim: &WindowSim,
    grid_m: f64,
    shard: Shard,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<(u64, ReachCell)> {
    let cells = sim.start_cells(grid_m);
    let r = sim.scenario.vehicle.min_radius_m();
    crate::studies::montecarlo::run_monte_carlo(
        cells.len() as u64,
        0,
        |i, _| cells[i as usize],
        |_, &(x, y)| {
            let o = sim.fly(&sim.nominal_launch(x, y, 0.0), None, None);
            ReachCell {
                x_m: x,
                y_m: y,
                geometric_feasible: geometric_feasible(x, y, &sim.scenario.window, r),
                closed_loop_success: o.is_success(),
                outcome: o.reason(),
            }
        },
        &|i| shard.owns(i),
        progress,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::window::scenario::WindowScenario;

    fn window() -> WindowParams {
        WindowParams {
            plane_y_m: 0.0,
            ..Default::default()
        }
    }

    #[test]
    fn val_geometry_matches_hand_worked_cases() {
        let w = window();
        let r = 1.07;
        // In line with the opening: always feasible.
        assert!(geometric_feasible(0.3, -0.05, &w, r));
        // h >= r: any lateral offset can be made up.
        assert!(geometric_feasible(2.0, -1.07, &w, r));
        // h = 0.5: reach r - sqrt(r^2 - h^2) = 1.07 - 0.94600 = 0.12400 m past the edge.
        let reach = r - (r * r - 0.25f64).sqrt();
        assert!((reach - 0.124).abs() < 1e-3);
        assert!(geometric_feasible(0.33 + reach - 1e-6, -0.5, &w, r));
        assert!(!geometric_feasible(0.33 + reach + 1e-6, -0.5, &w, r));
        assert!(!geometric_feasible(-(0.33 + reach + 1e-6), -0.5, &w, r));
        // Half the opening's width of clearance makes the usable opening narrower.
        let narrow = WindowParams {
            clearance_m: 0.13,
            ..w.clone()
        };
        assert!(!geometric_feasible(0.33 + reach - 1e-3, -0.5, &narrow, r));
        // On or beyond the plane.
        assert!(!geometric_feasible(0.0, 0.0, &w, r));
    }

    #[test]
    fn val_closed_loop_cannot_beat_geometry() {
        let sim = WindowSim::new(&WindowScenario::default()).unwrap();
        let cells = reachable_set(&sim, 0.1, &|_| {});
        assert!(!cells.is_empty());
        let infeasible = cells.iter().filter(|c| !c.geometric_feasible).count();
        assert!(
            infeasible > 0,
            "default view must include infeasible corners"
        );
        for c in &cells {
            assert!(c.geometric_feasible || !c.closed_loop_success, "{c:?}");
        }
        // In front of the camera the closed loop succeeds.
        let front = cells
            .iter()
            .find(|c| c.x_m == 0.0 && (c.y_m - 0.8).abs() < 1e-9)
            .unwrap();
        assert!(front.closed_loop_success);
    }
}
