//! The batch engine against the single-vehicle simulator: agreement after 15 s at duties
//! 70 to 100 %, bit-for-bit on the exact path, independence of threads and chunk size,
//! per-vehicle parameters, and freezing of vehicles that diverge or leave the grid.

use std::path::Path;

use ornithopter::control::ConstantDuty;
use ornithopter::models::aero::{AeroModel, OutOfGrid};
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::batch::{
    avx2_fma_available, avx512_available, fly_sagittal_batch, BatchConfig, BatchError, BatchMath,
    BatchVehicle, Divergence, GridAxis, SagittalBatch, VehicleParams, VehicleStatus,
};
use ornithopter::sim::{simulate, SimConfig};

fn model() -> Vehicle {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).expect("bundled model");
    Vehicle {
        body: m.body,
        aero: m.aero,
    }
}

fn single(v: &Vehicle, duty: f64, init: SagittalState, duration_s: f64) -> SagittalState {
    let cfg = SimConfig {
        duration_s,
        record_every_s: duration_s,
        ..SimConfig::default()
    };
    let out = simulate(v, &mut ConstantDuty { duty_pct: duty }, init, &cfg).expect("flight");
    out.samples.last().expect("final sample").state
}

fn rel_close(a: &SagittalState, b: &SagittalState, tol: f64) -> Result<(), String> {
    let (x, y) = (a.to_array(), b.to_array());
    for k in 0..6 {
        let scale = x[k].abs().max(y[k].abs()).max(1.0);
        if (x[k] - y[k]).abs() > tol * scale {
            return Err(format!("component {k}: {} against {}", x[k], y[k]));
        }
    }
    Ok(())
}

fn maths() -> Vec<BatchMath> {
    let mut m = vec![BatchMath::Baseline, BatchMath::Exact];
    if avx2_fma_available() {
        m.push(BatchMath::Avx2Fma);
    }
    if avx512_available() {
        m.push(BatchMath::Avx512);
    }
    m
}

const DUTIES: [f64; 7] = [70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0];

#[test]
fn val_batch_ends_within_1e9_of_the_single_vehicle_after_15_s() {
    let v = model();
    let init = SagittalState::report_initial();
    let want: Vec<SagittalState> = DUTIES.iter().map(|&d| single(&v, d, init, 15.0)).collect();
    let vehicles: Vec<BatchVehicle> = DUTIES
        .iter()
        .map(|&d| BatchVehicle::new(0, d, init))
        .collect();
    for math in maths() {
        let cfg = BatchConfig {
            math,
            ..BatchConfig::default()
        };
        let run = fly_sagittal_batch(std::slice::from_ref(&v), &vehicles, &cfg).unwrap();
        assert_eq!(run.steps, 15_000);
        // The largest difference, relative to max(|value|, 1), for the record.
        let worst = (0..DUTIES.len())
            .flat_map(|i| {
                let (a, b) = (run.final_states[i].to_array(), want[i].to_array());
                (0..6).map(move |k| (a[k] - b[k]).abs() / a[k].abs().max(b[k].abs()).max(1.0))
            })
            .fold(0.0f64, f64::max);
        eprintln!("{math:?}: largest relative difference after 15 s {worst:e}");
        for (i, d) in DUTIES.iter().enumerate() {
            assert_eq!(run.status[i], VehicleStatus::Ok);
            if math == BatchMath::Exact {
                assert_eq!(
                    run.final_states[i], want[i],
                    "exact path at {d} % is not bit for bit the single-vehicle simulator"
                );
            } else {
                rel_close(&run.final_states[i], &want[i], 1e-9)
                    .unwrap_or_else(|e| panic!("{math:?} at {d} %: {e}"));
            }
        }
    }
}

