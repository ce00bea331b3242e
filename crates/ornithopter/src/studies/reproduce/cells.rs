//! The number format of `reproduce`'s data tables: each value rounded to 1e-9 and
//! written as Rust's shortest decimal, a non-finite value as an empty cell (pandas reads
//! it as NaN), and [`report_rows!`](crate::studies::reproduce::cells::report_rows), which
//! makes a struct of such numbers a [`CsvRow`](crate::formats::csv_rows::CsvRow) whose
//! column names are its field names.

/// One cell of a report table: `v` rounded to 1e-9, empty where `v` is not finite.
pub fn cell(v: f64) -> String {
    if v.is_finite() {
        format!("{}", (v * 1e9).round() / 1e9)
    } else {
        String::new()
    }
}

/// Implements [`CsvRow`](crate::formats::csv_rows::CsvRow) for a struct of `f64` fields:
/// the columns are the fields' names (which carry the units), in the order listed, each
/// written by [`cell`].
macro_rules! report_rows {
    ($($row:ident { $($field:ident),+ $(,)? })+) => {$(
        impl $crate::formats::csv_rows::CsvRow for $row {
            const COLUMNS: &'static [&'static str] = &[$(stringify!($field)),+];
            fn values(&self) -> Vec<String> {
                vec![$($crate::studies::reproduce::cells::cell(self.$field)),+]
            }
        }
    )+};
}
pub(crate) use report_rows;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_rows::csv_text;

    struct Row {
        t_s: f64,
        x_m: f64,
    }
    report_rows! { Row { t_s, x_m } }

    #[test]
    fn cells_round_to_a_nanounit_and_leave_non_finite_values_empty() {
        assert_eq!(cell(0.1 + 0.2), "0.3");
        assert_eq!(cell(1.0), "1");
        assert_eq!(cell(-2.5e-10), "-0");
        assert_eq!(cell(f64::NAN), "");
        assert_eq!(cell(f64::INFINITY), "");
        let rows = [
            Row {
                t_s: 0.0,
                x_m: 1.25,
            },
            Row {
                t_s: 0.001,
                x_m: f64::NAN,
            },
        ];
        assert_eq!(csv_text(&rows).unwrap(), "t_s,x_m\n0,1.25\n0.001,\n");
    }
}
