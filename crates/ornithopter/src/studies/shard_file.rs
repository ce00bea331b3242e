//! Shard files: what a study's shard writes and what a merge reads back
//! (docs/distributed.md).
//!
//! A shard's CSV has the unsharded study's columns after one leading index column
//! (`cell_index`, `launch_index`: the row's global unit number) and sometimes trailing
//! columns the merge needs to rebuild exact results; its sidecar `NAME.csv.json` names the
//! study, the program version, the shard `i/n`, the number of units and rows, and every
//! setting that fixes the result (resolved scenario, seed, trials, grid, model
//! fingerprint) and a digest of all of it with the CSV's bytes. [`read`] refuses shards
//! that do not belong together, a missing or repeated shard, rows that are not the
//! shard's own, and [`ShardSet`] a shard whose rows or sidecar changed after it ran (the
//! digest) and settings that the study could not have produced (re-derived where they
//! can be: the scenario from its file and overrides).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::formats::io::read_text_limited;
use crate::formats::io::sidecar_path;
use crate::formats::io::MAX_SETTINGS_BYTES;
use crate::formats::io::MAX_TABLE_BYTES;
use crate::formats::provenance::fnv1a64;
use crate::studies::shard::Shard;
use crate::studies::window::scenario::WindowScenario;
use crate::studies::window::scenario_file::load_scenario;
use crate::studies::window::with_altitude_keys::split_window3d_overrides;
use crate::studies::window::yaw_plane::WindowSim;

/// `format` of a shard sidecar.
const SHARD_FORMAT: &str = "ornithopter-shard";
/// `format_version` of a shard sidecar (2: with the digest).
const SHARD_FORMAT_VERSION: u64 = 2;

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// Why shards were refused: a message naming the file, line or setting, and the error
/// underneath when there is one.
#[derive(Debug)]
pub struct ShardFileError {
    message: Option<String>,
    source: Option<BoxError>,
}

impl ShardFileError {
    fn msg(message: impl Into<String>) -> Self {
        Self {
            message: Some(message.into()),
            source: None,
        }
    }

    fn context<E: std::error::Error + Send + Sync + 'static>(
        message: impl Into<String>,
    ) -> impl FnOnce(E) -> Self {
        let message = message.into();
        move |e| Self {
            message: Some(message),
            source: Some(Box::new(e)),
        }
    }

    /// `e` itself, as if it were this error.
    fn transparent<E: std::error::Error + Send + Sync + 'static>(e: E) -> Self {
        Self {
            message: None,
            source: Some(Box::new(e)),
        }
    }
}

impl std::fmt::Display for ShardFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.message, &self.source) {
            (Some(m), _) => f.write_str(m),
            (None, Some(e)) => e.fmt(f),
            (None, None) => Ok(()),
        }
    }
}

impl std::error::Error for ShardFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        let inner = self.source.as_deref()?;
        if self.message.is_some() {
            Some(inner)
        } else {
            inner.source()
        }
    }
}

macro_rules! bail {
    ($($t:tt)*) => {
        return Err(ShardFileError::msg(format!($($t)*)))
    };
}

/// The digest of a shard: FNV-1a 64 (`formats::provenance::fnv1a64`) of the sidecar's
/// `shard` object without its `digest` (serialised with sorted keys) and the CSV's
/// bytes. Not a signature: it catches a hand edit of a row or of a sidecar, not a forger
/// who recomputes it.
fn digest(shard: &serde_json::Value, csv: &str) -> String {
    let mut s = shard.clone();
    if let Some(o) = s.as_object_mut() {
        o.remove("digest");
    }
    format!("fnv1a64:{:016x}", fnv1a64(format!("{s}\n{csv}").as_bytes()))
}

