//! Tables written from typed rows: a row type names its columns (with their units) and
//! formats its own values (numbers with their column's decimals, [`Value`]), [`read_named`]
//! reads a line back by column name with serde, and [`csv_text`] writes the header and
//! the records through
//! the `csv` crate, which quotes a field only where it holds a comma, a quote or a line
//! break (the quoting of [`crate::formats::csv_table::csv_field`]).

/// A row of a CSV table.
pub trait CsvRow {
    /// The table's column names, each carrying its unit, in order.
    const COLUMNS: &'static [&'static str];
    /// This row's values, formatted for the file, in the order of [`CsvRow::COLUMNS`]
    /// (an empty string where the row has no value).
    fn values(&self) -> Vec<String>;
}

/// The table of `rows` as CSV text: the header, then one record per row, each ended by
/// `\n`.
pub fn csv_text<'a, R: CsvRow + 'a>(
    rows: impl IntoIterator<Item = &'a R>,
) -> Result<String, csv::Error> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(R::COLUMNS)?;
    for r in rows {
        w.write_record(r.values())?;
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    // Every field written is a Rust string, so the bytes are UTF-8.
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// One value of a row as a CSV writes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A number with this many decimals.
    Real(f64, usize),
    /// A count.
    Count(u64),
    /// `true` or `false`.
    Flag(bool),
    /// A word, e.g. an outcome's reason.
    Word(&'static str),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Value::Real(v, decimals) => write!(f, "{v:.decimals$}"),
            Value::Count(n) => write!(f, "{n}"),
            Value::Flag(b) => write!(f, "{b}"),
            Value::Word(w) => f.write_str(w),
        }
    }
}

/// The header line of `R`'s CSV, without a line end.
pub fn header<R: CsvRow>() -> String {
    R::COLUMNS.join(",")
}

/// One row as CSV, without a line end, quoted as [`csv_text`] quotes it.
pub fn line<R: CsvRow>(row: &R) -> String {
    let cells: Vec<String> = row
        .values()
        .iter()
        .map(|v| crate::formats::csv_table::csv_field(v))
        .collect();
    cells.join(",")
}

/// Reads one CSV line of `R`'s columns into `T` by column name (serde), so a reader
/// names the columns it needs and never counts positions. The error is the csv
/// crate's, for a line that is not one record of exactly those columns.
pub fn read_named<R: CsvRow, T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    let names = csv::StringRecord::from(R::COLUMNS.to_vec());
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    let mut rec = csv::StringRecord::new();
    match rdr.read_record(&mut rec) {
        Ok(true) if rec.len() == names.len() => {}
        Ok(_) => {
            return Err(format!(
                "expected the {} fields {}",
                names.len(),
                header::<R>()
            ))
        }
        Err(e) => return Err(e.to_string()),
    }
    rec.deserialize(Some(&names)).map_err(|e| e.to_string())
}

/// Values as the strings a row writes.
pub fn texts<const N: usize>(values: [Value; N]) -> Vec<String> {
    values.iter().map(Value::to_string).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Row(f64, &'static str);

    impl CsvRow for Row {
        const COLUMNS: &'static [&'static str] = &["x_m", "note"];
        fn values(&self) -> Vec<String> {
            vec![format!("{:.3}", self.0), self.1.to_string()]
        }
    }

    #[test]
    fn rows_are_written_under_their_header_and_quoted_only_where_needed() {
        let text = csv_text(&[Row(1.0, "plain"), Row(-0.5, "a, b"), Row(2.0, "")]).unwrap();
        assert_eq!(text, "x_m,note\n1.000,plain\n-0.500,\"a, b\"\n2.000,\n");
    }

    #[test]
    fn a_row_of_the_wrong_length_is_refused() {
        struct Short;
        impl CsvRow for Short {
            const COLUMNS: &'static [&'static str] = &["a", "b"];
            fn values(&self) -> Vec<String> {
                vec!["1".into()]
            }
        }
        assert!(csv_text(&[Short]).is_err());
    }
}