/// The fast single vehicle: a batch of one (the one-lane kernel, each stage's sine and
/// cosine a stage ahead) at every duty against `simulate`.
#[test]
fn val_a_single_vehicle_batch_ends_within_1e9_of_the_single_vehicle_after_15_s() {
    let v = model();
    let init = SagittalState::report_initial();
    for &d in &DUTIES {
        let want = single(&v, d, init, 15.0);
        for math in maths() {
            let cfg = BatchConfig {
                math,
                ..BatchConfig::default()
            };
            let one = [BatchVehicle::new(0, d, init)];
            let run = fly_sagittal_batch(std::slice::from_ref(&v), &one, &cfg).unwrap();
            assert_eq!(run.status[0], VehicleStatus::Ok);
            if math == BatchMath::Exact {
                assert_eq!(run.final_states[0], want, "exact path alone at {d} %");
            } else {
                rel_close(&run.final_states[0], &want, 1e-9)
                    .unwrap_or_else(|e| panic!("{math:?} alone at {d} %: {e}"));
            }
        }
    }
}

/// Vehicles of varied duty and start, so that lanes differ.
fn varied(n: usize) -> Vec<BatchVehicle> {
    (0..n)
        .map(|i| {
            let f = i as f64 / n as f64;
            let init = SagittalState::from_world_velocity(
                0.1 * f,
                -0.2 * f,
                0.5 + f,
                0.3 * f - 0.1,
                (20.0 + 40.0 * f).to_radians(),
                0.5 - f,
            );
            BatchVehicle::new(0, 70.0 + 30.0 * ((i * 7919) % n) as f64 / n as f64, init)
        })
        .collect()
}

fn run_counts(r: &ornithopter::sim::batch::BatchRun) -> Vec<u64> {
    r.out_of_grid_lookups.clone()
}

#[test]
fn val_results_are_identical_for_any_thread_count_and_chunk_size() {
    let v = [model()];
    let vehicles = varied(203);
    for math in maths() {
        let base = BatchConfig {
            duration_s: 1.0,
            math,
            ..BatchConfig::default()
        };
        let reference = fly_sagittal_batch(&v, &vehicles, &base).unwrap();
        // Chunks of 20 and 40 run 16-lane blocks with 4-lane and single tails.
        for (threads, chunk) in [
            (1, 1),
            (1, 5),
            (2, 3),
            (1, 20),
            (2, 40),
            (2, 64),
            (2, 67),
            (3, 1000),
        ] {
            let cfg = BatchConfig {
                threads,
                chunk_size: chunk,
                ..base.clone()
            };
            let run = fly_sagittal_batch(&v, &vehicles, &cfg).unwrap();
            assert_eq!(
                run.final_states, reference.final_states,
                "{math:?} threads {threads} chunk {chunk}"
            );
            assert_eq!(run.status, reference.status);
        }
        // A vehicle flown alone (narrow block, padding lanes) lands on the same bits.
        let alone = fly_sagittal_batch(&v, &vehicles[100..101], &base).unwrap();
        assert_eq!(alone.final_states[0], reference.final_states[100]);
        assert_eq!(
            alone.out_of_grid_lookups[0],
            reference.out_of_grid_lookups[100]
        );
        assert_eq!(
            run_counts(&reference),
            run_counts(
                &fly_sagittal_batch(
                    &v,
                    &vehicles,
                    &BatchConfig {
                        chunk_size: 1,
                        ..base.clone()
                    }
                )
                .unwrap()
            )
        );
    }
}

#[test]
fn val_avx2_and_avx512_give_the_same_bits() {
    if !avx512_available() {
        return;
    }
    let v = [model()];
    let vehicles = varied(77);
    let run = |math| {
        let cfg = BatchConfig {
            duration_s: 1.0,
            math,
            ..BatchConfig::default()
        };
        fly_sagittal_batch(&v, &vehicles, &cfg)
            .unwrap()
            .final_states
    };
    assert_eq!(run(BatchMath::Avx2Fma), run(BatchMath::Avx512));
}

