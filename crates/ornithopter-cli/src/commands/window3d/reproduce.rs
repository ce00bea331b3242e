//! The 3-D window study's part of the report: its map and protocols at the report's
//! settings.

use super::*;

/// Grid of the maps in `reproduce`, m (coarser than the study's 0.1 m, so that the whole
/// report stays a matter of seconds; `window3d montecarlo` draws the full map).
pub(super) const REPRODUCE_GRID_M: f64 = 0.2;
/// Trials per cell of the maps in `reproduce`.
pub(super) const REPRODUCE_TRIALS: u64 = 20;

/// The 3-D window studies of `reproduce`: the position map beside the 2-D one, the height
/// map, and the report's front and edge protocols in 3-D and 2-D. Files are staged in
/// `out`; the caller commits them.
pub fn reproduce(
    m: &ornithopter::pipeline::LoadedModel,
    out: &Path,
) -> Result<(Vec<crate::report::FigureEntry>, serde_json::Value)> {
    use crate::report::FigureEntry;
    let sc = load_scenario(None, &[])?;
    let params = parse_window3d_params(&[])?;
    let vehicle = Vehicle3d::with_default_lateral(m.body, m.aero.clone());
    let sim = Window3dSim::new(&sc, &params, &vehicle)?;
    let seed = sc.study.seed;
    let opts = MapOptions {
        trials: REPRODUCE_TRIALS,
        seed,
    };
    let cells = sim.position_cells(REPRODUCE_GRID_M);
    let r3 = without_index(success_map(&sim, &cells, &opts, Select::All, &|_| {}));
    let cells2 = sim.plane.start_cells(REPRODUCE_GRID_M);
    let m2 = without_index(success_map(
        &sim.plane,
        &cells2,
        &opts,
        Select::All,
        &|_| {},
    ));
    let p2: Vec<f64> = r3
        .iter()
        .map(|c| {
            m2.iter()
                .find(|d| d.x_m == c.x_m && d.y_m == c.y_m)
                .map_or(f64::NAN, |d| d.probability)
        })
        .collect();
    write_text(&out.join("window3d_map.csv"), &map_csv(&r3, Some(&p2)))?;
    let flown = (REPRODUCE_GRID_M, REPRODUCE_TRIALS);
    let (fig4, fig5, fig6) = (
        out.join("fig3d_4"),
        out.join("fig3d_5"),
        out.join("fig3d_6"),
    );
    map_figures(
        &sim,
        MapKind::Position,
        &r3,
        Some(&p2),
        flown,
        "",
        &fig4,
        &fig5,
    )?;
    let hcells = sim.height_cells(REPRODUCE_GRID_M);
    let rh = without_index(success_map(&sim, &hcells, &opts, Select::All, &|_| {}));
    write_text(&out.join("window3d_height.csv"), &map_csv(&rh, None))?;
    map_figures(&sim, MapKind::Height, &rh, None, flown, "", &fig6, &fig6)?;
    // The report's protocols: 20 front launches (seed 42) and 60 edge launches (43).
    let front = front_protocol_starts(&sim, 20);
    let edge = edge_protocol_starts3d(&sim);
    let flat = |v: &[(f64, f64, f64)]| v.iter().map(|&(x, y, _)| (x, y)).collect::<Vec<_>>();
    let rate3 = |starts: &[(f64, f64, f64)], seed: u64| {
        success_rate(&without_index(protocol_trials(
            &sim,
            starts,
            seed,
            Select::All,
        )))
    };
    let rate2 = |starts: &[(f64, f64)], seed: u64| {
        success_rate(&without_index(protocol_trials(
            &sim.plane,
            starts,
            seed,
            Select::All,
        )))
    };
    let mean = |v: &[f64]| {
        let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        f.iter().sum::<f64>() / f.len().max(1) as f64
    };
    let total3 = |r: &[Cell3dResult]| {
        r.iter().map(|c| c.successes).sum::<u64>() as f64
            / r.iter().map(|c| c.trials).sum::<u64>().max(1) as f64
    };
    let summary = serde_json::json!({
        "grid_m": REPRODUCE_GRID_M,
        "trials_per_cell": REPRODUCE_TRIALS,
        "seed": seed,
        "position_map": { "cells": r3.len(), "success_3d": total3(&r3), "success_2d_same_cells": mean(&p2) },
        "height_map": { "cells": rh.len(), "success_3d": total3(&rh), "x_m": sim.params.height_map_x_m },
        "protocols": {
            "front": { "launches": front.len(), "success_3d": rate3(&front, 42), "success_2d": rate2(&flat(&front), 42), "report": 0.8 },
            "edge": { "launches": edge.len(), "success_3d": rate3(&edge, 43), "success_2d": rate2(&flat(&edge), 43), "report": 0.5 },
        },
    });
    let p = &summary["protocols"];
    let figs = vec![
        FigureEntry {
            id: "3D.4".into(),
            title: "Window success map in 3-D".into(),
            caption: format!(
                "Monte Carlo success of the camera-guided window traversal flown by the 3-D body (heading through the heading loop, altitude through the duty cycle; the opening is 0.66 m wide and 0.94 m tall), launches from the report's hand-launch condition at {:.2} m height, uniform headings, {REPRODUCE_TRIALS} trials per {REPRODUCE_GRID_M} m cell (`window3d montecarlo` draws the full 0.1 m map): {:.1} % overall, against {:.1} % for the yaw plane on the same cells (Figure 3D.5). Report's protocols in 3-D: front {:.0} % (2-D {:.0} %, report 80 %), edges {:.0} % (2-D {:.0} %, report 50 %).",
                sim.params.launch_height_m,
                100.0 * total3(&r3),
                100.0 * mean(&p2),
                100.0 * p["front"]["success_3d"].as_f64().unwrap_or(f64::NAN),
                100.0 * p["front"]["success_2d"].as_f64().unwrap_or(f64::NAN),
                100.0 * p["edge"]["success_3d"].as_f64().unwrap_or(f64::NAN),
                100.0 * p["edge"]["success_2d"].as_f64().unwrap_or(f64::NAN),
            ),
            stem: "fig3d_4".into(),
            csv: vec!["window3d_map.csv".into()],
        },
        FigureEntry {
            id: "3D.5".into(),
            title: "Window success map in the yaw plane, same cells".into(),
            caption: "The yaw plane's Monte Carlo (Figure 4.5's model) on the cells and seed of Figure 3D.4, for the side-by-side comparison (column probability_2d of window3d_map.csv).".into(),
            stem: "fig3d_5".into(),
            csv: vec!["window3d_map.csv".into()],
        },
        FigureEntry {
            id: "3D.6".into(),
            title: "Window success against launch height".into(),
            caption: format!(
                "Monte Carlo success against launch distance and launch height on the camera's axis (x = {:.2} m), {REPRODUCE_TRIALS} trials per cell: launches too low or too high pass below or above the 0.94 m opening (or hit the floor) even with the altitude loop; {:.1} % overall.",
                sim.params.height_map_x_m,
                100.0 * total3(&rh)
            ),
            stem: "fig3d_6".into(),
            csv: vec!["window3d_height.csv".into()],
        },
    ];
    Ok((figs, summary))
}
