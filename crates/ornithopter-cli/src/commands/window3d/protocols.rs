//! `window3d protocols`: the report's front and edge protocols, flown in 3-D and 2-D.

use super::*;
use ornithopter::studies::window::with_altitude_protocols::ProtocolTally;
use ornithopter::studies::window::with_altitude_protocols::Window3dProtocolsRequest;
use ornithopter::studies::window::with_altitude_protocols::PROTOCOLS_HEADER;
use ornithopter::studies::window::with_altitude_protocols::PROTOCOL_NAMES;

/// The report's flight-experiment success, front and edge protocols, percent.
pub(super) const REPORT_PCT: [f64; 2] = [80.0, 50.0];

/// The study name of `window3d protocols` in shard sidecars.
pub const PROTOCOLS_STUDY: &str = "window3d protocols";

pub(super) fn protocols(a: ProtocolsArgs) -> Result<()> {
    let shard = a.shard.get()?;
    anyhow::ensure!(
        shard.is_some() || a.out.is_none(),
        "--out does nothing without --shard (the command prints its summary); remove it"
    );
    if shard.is_some() {
        anyhow::ensure!(a.out.is_some(), "--shard needs --out, the shard's CSV");
        let out = a.out.as_deref().unwrap_or(Path::new(""));
        crate::output::require_ext(out, "csv", "--out")?;
    }
    let study = Window3dProtocolsRequest {
        front_launches: a.front_launches as u64,
        repeats: a.repeats,
        seed: a.seed,
        source: source(&a.scenario, &a.model),
        edge_launches: None,
        math: a.math.batch_math(),
        shard,
    }
    .check()
    .map_err(|e| refusal(e, &a.math.flag_value()))?;
    let run = study.run();
    let (Some(sh), Some(out)) = (shard, a.out.as_deref()) else {
        return print_protocols(a.format, &run.tally);
    };
    let mut settings = study.settings()?;
    settings["format"] = format!("{:?}", a.format).to_lowercase().into();
    let units = study.units();
    let files = crate::shard::write(
        out,
        &ShardFile {
            study: PROTOCOLS_STUDY,
            settings,
            shard: sh,
            units,
            unit: "launch",
            header: PROTOCOLS_HEADER,
            rows: run.rows,
        },
    )?;
    println!(
        "shard {sh}: {} of {units} launches",
        run.tally.n[0] + run.tally.n[1]
    );
    crate::output::commit()?;
    println!("wrote {}", join_paths(&files));
    Ok(())
}

pub(super) fn print_protocols(format: crate::args::Format, tally: &ProtocolTally) -> Result<()> {
    let ProtocolTally { counts, succ2, n } = tally;
    let names = PROTOCOL_NAMES;
    let pct = |x: u64, n: u64| 100.0 * x as f64 / n.max(1) as f64;
    match format {
        crate::args::Format::Json => {
            let mut j = serde_json::Map::new();
            for p in 0..2 {
                let outcomes: serde_json::Map<String, serde_json::Value> = OUTCOME3D_REASONS
                    .iter()
                    .zip(counts[p])
                    .map(|(r, c)| (r.to_string(), c.into()))
                    .collect();
                j.insert(
                    names[p].into(),
                    serde_json::json!({
                        "launches": n[p],
                        "success_3d_pct": pct(counts[p][0], n[p]),
                        "success_2d_pct": pct(succ2[p], n[p]),
                        "report_pct": REPORT_PCT[p],
                        "outcomes_3d": outcomes,
                    }),
                );
            }
            println!("{}", serde_json::to_string_pretty(&j)?);
        }
        crate::args::Format::Text => {
            for p in 0..2 {
                let outcomes: Vec<String> = OUTCOME3D_REASONS
                    .iter()
                    .zip(counts[p])
                    .filter(|(_, c)| *c > 0)
                    .map(|(r, c)| format!("{r} {c}"))
                    .collect();
                println!(
                    "{} protocol, {} launches: 3-D {:.1} %, 2-D {:.1} %, report {:.0} % (3-D outcomes: {})",
                    names[p],
                    n[p],
                    pct(counts[p][0], n[p]),
                    pct(succ2[p], n[p]),
                    REPORT_PCT[p],
                    outcomes.join(", ")
                );
            }
        }
    }
    Ok(())
}
