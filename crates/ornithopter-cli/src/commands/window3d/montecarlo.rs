//! `window3d montecarlo`: the success map of the camera loop in 3-D, sharded or not,
//! beside the 2-D study's.

use super::*;

/// The study name of `window3d montecarlo` in shard sidecars.
pub const MONTECARLO_STUDY: &str = "window3d montecarlo";

/// Heat map of `(a, b, value)` cells on grids of spacing `da`, `db`.
#[allow(clippy::too_many_arguments)]
pub(super) fn heatmap(
    cells: &[(f64, f64, f64)],
    da: f64,
    db: f64,
    title: String,
    x_label: &str,
    y_label: &str,
    overlay: Vec<Series>,
    stem: &Path,
) -> Result<Vec<PathBuf>> {
    let ia = |v: f64| (v / da).round() as i64;
    let ib = |v: f64| (v / db).round() as i64;
    let (a0, a1) = cells.iter().fold((i64::MAX, i64::MIN), |(lo, hi), c| {
        (lo.min(ia(c.0)), hi.max(ia(c.0)))
    });
    let (b0, b1) = cells.iter().fold((i64::MAX, i64::MIN), |(lo, hi), c| {
        (lo.min(ib(c.1)), hi.max(ib(c.1)))
    });
    let xs: Vec<f64> = (a0..=a1).map(|i| i as f64 * da).collect();
    let ys: Vec<f64> = (b0..=b1).map(|j| j as f64 * db).collect();
    let mut values = vec![vec![f64::NAN; xs.len()]; ys.len()];
    for c in cells {
        values[(ib(c.1) - b0) as usize][(ia(c.0) - a0) as usize] = c.2;
    }
    Ok(plot::write_heatmap(
        &HeatmapPlot {
            title,
            x_label: x_label.into(),
            y_label: y_label.into(),
            colorbar_label: "P(success)".into(),
            xs,
            ys,
            values,
            value_range: Some((0.0, 1.0)),
            overlay,
            note: None,
        },
        stem,
    )?)
}

/// The request of `window3d montecarlo`'s flags.
fn request(a: &MontecarloArgs, shard: Option<Shard>) -> Window3dMonteCarloRequest {
    Window3dMonteCarloRequest {
        map: a.map.into(),
        grid_m: a.grid_m,
        trials: a.trials,
        seed: a.seed,
        source: source(&a.scenario, &a.model),
        math: a.math.batch_math(),
        shard,
    }
}

pub(super) fn montecarlo(a: MontecarloArgs) -> Result<()> {
    let shard = a.shard.get()?;
    let req = request(&a, shard);
    let math = a.math.flag_value();
    req.check_values().map_err(|e| refusal(e, &math))?;
    let threads = crate::checks::thread_count(a.threads)?;
    let study = req.check().map_err(|e| refusal(e, &math))?;
    let name = file_name(&a.out)?;
    let pb = ProgressBar::new(study.flights());
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed_precise}")
            .expect("static template"),
    );
    pb.set_prefix("window3d monte carlo");
    let t0 = std::time::Instant::now();
    let map = crate::checks::on_threads(threads, || study.run(&|d| pb.set_position(d)))?;
    pb.finish_and_clear();
    let elapsed = t0.elapsed();
    if let Some(sh) = shard {
        let units = study.cells.len() as u64;
        let files = crate::shard::write(
            &a.out,
            &ShardFile {
                study: MONTECARLO_STUDY,
                settings: study.settings()?,
                shard: sh,
                units,
                unit: "cell",
                header: &study.shard_header(),
                rows: study.shard_rows(&map),
            },
        )?;
        println!(
            "shard {sh}: {} of {units} cells x {} trials in {:.2} s",
            map.cells.len(),
            study.trials,
            elapsed.as_secs_f64()
        );
        crate::output::commit()?;
        println!("wrote {}", join_paths(&files));
        return Ok(());
    }
    let p2 = study.probabilities_2d(&map);
    let r3: Vec<Cell3dResult> = map.cells.into_iter().map(|(_, c)| c).collect();
    write_montecarlo(&study, &a.out, &r3, p2, Some(elapsed), &name)
}