#[test]
fn val_stepping_in_pieces_equals_one_flight() {
    let v = [model()];
    let vehicles = varied(70);
    let cfg = BatchConfig {
        duration_s: 0.5,
        ..BatchConfig::default()
    };
    let whole = fly_sagittal_batch(&v, &vehicles, &cfg).unwrap();
    let mut b = SagittalBatch::new(&v, &vehicles, &cfg).unwrap();
    for k in [1, 99, 250, 150] {
        b.step(k).unwrap();
    }
    assert_eq!(b.steps_done(), 500);
    for i in 0..vehicles.len() {
        assert_eq!(b.state(i), whole.final_states[i]);
    }
    // Recording does not change the flight either, and samples every 10 ms.
    let rec = fly_sagittal_batch(
        &v,
        &vehicles,
        &BatchConfig {
            record_every_s: Some(0.01),
            ..cfg
        },
    )
    .unwrap();
    assert_eq!(rec.final_states, whole.final_states);
    let t = rec.trajectories.unwrap();
    assert_eq!(t.t_s.len(), 51);
    assert_eq!(t.states[3].len(), 51);
    assert_eq!(t.states[3][0], vehicles[3].initial);
    assert_eq!(*t.states[3].last().unwrap(), whole.final_states[3]);
}

#[test]
fn val_per_vehicle_parameters_match_a_model_with_those_parameters() {
    let v = model();
    let init = SagittalState::report_initial();
    // Mass, inertia, damping: the exact path equals simulate with the changed body.
    let mut heavy = v.clone();
    heavy.body.mass_kg *= 1.1;
    heavy.body.iyy_kgm2 *= 0.8;
    heavy.body.pitch_damping_per_s = 25.0;
    let mut bv = BatchVehicle::new(0, 85.0, init);
    bv.params = VehicleParams {
        mass_kg: Some(heavy.body.mass_kg),
        iyy_kgm2: Some(heavy.body.iyy_kgm2),
        pitch_damping_per_s: Some(25.0),
        ..VehicleParams::default()
    };
    let want = single(&heavy, 85.0, init, 5.0);
    for math in maths() {
        let cfg = BatchConfig {
            duration_s: 5.0,
            math,
            ..BatchConfig::default()
        };
        let run = fly_sagittal_batch(std::slice::from_ref(&v), &[bv], &cfg).unwrap();
        if math == BatchMath::Exact {
            assert_eq!(run.final_states[0], want);
        } else {
            rel_close(&run.final_states[0], &want, 1e-9).unwrap();
        }
        // And it differs from the nominal vehicle.
        assert!(rel_close(&run.final_states[0], &single(&v, 85.0, init, 5.0), 1e-3).is_err());
    }
    // Channel scale factors: the same as a model whose table is scaled node by node.
    let (st, sl, sm) = (1.05, 0.97, 1.2);
    let mut table = v.aero.table().clone();
    for n in table.values_mut() {
        n[0] *= st;
        n[1] *= sl;
        n[2] *= sm;
    }
    let scaled = Vehicle {
        body: v.body,
        aero: AeroModel::from_effective(table),
    };
    let want = single(&scaled, 90.0, init, 5.0);
    let mut bv = BatchVehicle::new(0, 90.0, init);
    bv.params.thrust_scale = Some(st);
    bv.params.lift_scale = Some(sl);
    bv.params.moment_scale = Some(sm);
    let cfg = BatchConfig {
        duration_s: 5.0,
        ..BatchConfig::default()
    };
    let run = fly_sagittal_batch(std::slice::from_ref(&v), &[bv], &cfg).unwrap();
    rel_close(&run.final_states[0], &want, 1e-9).unwrap();
}

#[test]
fn val_steady_wind_is_a_galilean_shift() {
    // A vehicle moving with the air (initial ground velocity = air velocity + wind)
    // flies the windless vehicle's flight, displaced by the wind times the time.
    let v = [model()];
    let (wx, wz) = (0.4, -0.15);
    let (vx, vz, th) = (0.85, 0.0, 40f64.to_radians());
    let calm = BatchVehicle::new(
        0,
        80.0,
        SagittalState::from_world_velocity(0.0, 0.0, vx, vz, th, 0.0),
    );
    let mut windy = BatchVehicle::new(
        0,
        80.0,
        SagittalState::from_world_velocity(0.0, 0.0, vx + wx, vz + wz, th, 0.0),
    );
    windy.params.wind_x_mps = Some(wx);
    windy.params.wind_z_mps = Some(wz);
    let cfg = BatchConfig {
        duration_s: 3.0,
        ..BatchConfig::default()
    };
    let run = fly_sagittal_batch(&v, &[calm, windy], &cfg).unwrap();
    let (a, b) = (run.final_states[0], run.final_states[1]);
    assert!(
        (b.x_m - a.x_m - wx * 3.0).abs() < 1e-9,
        "{} {}",
        a.x_m,
        b.x_m
    );
    assert!((b.z_m - a.z_m - wz * 3.0).abs() < 1e-9);
    assert!((b.theta_rad - a.theta_rad).abs() < 1e-9);
    assert!((b.q_radps - a.q_radps).abs() < 1e-9);
    let (ax, az) = a.world_velocity_mps();
    let (bx, bz) = b.world_velocity_mps();
    assert!((bx - ax - wx).abs() < 1e-9 && (bz - az - wz).abs() < 1e-9);
}