/// One shard's output, ready to be written.
pub struct ShardFile<'a> {
    /// The study, as its command is spelt (`yaw montecarlo`).
    pub study: &'static str,
    /// Every setting that fixes the result; shards merge only when these are equal.
    pub settings: serde_json::Value,
    /// Which shard.
    pub shard: Shard,
    /// Units of work of the whole study (cells, launches).
    pub units: u64,
    /// What a unit is, singular (`cell`, `launch`): the index column is `{unit}_index`.
    pub unit: &'static str,
    /// The CSV header after the index column, without a newline.
    pub header: &'a str,
    /// `(global index, row after the index column)`, in index order.
    pub rows: Vec<(u64, String)>,
}

impl ShardFile<'_> {
    /// The shard's CSV and its sidecar's text.
    pub fn render(&self) -> Result<(String, String), serde_json::Error> {
        let mut csv = format!("{}_index,{}\n", self.unit, self.header);
        for (i, r) in &self.rows {
            let _ = writeln!(csv, "{i},{r}");
        }
        let mut v = serde_json::json!({
            "provenance": format!(
                "shard {} of `ornithopter {}` (ornithopter {}): rows are the units i with i % {} == {}; merge with `ornithopter merge-shards` (docs/distributed.md)",
                self.shard, self.study, env!("CARGO_PKG_VERSION"), self.shard.count(), self.shard.index()
            ),
            "format": "docs/distributed.md",
            "shard": {
                "format": SHARD_FORMAT,
                "format_version": SHARD_FORMAT_VERSION,
                "study": self.study,
                "version": env!("CARGO_PKG_VERSION"),
                "index": self.shard.index(),
                "count": self.shard.count(),
                "units": self.units,
                "unit": self.unit,
                "rows": self.rows.len(),
                "header": self.header,
                "settings": self.settings,
            },
        });
        let d = digest(&v["shard"], &csv);
        v["shard"]["digest"] = d.into();
        Ok((csv, serde_json::to_string_pretty(&v)? + "\n"))
    }
}

/// The shards of one study, checked and put back together.
pub struct ShardSet {
    /// The study (`yaw montecarlo`).
    pub study: String,
    /// Its settings (equal in every shard).
    pub settings: serde_json::Value,
    /// Number of shards.
    pub count: u64,
    /// The CSV header after the index column.
    pub header: String,
    /// Every row's fields after the index column, the row text, in global index order
    /// (`rows[i]` is unit `i`).
    pub rows: Vec<Row>,
    /// Why a shard's digest does not match ([`ShardSet::check_digests`]).
    edited: Vec<String>,
}

/// One merged row.
pub struct Row {
    /// The shard file it came from, and its line, for messages.
    pub origin: String,
    /// The row after the index column.
    pub text: String,
}

impl Row {
    /// The row's fields.
    pub fn fields(&self) -> Vec<&str> {
        self.text.split(',').collect()
    }
}

impl ShardSet {
    /// A setting, or an error naming it.
    pub fn setting(&self, key: &str) -> Result<&serde_json::Value, ShardFileError> {
        self.settings.get(key).ok_or_else(|| {
            ShardFileError::msg(format!("the shards' sidecars have no settings.{key}"))
        })
    }

    /// A setting deserialised into `T`.
    pub fn setting_as<T: serde::de::DeserializeOwned>(
        &self,
        key: &str,
    ) -> Result<T, ShardFileError> {
        serde_json::from_value(self.setting(key)?.clone()).map_err(ShardFileError::context(
            format!("settings.{key} of the shards' sidecars is malformed"),
        ))
    }

    /// Row `i`'s fields by column name (through `csv`, as the header names them).
    pub fn named_fields(&self, i: usize) -> Result<BTreeMap<String, String>, ShardFileError> {
        let header = csv::StringRecord::from(self.header.split(',').collect::<Vec<_>>());
        let r = &self.rows[i];
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(r.text.as_bytes());
        let record = reader
            .records()
            .next()
            .transpose()
            .map_err(ShardFileError::context(format!(
                "{}: not a CSV row",
                r.origin
            )))?
            .unwrap_or_default();
        record
            .deserialize(Some(&header))
            .map_err(ShardFileError::context(format!(
                "{}: its fields do not match the header",
                r.origin
            )))
    }

