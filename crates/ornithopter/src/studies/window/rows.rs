//! The CSV rows of the yaw-plane studies: a flight's time history
//! ([`TrajectoryPoint`]), a reachable-set cell ([`ReachCell`]), a Monte Carlo cell
//! ([`CellResult`]) and a hand-launch protocol's launch and path ([`ProtocolRow`],
//! [`ProtocolPathRow`]), each a [`CsvRow`] that knows its column names and its values,
//! each value with the decimals its file writes, so the one writer and reader of
//! `formats::csv_rows` write them all and read a row back by its column names
//! (`ReachCell::read_row`, `CellResult::read_row`).

use crate::formats::csv_rows::read_named;
use crate::formats::csv_rows::texts;
use crate::formats::csv_rows::CsvRow;
use crate::formats::csv_rows::Value;

use crate::studies::reachability::ReachCell;
use crate::studies::window::yaw_plane::CellResult;
use crate::studies::window::yaw_plane::ProtocolTrial2d;
use crate::studies::window::yaw_plane::TrajectoryPoint;
use crate::studies::window::yaw_plane::OUTCOME_REASONS;

/// The columns of a reachable-set row read back (the position is the grid's).
#[derive(serde::Deserialize)]
struct ReachFields {
    geometric_feasible: String,
    closed_loop_success: String,
    outcome: String,
}

/// The columns of a Monte Carlo row read back (the position is the grid's, the
/// probability follows from the counts).
#[derive(serde::Deserialize)]
struct CellFields {
    trials: String,
    successes: String,
    left_view: String,
    missed: String,
    wall: String,
    timeout: String,
}

fn flag(v: &str, name: &str) -> Result<bool, String> {
    v.parse()
        .map_err(|_| format!("{name} `{v}` is not true or false"))
}

fn count(v: &str, name: &str) -> Result<u64, String> {
    v.parse()
        .map_err(|_| format!("{name} `{v}` is not a non-negative integer"))
}

impl ReachCell {
    /// The cell at `(x_m, y_m)` from a row of its CSV (a shard's), read by column name;
    /// the error names the column and its value.
    pub fn read_row(text: &str, (x_m, y_m): (f64, f64)) -> Result<ReachCell, String> {
        let f: ReachFields = read_named::<ReachCell, _>(text)?;
        let outcome = OUTCOME_REASONS
            .iter()
            .copied()
            .find(|r| *r == f.outcome)
            .ok_or_else(|| format!("unknown outcome `{}`", f.outcome))?;
        Ok(ReachCell {
            x_m,
            y_m,
            geometric_feasible: flag(&f.geometric_feasible, "geometric_feasible")?,
            closed_loop_success: flag(&f.closed_loop_success, "closed_loop_success")?,
            outcome,
        })
    }
}

impl CellResult {
    /// The cell at `(x_m, y_m)` from a row of its CSV (a shard's), read by column name,
    /// its probability recomputed from its counts; the error names the column and its
    /// value.
    pub fn read_row(text: &str, (x_m, y_m): (f64, f64)) -> Result<CellResult, String> {
        let f: CellFields = read_named::<CellResult, _>(text)?;
        let (trials, successes) = (
            count(&f.trials, "trials")?,
            count(&f.successes, "successes")?,
        );
        Ok(CellResult {
            x_m,
            y_m,
            trials,
            successes,
            probability: successes as f64 / trials.max(1) as f64,
            outcome_counts: [
                successes,
                count(&f.left_view, "left_view")?,
                count(&f.missed, "missed")?,
                count(&f.wall, "wall")?,
                count(&f.timeout, "timeout")?,
            ],
        })
    }
}

impl CsvRow for TrajectoryPoint {
    const COLUMNS: &'static [&'static str] =
        &["time_s", "x_m", "y_m", "heading_deg", "command_deg"];
    fn values(&self) -> Vec<String> {
        texts([
            Value::Real(self.time_s, 5),
            Value::Real(self.x_m, 6),
            Value::Real(self.y_m, 6),
            Value::Real(self.heading_rad.to_degrees(), 4),
            Value::Real(self.command_rad.to_degrees(), 4),
        ])
    }
}

impl CsvRow for ReachCell {
    const COLUMNS: &'static [&'static str] = &[
        "x_m",
        "y_m",
        "geometric_feasible",
        "closed_loop_success",
        "outcome",
    ];
    fn values(&self) -> Vec<String> {
        texts([
            Value::Real(self.x_m, 4),
            Value::Real(self.y_m, 4),
            Value::Flag(self.geometric_feasible),
            Value::Flag(self.closed_loop_success),
            Value::Word(self.outcome),
        ])
    }
}

impl CsvRow for CellResult {
    const COLUMNS: &'static [&'static str] = &[
        "x_m",
        "y_m",
        "trials",
        "successes",
        "probability",
        "left_view",
        "missed",
        "wall",
        "timeout",
    ];
    fn values(&self) -> Vec<String> {
        let o = self.outcome_counts;
        texts([
            Value::Real(self.x_m, 4),
            Value::Real(self.y_m, 4),
            Value::Count(self.trials),
            Value::Count(self.successes),
            Value::Real(self.probability, 4),
            Value::Count(o[1]),
            Value::Count(o[2]),
            Value::Count(o[3]),
            Value::Count(o[4]),
        ])
    }
}