#[test]
fn val_diverging_or_out_of_grid_vehicles_are_frozen_and_do_not_touch_the_others() {
    let v = model();
    let others = varied(9);
    let cfg = BatchConfig {
        duration_s: 2.0,
        ..BatchConfig::default()
    };
    let clean = fly_sagittal_batch(std::slice::from_ref(&v), &others, &cfg).unwrap();
    // Vehicle 4 spins up: a pitch rate just under the bound and a feather-light inertia.
    let mut with_bad = others.clone();
    let mut bad = BatchVehicle::new(0, 90.0, SagittalState::report_initial());
    bad.initial.q_radps = 199.0;
    bad.params.iyy_kgm2 = Some(1e-9);
    with_bad.insert(4, bad);
    for math in maths() {
        let cfg = BatchConfig {
            math,
            ..cfg.clone()
        };
        let clean = if math == BatchMath::Exact || math == BatchMath::Baseline {
            fly_sagittal_batch(std::slice::from_ref(&v), &others, &cfg).unwrap()
        } else {
            clean.clone()
        };
        let run = fly_sagittal_batch(std::slice::from_ref(&v), &with_bad, &cfg).unwrap();
        let VehicleStatus::Diverged { t_s, reason } = run.status[4] else {
            panic!(
                "{math:?}: vehicle 4 should diverge, got {:?}",
                run.status[4]
            );
        };
        assert!(t_s > 0.0 && t_s < 2.0, "{t_s}");
        assert!(matches!(
            reason,
            Divergence::PitchRate | Divergence::NonFinite
        ));
        assert!(run.final_states[4].to_array().iter().all(|x| x.is_finite()));
        let alone = fly_sagittal_batch(std::slice::from_ref(&v), &with_bad[4..5], &cfg).unwrap();
        assert_eq!(alone.status[0], run.status[4], "{math:?}");
        assert_eq!(alone.final_states[0], run.final_states[4], "{math:?}");
        let kept: Vec<_> = (0..with_bad.len()).filter(|&i| i != 4).collect();
        for (j, &i) in kept.iter().enumerate() {
            assert_eq!(run.status[i], VehicleStatus::Ok);
            assert_eq!(
                run.final_states[i], clean.final_states[j],
                "{math:?} vehicle {i}"
            );
        }
    }
    // Out of the grid on an axis whose policy is `error`: flagged with the axis.
    let mut strict = v.clone();
    let mut table = strict.aero.table().clone();
    table.axes_mut()[2].set_policy(OutOfGrid::Error);
    strict.aero = AeroModel::from_effective(table);
    let vmax = strict.aero.table().axes()[2].max();
    let fast = BatchVehicle::new(
        0,
        85.0,
        SagittalState::from_world_velocity(0.0, 0.0, vmax + 0.5, 0.0, 0.2, 0.0),
    );
    let fine = BatchVehicle::new(0, 85.0, SagittalState::report_initial());
    for math in maths() {
        let cfg = BatchConfig {
            duration_s: 0.5,
            math,
            ..BatchConfig::default()
        };
        let run = fly_sagittal_batch(std::slice::from_ref(&strict), &[fine, fast], &cfg).unwrap();
        assert_eq!(
            run.status[1],
            VehicleStatus::OutOfGrid {
                t_s: 0.0,
                axis: GridAxis::Airspeed
            },
            "{math:?}"
        );
        assert_eq!(run.final_states[1], fast.initial);
        assert_eq!(run.status[0], VehicleStatus::Ok);
        assert_eq!(run.status[1].as_str(), "out_of_grid_airspeed");
    }
}