    /// Refuses the set if a shard's CSV or sidecar changed after it ran (its digest). A
    /// merge calls it after checking every row, so a row that contradicts the study is
    /// named first.
    pub fn check_digests(&self) -> Result<(), ShardFileError> {
        if let Some(e) = self.edited.first() {
            bail!("{e}");
        }
        Ok(())
    }

    /// Refuses the set unless a rebuilt row matches the shard's row exactly (the
    /// scenario, model or program changed between the shards and the merge, or the file
    /// was edited).
    pub fn check_row(&self, i: usize, rebuilt: &str) -> Result<(), ShardFileError> {
        let r = &self.rows[i];
        if r.text != rebuilt {
            bail!(
                "{}: the row of unit {i} does not match the study it names (expected `{rebuilt}`, found `{}`); was the file edited, or the model changed since the shards ran?",
                r.origin,
                r.text
            );
        }
        Ok(())
    }

    /// The scenario the shards' `scenario_file` and `overrides` give (the 2-D part; the
    /// `window3d.` overrides are returned apart for the 3-D studies), resolved as the
    /// study resolves it; `None` when the settings name a scenario file this machine
    /// cannot read (the digest then vouches for the recorded scenario) or record no
    /// overrides.
    pub fn rederived_scenario(
        &self,
    ) -> Result<Option<(WindowScenario, Vec<String>)>, ShardFileError> {
        let Some(overrides) = self.settings.get("overrides") else {
            return Ok(None);
        };
        let overrides: Vec<String> = serde_json::from_value(overrides.clone()).map_err(
            ShardFileError::context("settings.overrides of the shards' sidecars is malformed"),
        )?;
        let file: Option<PathBuf> = self.setting_as("scenario_file")?;
        if file.as_ref().is_some_and(|f| !f.is_file()) {
            return Ok(None);
        }
        let (plane, w3) = split_window3d_overrides(&overrides);
        let sc = load_scenario(file.as_deref(), &plane).map_err(ShardFileError::context(
            "the shards' scenario_file and overrides no longer give a valid scenario",
        ))?;
        let sc = WindowSim::new(&sc)
            .map_err(ShardFileError::transparent)?
            .scenario;
        Ok(Some((sc, w3)))
    }

    /// Refuses settings `key` unless they equal `rederived` (as JSON), naming the first
    /// differing key: the sidecars were edited (in every shard alike), or the scenario
    /// file changed since the shards ran.
    pub fn check_rederived(
        &self,
        key: &str,
        rederived: &serde_json::Value,
    ) -> Result<(), ShardFileError> {
        let recorded = self.setting(key)?;
        if recorded != rederived {
            let at = first_difference(rederived, recorded, &format!("shard.settings.{key}"));
            bail!(
                "the shards' {at} is not what their scenario_file and overrides give: the sidecars were edited, or the scenario file changed since the shards ran; run the shards again"
            );
        }
        Ok(())
    }
}

struct Side {
    path: PathBuf,
    study: String,
    version: String,
    index: u64,
    count: u64,
    units: u64,
    unit: String,
    rows: u64,
    header: String,
    settings: serde_json::Value,
    /// The `shard` object as read, and its recorded digest.
    object: serde_json::Value,
    digest: String,
}