/// The map's figures: the 3-D map (Figure 3D.4 or 3D.6) at `stem` and, for the position
/// map with the 2-D comparison `p2`, the yaw plane's on the same cells (3D.5) at `stem2`;
/// `(grid, trials)` as flown, `note` ends the 3-D titles.
#[allow(clippy::too_many_arguments)]
pub(super) fn map_figures(
    sim: &Window3dSim,
    map: MapKind,
    r3: &[Cell3dResult],
    p2: Option<&[f64]>,
    (grid, trials): (f64, u64),
    note: &str,
    stem: &Path,
    stem2: &Path,
) -> Result<Vec<PathBuf>> {
    let w = &sim.plane.scenario.window;
    let (hw, hh) = (0.5 * w.width_m, 0.5 * w.height_m);
    let zc = sim.params.window_center_height_m;
    let mut files = Vec::new();
    if map == MapKind::Height {
        return heatmap(
            &r3.iter().map(|c| (c.y_m, c.z_m, c.probability)).collect::<Vec<_>>(),
            grid,
            sim.params.height_grid_m,
            format!(
                "Figure 3D.6: P(success) against launch distance and height at x = {:.2} m, {trials} trials per cell{note}",
                sim.params.height_map_x_m
            ),
            "y [m] (camera at origin)",
            "Launch height z [m]",
            vec![Series::with_look(
                "Window opening",
                vec![(w.plane_y_m, zc - hh), (w.plane_y_m, zc + hh)],
                looks::WINDOW,
            )],
            stem,
        );
    }
    let window = Series::with_look(
        "Window",
        vec![
            (w.center_x_m - hw, w.plane_y_m),
            (w.center_x_m + hw, w.plane_y_m),
        ],
        looks::WINDOW,
    );
    files.extend(heatmap(
        &r3.iter()
            .map(|c| (c.x_m, c.y_m, c.probability))
            .collect::<Vec<_>>(),
        grid,
        grid,
        format!(
            "Figure 3D.4: P(success) in 3-D, launch height {:.2} m, {trials} trials per cell{note}",
            sim.params.launch_height_m
        ),
        "x [m]",
        "y [m] (camera at origin)",
        vec![window.clone()],
        stem,
    )?);
    if let Some(p2) = p2 {
        files.extend(heatmap(
            &r3.iter()
                .zip(p2)
                .map(|(c, &p)| (c.x_m, c.y_m, p))
                .collect::<Vec<_>>(),
            grid,
            grid,
            format!(
                "Figure 3D.5: P(success) in the yaw plane (2-D), same cells, {trials} trials per cell"
            ),
            "x [m]",
            "y [m] (camera at origin)",
            vec![window],
            stem2,
        )?);
    }
    Ok(files)
}

/// Writes `window3d montecarlo`'s CSV, figures and sidecar and commits (the unsharded
/// command, and the merge of its shards with `elapsed` None).
pub(super) fn write_montecarlo(
    study: &Window3dMonteCarlo,
    out: &Path,
    r3: &[Cell3dResult],
    p2: Option<Vec<f64>>,
    elapsed: Option<std::time::Duration>,
    name: &str,
) -> Result<()> {
    let (sim, a) = (&study.sim, &study.request);
    let st = &sim.plane.scenario.study;
    let (grid, trials, seed) = (study.grid_m, study.trials, study.seed);
    let stage = Staging::new(out)?;
    let csv = stage.path(name);
    write_text(&csv, &map_csv(r3, p2.as_deref()))?;
    let stem = csv.with_extension("");
    let mut files = vec![csv.clone()];
    let heading = format!(
        ", heading U({:.0}, {:.0}) deg",
        st.heading_min_deg, st.heading_max_deg
    );
    let stem2 = stem.with_file_name(format!(
        "{}_2d",
        stem.file_name().unwrap_or_default().to_string_lossy()
    ));
    let flown = (grid, trials);
    files.extend(map_figures(
        sim,
        a.map,
        r3,
        p2.as_deref(),
        flown,
        &heading,
        &stem,
        &stem2,
    )?);
    let total: u64 = r3.iter().map(|c| c.trials).sum();
    let succ: u64 = r3.iter().map(|c| c.successes).sum();
    let sidecar = stem.with_extension("json");
    let provenance = serde_json::json!({
        "command": "ornithopter window3d montecarlo",
        "version": env!("CARGO_PKG_VERSION"),
        "map": format!("{:?}", a.map).to_lowercase(),
        "grid_m": grid,
        "height_grid_m": sim.params.height_grid_m,
        "trials": trials,
        "seed": seed,
        "cells": r3.len(),
        "flights": total,
        "successes": succ,
        "scenario_file": a.source.scenario_file.as_ref().map(|p| p.display().to_string()),
        "overrides": a.source.overrides,
        "model": a.source.model_path().display().to_string(),
        "scenario": sim.plane.scenario,
        "window3d": sim.params,
        "outcomes": OUTCOME3D_REASONS,
    });
    write_text(&sidecar, &serde_json::to_string_pretty(&provenance)?)?;
    files.push(sidecar);
    let written = stage.commit(&files)?;
    let took = elapsed.map_or(String::new(), |e| format!(" in {:.2} s", e.as_secs_f64()));
    println!(
        "{} cells x {} trials = {} flights{took}: overall success {:.1} %",
        r3.len(),
        trials,
        total,
        100.0 * succ as f64 / total.max(1) as f64
    );
    if let Some(p2) = &p2 {
        let mean2 = p2.iter().sum::<f64>() / p2.len().max(1) as f64;
        println!("same cells in the yaw plane (2-D): {:.1} %", 100.0 * mean2);
    }
    if a.map == MapKind::Height {
        for (z, s, n, cells) in success_by_height(r3, sim.params.height_grid_m) {
            let pct = 100.0 * s as f64 / n.max(1) as f64;
            println!("launch height {z:.2} m: {pct:.1} % over {cells} cells");
        }
    }
    println!("wrote {}", join_paths(&written));
    Ok(())
}