#[test]
fn val_vehicles_may_each_fly_their_own_model() {
    let v = model();
    let mut other = v.clone();
    let mut table = other.aero.table().clone();
    for n in table.values_mut() {
        n[0] *= 1.03;
    }
    other.aero = AeroModel::from_effective(table);
    let init = SagittalState::report_initial();
    let models = [v.clone(), other.clone()];
    let vehicles = [
        BatchVehicle::new(1, 80.0, init),
        BatchVehicle::new(0, 80.0, init),
    ];
    let run = fly_sagittal_batch(
        &models,
        &vehicles,
        &BatchConfig {
            duration_s: 3.0,
            ..BatchConfig::default()
        },
    )
    .unwrap();
    rel_close(&run.final_states[0], &single(&other, 80.0, init, 3.0), 1e-9).unwrap();
    rel_close(&run.final_states[1], &single(&v, 80.0, init, 3.0), 1e-9).unwrap();
}

#[test]
fn regress_bad_inputs_are_refused_before_any_step() {
    let v = [model()];
    let ok = BatchVehicle::new(0, 80.0, SagittalState::report_initial());
    let cfg = BatchConfig::default();
    let err = |vs: &[BatchVehicle], c: &BatchConfig| fly_sagittal_batch(&v, vs, c).unwrap_err();
    let mut b = ok;
    b.duty_pct = f64::NAN;
    assert!(matches!(
        err(&[ok, b], &cfg),
        BatchError::Vehicle { index: 1, .. }
    ));
    let mut b = ok;
    b.model = 3;
    assert!(matches!(
        err(&[b], &cfg),
        BatchError::Vehicle { index: 0, .. }
    ));
    let mut b = ok;
    b.params.mass_kg = Some(0.0);
    assert!(err(&[b], &cfg).to_string().contains("mass_kg"));
    let mut b = ok;
    b.params.lift_scale = Some(-1.0);
    assert!(err(&[b], &cfg).to_string().contains("lift_scale"));
    let mut b = ok;
    b.initial.u_mps = f64::INFINITY;
    assert!(err(&[b], &cfg).to_string().contains("u_mps"));
    assert!(err(&[], &cfg).to_string().contains("no vehicles"));
    for bad in [
        BatchConfig {
            threads: 0,
            ..cfg.clone()
        },
        BatchConfig {
            chunk_size: 0,
            ..cfg.clone()
        },
        BatchConfig {
            step_s: -1e-3,
            ..cfg.clone()
        },
        BatchConfig {
            duration_s: 1e12,
            ..cfg.clone()
        },
        BatchConfig {
            record_every_s: Some(1e-6),
            ..cfg.clone()
        },
    ] {
        assert!(
            matches!(err(&[ok], &bad), BatchError::InvalidSetting(_)),
            "{bad:?}"
        );
    }
    // Too many samples to record.
    let many = vec![ok; 10_000];
    let e = err(
        &many,
        &BatchConfig {
            record_every_s: Some(0.001),
            ..cfg.clone()
        },
    );
    assert!(e.to_string().contains("MAX_BATCH_RECORDED_SAMPLES"), "{e}");
    // Cubic tables only on the exact path.
    let mut cubic = v[0].clone();
    let mut t = cubic.aero.table().clone();
    t.set_interpolation(ornithopter::models::aero::Interpolation::Cubic);
    cubic.aero = AeroModel::from_effective(t);
    let e = fly_sagittal_batch(std::slice::from_ref(&cubic), &[ok], &cfg).unwrap_err();
    assert!(e.to_string().contains("exact"), "{e}");
    let exact = BatchConfig {
        duration_s: 0.1,
        math: BatchMath::Exact,
        ..cfg.clone()
    };
    assert!(fly_sagittal_batch(std::slice::from_ref(&cubic), &[ok], &exact).is_ok());
    // The stepping object checks its inputs too.
    let mut s = SagittalBatch::new(&v, &[ok, ok], &cfg).unwrap();
    assert!(s.set_duty(&[80.0]).is_err());
    assert!(s.set_duty(&[80.0, 101.0]).is_err());
    assert!(s.step(u64::MAX).is_err());
    assert!(s.reset_vehicle(2, SagittalState::report_initial()).is_err());
}