fn read_side(csv: &Path) -> Result<Side, ShardFileError> {
    let path = sidecar_path(csv);
    let text =
        read_text_limited(&path, MAX_SETTINGS_BYTES).map_err(ShardFileError::context(format!(
            "cannot read {}, the sidecar of {}: only files written with --shard can be merged",
            path.display(),
            csv.display()
        )))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(ShardFileError::context(
        format!("{}: not valid JSON", path.display()),
    ))?;
    let Some(s) = v.get("shard") else {
        bail!(
            "{}: no `shard` object: not a shard's sidecar",
            path.display()
        );
    };
    let str_of = |k: &str| -> Result<String, ShardFileError> {
        s.get(k)
            .and_then(|x| x.as_str())
            .map(str::to_string)
            .ok_or_else(|| {
                ShardFileError::msg(format!(
                    "{}: shard.{k} missing or not a string",
                    path.display()
                ))
            })
    };
    let u64_of = |k: &str| -> Result<u64, ShardFileError> {
        s.get(k).and_then(serde_json::Value::as_u64).ok_or_else(|| {
            ShardFileError::msg(format!(
                "{}: shard.{k} missing or not a non-negative integer",
                path.display()
            ))
        })
    };
    if str_of("format")? != SHARD_FORMAT || u64_of("format_version")? != SHARD_FORMAT_VERSION {
        bail!(
            "{}: expected shard.format = \"{SHARD_FORMAT}\" and shard.format_version = {SHARD_FORMAT_VERSION} (a shard of another version of the program: run the shards again with this one)",
            path.display()
        );
    }
    let (index, count) = (u64_of("index")?, u64_of("count")?);
    if let Err(e) = Shard::new(index, count) {
        bail!("{}: {e}", path.display());
    }
    let Some(settings) = s.get("settings").cloned() else {
        bail!("{}: shard.settings missing", path.display());
    };
    Ok(Side {
        study: str_of("study")?,
        version: str_of("version")?,
        index,
        count,
        units: u64_of("units")?,
        unit: str_of("unit")?,
        rows: u64_of("rows")?,
        header: str_of("header")?,
        settings,
        digest: str_of("digest")?,
        object: s.clone(),
        path,
    })
}

/// The first key (dotted path) where two JSON values differ.
fn first_difference(a: &serde_json::Value, b: &serde_json::Value, at: &str) -> String {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let (p, q) = (x.get(k), y.get(k));
                if p != q {
                    let at = format!("{at}.{k}");
                    return match (p, q) {
                        (Some(p), Some(q)) => first_difference(p, q, &at),
                        _ => at,
                    };
                }
            }
            at.into()
        }
        _ => at.into(),
    }
}

/// Refuses a shard of `sides` that is not of the same study, version, settings and
/// split as the first.
fn check_alike(sides: &[Side]) -> Result<(), ShardFileError> {
    let first = &sides[0];
    let name = |s: &Side| s.path.display().to_string();
    for s in &sides[1..] {
        for (what, a, b) in [
            ("study", &first.study, &s.study),
            ("version", &first.version, &s.version),
            ("unit", &first.unit, &s.unit),
            ("header", &first.header, &s.header),
        ] {
            if a != b {
                bail!(
                    "{} has shard.{what} `{b}` but {} has `{a}`: these shards are not of one study",
                    name(s),
                    name(first)
                );
            }
        }
        if s.settings != first.settings {
            // Name the resolved setting that differs (`scenario.camera.hfov_deg`) before
            // the inputs it was resolved from (`overrides`, `scenario_file`).
            let resolved = |v: &serde_json::Value| {
                let mut v = v.clone();
                if let Some(o) = v.as_object_mut() {
                    o.remove("overrides");
                    o.remove("scenario_file");
                }
                v
            };
            let (a, b) = (resolved(&first.settings), resolved(&s.settings));
            let at = if a != b {
                first_difference(&a, &b, "shard.settings")
            } else {
                first_difference(&first.settings, &s.settings, "shard.settings")
            };
            bail!(
                "{} and {} differ in {at}: shards of different settings (seed, trials, grid, scenario, model) cannot be merged",
                name(s),
                name(first)
            );
        }
        for (what, a, b) in [
            ("count", first.count, s.count),
            ("units", first.units, s.units),
        ] {
            if a != b {
                bail!(
                    "{} has shard.{what} {b} but {} has {a}: these shards are not of one split",
                    name(s),
                    name(first)
                );
            }
        }
    }
    Ok(())
}