/// A launch of the hand-launch protocol (Figures 4.2 and 4.3) as its CSV row: the trial
/// number, the launch flown and how it ended.
#[derive(Debug, Clone, Copy)]
pub struct ProtocolRow<'a> {
    /// Trial number, from 0.
    pub trial: usize,
    /// The launch and its outcome.
    pub flown: &'a ProtocolTrial2d,
}

impl CsvRow for ProtocolRow<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "trial",
        "launch_x_m",
        "launch_y_m",
        "launch_heading_deg",
        "speed_mps",
        "outcome",
        "end_time_s",
    ];
    fn values(&self) -> Vec<String> {
        let (l, o) = (&self.flown.launch, &self.flown.outcome);
        texts([
            Value::Count(self.trial as u64),
            Value::Real(l.x_m, 4),
            Value::Real(l.y_m, 4),
            Value::Real(l.heading_rad.to_degrees(), 3),
            Value::Real(l.speed_mps, 4),
            Value::Word(o.reason()),
            Value::Real(o.time_s(), 4),
        ])
    }
}

/// A sample of a protocol launch's path as its CSV row.
#[derive(Debug, Clone, Copy)]
pub struct ProtocolPathRow {
    /// Trial number, from 0.
    pub trial: usize,
    /// The sample.
    pub point: TrajectoryPoint,
}

impl CsvRow for ProtocolPathRow {
    const COLUMNS: &'static [&'static str] = &["trial", "time_s", "x_m", "y_m", "heading_deg"];
    fn values(&self) -> Vec<String> {
        let p = &self.point;
        texts([
            Value::Count(self.trial as u64),
            Value::Real(p.time_s, 4),
            Value::Real(p.x_m, 4),
            Value::Real(p.y_m, 4),
            Value::Real(p.heading_rad.to_degrees(), 3),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_rows::{csv_text, line};

    #[test]
    fn rows_write_their_columns_with_their_decimals() {
        let c = ReachCell {
            x_m: 0.1,
            y_m: -0.25,
            geometric_feasible: true,
            closed_loop_success: false,
            outcome: "wall",
        };
        assert_eq!(
            csv_text([&c]).unwrap(),
            "x_m,y_m,geometric_feasible,closed_loop_success,outcome\n0.1000,-0.2500,true,false,wall\n"
        );
        let m = CellResult {
            x_m: 0.0,
            y_m: 0.8,
            trials: 3,
            successes: 2,
            probability: 2.0 / 3.0,
            outcome_counts: [2, 1, 0, 0, 0],
        };
        assert_eq!(line(&m), "0.0000,0.8000,3,2,0.6667,1,0,0,0");
        let p = TrajectoryPoint {
            time_s: 0.01,
            x_m: 1.0,
            y_m: 2.0,
            heading_rad: std::f64::consts::FRAC_PI_2,
            command_rad: 0.0,
        };
        assert_eq!(line(&p), "0.01000,1.000000,2.000000,90.0000,0.0000");
    }

    #[test]
    fn a_row_is_read_back_by_its_column_names() {
        #[derive(Debug, serde::Deserialize)]
        struct Named {
            outcome: String,
            geometric_feasible: String,
        }
        let s: Named = read_named::<ReachCell, _>("0.1,0.2,true,false,wall").unwrap();
        assert_eq!(
            (s.outcome.as_str(), s.geometric_feasible.as_str()),
            ("wall", "true")
        );
        let e = read_named::<ReachCell, Named>("0.1,0.2,true").unwrap_err();
        assert!(e.contains("5 fields"), "{e}");
    }

    #[test]
    fn cells_read_back_equal_the_cells_written() {
        let c = ReachCell {
            x_m: 0.1,
            y_m: 0.2,
            geometric_feasible: true,
            closed_loop_success: false,
            outcome: "missed",
        };
        assert_eq!(ReachCell::read_row(&line(&c), (0.1, 0.2)), Ok(c));
        let e = ReachCell::read_row("0.1,0.2,yes,false,missed", (0.1, 0.2)).unwrap_err();
        assert_eq!(e, "geometric_feasible `yes` is not true or false");
        let e = ReachCell::read_row("0.1,0.2,true,false,crashed", (0.1, 0.2)).unwrap_err();
        assert_eq!(e, "unknown outcome `crashed`");
        let m = CellResult {
            x_m: 0.0,
            y_m: 0.8,
            trials: 4,
            successes: 1,
            probability: 0.25,
            outcome_counts: [1, 1, 1, 0, 1],
        };
        assert_eq!(CellResult::read_row(&line(&m), (0.0, 0.8)), Ok(m));
        let e = CellResult::read_row("0,0.8,4,1,0.25,1,-1,0,1", (0.0, 0.8)).unwrap_err();
        assert_eq!(e, "missed `-1` is not a non-negative integer");
    }
}