/// Vehicles that exercise the fast look-up's slow way: wind, scaled channels, duties off
/// the grid's nodes, fast pitching and a climb through many cells.
fn mixed(n: usize) -> Vec<BatchVehicle> {
    let mut v = varied(n);
    for (i, b) in v.iter_mut().enumerate() {
        if i % 3 == 1 {
            b.params.wind_x_mps = Some(0.3 - 0.01 * i as f64);
            b.params.wind_z_mps = Some(-0.1);
        }
        if i % 4 == 2 {
            b.params.thrust_scale = Some(1.1);
            b.params.moment_scale = Some(0.9);
        }
        if i % 5 == 3 {
            b.initial.q_radps = 4.0;
        }
    }
    v
}

#[test]
fn val_any_call_lengths_give_the_same_bits_on_every_path() {
    // The fast paths carry each vehicle's last stage-1 air velocity and angle from call to
    // call (the next step turns from them) and refill their look-up caches at each call:
    // neither may show in the results, whatever the calls' lengths.
    let v = [model()];
    let vehicles = mixed(37);
    for math in maths() {
        let cfg = BatchConfig {
            duration_s: 2.0,
            math,
            ..BatchConfig::default()
        };
        let whole = fly_sagittal_batch(&v, &vehicles, &cfg).unwrap();
        let mut b = SagittalBatch::new(&v, &vehicles, &cfg).unwrap();
        let mut k = 0u64;
        let mut calls = 0;
        while b.steps_done() < 2000 {
            // 1, 2, 3, 5, 8, 13, 21, 34 steps a call, over and over.
            let n = [1, 2, 3, 5, 8, 13, 21, 34][calls % 8].min(2000 - b.steps_done());
            b.step(n).unwrap();
            k += n;
            calls += 1;
        }
        assert_eq!(k, 2000);
        for i in 0..vehicles.len() {
            assert_eq!(b.state(i), whole.final_states[i], "{math:?} vehicle {i}");
        }
        assert_eq!(b.statuses(), whole.status, "{math:?}");
    }
}

#[test]
fn val_a_reset_vehicle_flies_as_a_fresh_one() {
    // A reset vehicle starts over: its next steps are a fresh batch's first steps, bit for
    // bit, on every path (the fast paths forget the turn they carried).
    let v = [model()];
    let vehicles = mixed(9);
    for math in maths() {
        let cfg = BatchConfig {
            math,
            ..BatchConfig::default()
        };
        let mut b = SagittalBatch::new(&v, &vehicles, &cfg).unwrap();
        b.step(333).unwrap();
        for (i, veh) in vehicles.iter().enumerate() {
            b.reset_vehicle(i, veh.initial).unwrap();
        }
        b.step(517).unwrap();
        let mut fresh = SagittalBatch::new(&v, &vehicles, &cfg).unwrap();
        fresh.step(517).unwrap();
        for i in 0..vehicles.len() {
            assert_eq!(b.state(i), fresh.state(i), "{math:?} vehicle {i}");
        }
        // Reset where it is (a turn the fast paths could take from what they carried):
        // a fresh vehicle started there all the same.
        let here: Vec<BatchVehicle> = vehicles
            .iter()
            .enumerate()
            .map(|(i, veh)| BatchVehicle {
                initial: b.state(i),
                ..*veh
            })
            .collect();
        for (i, veh) in here.iter().enumerate() {
            b.reset_vehicle(i, veh.initial).unwrap();
        }
        b.step(211).unwrap();
        let mut fresh = SagittalBatch::new(&v, &here, &cfg).unwrap();
        fresh.step(211).unwrap();
        for i in 0..vehicles.len() {
            assert_eq!(
                b.state(i),
                fresh.state(i),
                "{math:?} vehicle {i} reset in place"
            );
        }
    }
}