/// Reads and checks the shards `paths` of one study: same study, program version,
/// settings, number of shards, units and header; every shard once; every row the
/// shard's own, in order, as many as its sidecar says. `check_path` refuses a path
/// before its sidecar is read (the front end's rule for its file names). Returns the
/// rows in global order.
pub fn read(
    paths: &[PathBuf],
    check_path: &dyn Fn(&Path) -> Result<(), String>,
) -> Result<ShardSet, ShardFileError> {
    if paths.is_empty() {
        bail!("no shard files given");
    }
    let mut sides = Vec::with_capacity(paths.len());
    for p in paths {
        check_path(p).map_err(ShardFileError::msg)?;
        sides.push(read_side(p)?);
    }
    check_alike(&sides)?;
    let first = &sides[0];
    let mut by_index: BTreeMap<u64, usize> = BTreeMap::new();
    for (k, s) in sides.iter().enumerate() {
        if let Some(&j) = by_index.get(&s.index) {
            bail!(
                "shard {}/{} is given twice: {} and {}",
                s.index,
                s.count,
                paths[j].display(),
                paths[k].display()
            );
        }
        by_index.insert(s.index, k);
    }
    let missing: Vec<String> = (0..first.count)
        .filter(|i| !by_index.contains_key(i))
        .take(10)
        .map(|i| format!("{i}/{}", first.count))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard{} {} missing: {} of the {} shards given",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            sides.len(),
            first.count
        );
    }
    let units = first.units;
    // Cheap consistency first; memory then grows only with the rows actually read (a
    // sidecar's counts are not trusted with an allocation).
    let mut shards = Vec::with_capacity(sides.len());
    for s in &sides {
        let Ok(shard) = Shard::new(s.index, s.count) else {
            bail!("{}: shard {}/{}", s.path.display(), s.index, s.count);
        };
        if s.rows != shard.len(units) {
            bail!(
                "{}: says {} rows, but shard {shard} of {units} units holds {}",
                s.path.display(),
                s.rows,
                shard.len(units)
            );
        }
        shards.push(shard);
    }
    let mut rows: Vec<(u64, Row)> = Vec::new();
    let mut edited = Vec::new();
    for (s, &shard) in sides.iter().zip(&shards) {
        let csv = &paths[by_index[&s.index]];
        let text = read_text_limited(csv, MAX_TABLE_BYTES).map_err(ShardFileError::context(
            format!("cannot read {}", csv.display()),
        ))?;
        if digest(&s.object, &text) != s.digest {
            edited.push(format!(
                "{} or its sidecar {} changed after the shard ran (their digest is not the recorded {}): a row or a setting was edited; run the shard again",
                csv.display(),
                s.path.display(),
                s.digest
            ));
        }
        read_rows(s, shard, units, csv, &text, &mut rows)?;
    }
    Ok(ShardSet {
        study: first.study.clone(),
        settings: first.settings.clone(),
        count: first.count,
        header: first.header.clone(),
        edited,
        rows: {
            // Every shard holds exactly its units and all shards are present, so the
            // sorted indices are 0..units.
            rows.sort_by_key(|(i, _)| *i);
            debug_assert!(rows.iter().enumerate().all(|(k, (i, _))| k as u64 == *i));
            rows.into_iter().map(|(_, r)| r).collect()
        },
    })
}

/// Checks the rows of one shard's CSV `text` (header, indices in order, field counts,
/// row count) and appends them to `rows` with their global index.
fn read_rows(
    s: &Side,
    shard: Shard,
    units: u64,
    csv: &Path,
    text: &str,
    rows: &mut Vec<(u64, Row)>,
) -> Result<(), ShardFileError> {
    let header_line = format!("{}_index,{}", s.unit, s.header);
    let columns = s.header.split(',').count();
    let mut lines = text.lines();
    let h = lines.next().unwrap_or_default();
    if h != header_line {
        bail!(
            "{}: line 1 is `{h}`, expected the header `{header_line}` its sidecar names",
            csv.display()
        );
    }
    let mut expected = shard.units(units);
    let mut n = 0u64;
    for (k, line) in lines.enumerate() {
        let lineno = k + 2;
        let (idx, rest) = line.split_once(',').unwrap_or((line, ""));
        let Ok(i) = idx.parse::<u64>() else {
            bail!(
                "{}, line {lineno}: {}_index `{idx}` is not a non-negative integer",
                csv.display(),
                s.unit
            );
        };
        match expected.next() {
            Some(e) if e == i => {}
            Some(e) => bail!(
                "{}, line {lineno}: {}_index {i}, expected {e} (shard {shard} holds the units {}, {}, ... below {units}, in order)",
                csv.display(),
                s.unit,
                shard.index(),
                shard.index() + shard.count()
            ),
            None => bail!(
                "{}, line {lineno}: {}_index {i} is one row too many: shard {shard} of {units} units holds {} rows",
                csv.display(),
                s.unit,
                shard.len(units)
            ),
        }
        let got = rest.split(',').count();
        if got != columns {
            bail!(
                "{}, line {lineno}: {got} fields after the index, expected {columns} ({})",
                csv.display(),
                s.header
            );
        }
        rows.push((
            i,
            Row {
                origin: format!("{}, line {lineno}", csv.display()),
                text: rest.to_string(),
            },
        ));
        n += 1;
    }
    if let Some(e) = expected.next() {
        bail!(
            "{}: ends after {n} rows, before {}_index {e}: shard {shard} of {units} units holds {} rows (truncated file?)",
            csv.display(),
            s.unit,
            shard.len(units)
        );
    }
    if n != s.rows {
        bail!(
            "{}: {n} rows, but its sidecar says {}",
            csv.display(),
            s.rows
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "ornithopter-shard-file-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn write_shard(d: &Path, i: u64, n: u64, units: u64) -> PathBuf {
        let shard = Shard::new(i, n).unwrap();
        let f = ShardFile {
            study: "test study",
            settings: serde_json::json!({ "seed": 1 }),
            shard,
            units,
            unit: "cell",
            header: "a,b",
            rows: shard
                .units(units)
                .map(|u| (u, format!("{u},x{u}")))
                .collect(),
        };
        let (csv, side) = f.render().unwrap();
        let p = d.join(format!("s{i}.csv"));
        std::fs::write(&p, csv).unwrap();
        std::fs::write(sidecar_path(&p), side).unwrap();
        p
    }

    #[test]
    fn shards_read_back_in_global_order_with_fields_by_name() {
        let d = scratch("order");
        let paths = vec![write_shard(&d, 1, 2, 5), write_shard(&d, 0, 2, 5)];
        let set = read(&paths, &|_| Ok(())).unwrap();
        assert_eq!(set.rows.len(), 5);
        assert_eq!(set.rows[3].text, "3,x3");
        let f = set.named_fields(3).unwrap();
        assert_eq!(f["a"], "3");
        assert_eq!(f["b"], "x3");
        set.check_digests().unwrap();
        assert!(set.check_row(3, "3,x4").is_err());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_missing_shard_or_an_edited_row_is_refused() {
        let d = scratch("refuse");
        let p0 = write_shard(&d, 0, 2, 5);
        let e = read(std::slice::from_ref(&p0), &|_| Ok(())).err().unwrap();
        assert!(e.to_string().contains("shard 1/2 missing"), "{e}");
        let p1 = write_shard(&d, 1, 2, 5);
        let text = std::fs::read_to_string(&p1).unwrap();
        std::fs::write(&p1, text.replace("x3", "x9")).unwrap();
        let set = read(&[p0, p1], &|_| Ok(())).unwrap();
        let e = set.check_digests().unwrap_err();
        assert!(e.to_string().contains("changed after the shard ran"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
