//! Per-sweep traces (sweep, energy, area, volume, acceptance, ...) as CSV.
//!
//! A header line of column names, then one line of numbers per row. Values are
//! written so they read back bit-identically: integers without a decimal point
//! (so a `sweep` column looks like one), everything else in shortest round-trip
//! form, non-finite values as `NaN`, `inf`, `-inf` (which numpy and pandas read).
//! Column names are checked so that the file never needs quoting.

use std::fmt;
use std::path::Path;

/// A problem building or reading a trace; its `Display` is the message the
/// user sees.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CsvError {
    /// No column names.
    #[error("a trace needs at least one column")]
    NoColumns,
    /// A column name given twice.
    #[error("column `{0}` appears twice")]
    DuplicateColumn(String),
    /// An empty column name.
    #[error("column names must not be empty")]
    EmptyColumnName,
    /// A column name with a character that would need quoting.
    #[error(
        "column name {name:?} contains {found:?}; commas, quotes and line breaks are not allowed"
    )]
    ColumnNameChar {
        /// The name.
        name: String,
        /// The character.
        found: char,
    },
    /// A column name with leading or trailing spaces.
    #[error("column name {0:?} has leading or trailing spaces")]
    ColumnNameSpaces(String),
    /// A row whose length is not the number of columns.
    #[error("row has {values} values but the trace has {columns} columns ({names})")]
    RowLength {
        /// Values in the row.
        values: usize,
        /// Columns of the trace.
        columns: usize,
        /// The column names, comma-separated.
        names: String,
    },
    /// No header line.
    #[error("empty CSV: expected a header line")]
    Empty,
    /// A field that is not a number.
    #[error("line {line}: `{value}` is not a number")]
    NotANumber {
        /// The 1-based line.
        line: usize,
        /// The field as written.
        value: String,
    },
    /// A problem on a line of the text.
    #[error("line {line}: {source}")]
    AtLine {
        /// The 1-based line.
        line: usize,
        /// The problem.
        source: Box<CsvError>,
    },
}

impl CsvError {
    fn at(self, line: usize) -> CsvError {
        CsvError::AtLine {
            line,
            source: Box::new(self),
        }
    }
}

/// An in-memory trace: fixed columns, rows of equal length.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTrace {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl CsvTrace {
    /// A trace with the given column names. Names must be non-empty, unique, free
    /// of commas, quotes, line breaks and surrounding spaces.
    pub fn new<S: AsRef<str>>(columns: impl IntoIterator<Item = S>) -> Result<Self, CsvError> {
        let header: Vec<String> = columns
            .into_iter()
            .map(|c| c.as_ref().to_string())
            .collect();
        if header.is_empty() {
            return Err(CsvError::NoColumns);
        }
        for (i, name) in header.iter().enumerate() {
            check_column(name)?;
            if header[..i].contains(name) {
                return Err(CsvError::DuplicateColumn(name.clone()));
            }
        }
        Ok(CsvTrace {
            header,
            rows: Vec::new(),
        })
    }

    /// Appends a row; it must have one value per column.
    pub fn push(&mut self, row: &[f64]) -> Result<(), CsvError> {
        if row.len() != self.header.len() {
            return Err(CsvError::RowLength {
                values: row.len(),
                columns: self.header.len(),
                names: self.header.join(", "),
            });
        }
        self.rows.push(row.to_vec());
        Ok(())
    }

    /// The column names.
    pub fn columns(&self) -> &[String] {
        &self.header
    }

    /// The rows pushed so far.
    pub fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    /// The values of one column, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.header.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True when no row has been pushed.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Writes the whole trace to `path` atomically (see [`super::atomic::write_atomic`]).
    pub fn write_atomic(&self, path: &Path) -> std::io::Result<()> {
        super::atomic::write_atomic(path, self.to_string().as_bytes())
    }

    /// Reads a trace written by this type (or any plain numeric CSV with a header),
    /// for example to continue a trace when a run resumes from a checkpoint.
    pub fn parse(text: &str) -> Result<Self, CsvError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let (_, head) = lines.next().ok_or(CsvError::Empty)?;
        let mut trace = CsvTrace::new(head.split(',')).map_err(|e| e.at(1))?;
        for (n, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let row = line
                .split(',')
                .map(|v| {
                    parse_value(v.trim()).ok_or_else(|| CsvError::NotANumber {
                        line: n,
                        value: v.to_string(),
                    })
                })
                .collect::<Result<Vec<f64>, CsvError>>()?;
            trace.push(&row).map_err(|e| e.at(n))?;
        }
        Ok(trace)
    }
}

impl fmt::Display for CsvTrace {
    /// The CSV text: header line, then one line per row, each ending in `\n`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.header.join(","))?;
        for row in &self.rows {
            for (i, &x) in row.iter().enumerate() {
                if i > 0 {
                    f.write_str(",")?;
                }
                write_value(f, x)?;
            }
            f.write_str("\n")?;
        }
        Ok(())
    }
}

fn check_column(name: &str) -> Result<(), CsvError> {
    if name.is_empty() {
        return Err(CsvError::EmptyColumnName);
    }
    if let Some(c) = name
        .chars()
        .find(|&c| c == ',' || c == '"' || c.is_control())
    {
        return Err(CsvError::ColumnNameChar {
            name: name.to_string(),
            found: c,
        });
    }
    if name.trim() != name {
        return Err(CsvError::ColumnNameSpaces(name.to_string()));
    }
    Ok(())
}

/// Exact integers below 2^53 print as integers; everything else in shortest
/// round-trip form (`{:?}` keeps an exponent for tiny and huge values).
fn write_value(f: &mut fmt::Formatter<'_>, x: f64) -> fmt::Result {
    if x.is_nan() {
        f.write_str("NaN")
    } else if x.fract() == 0.0 && x.abs() < 9_007_199_254_740_992.0 {
        if x == 0.0 && x.is_sign_negative() {
            f.write_str("-0")
        } else {
            write!(f, "{}", x as i64)
        }
    } else {
        write!(f, "{x:?}")
    }
}

fn parse_value(v: &str) -> Option<f64> {
    match v {
        "NaN" | "nan" => Some(f64::NAN),
        _ => v.parse().ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_header_and_exact_rows() {
        let mut t = CsvTrace::new(["sweep", "E", "A", "acceptance"]).unwrap();
        t.push(&[0.0, -12.5, 0.1 + 0.2, 1.0]).unwrap();
        t.push(&[100.0, 1e-300, 2.5e20, 0.4321]).unwrap();
        t.push(&[200.0, f64::NAN, f64::INFINITY, -0.0]).unwrap();
        let text = t.to_string();
        assert_eq!(
            text,
            "sweep,E,A,acceptance\n0,-12.5,0.30000000000000004,1\n100,1e-300,2.5e20,0.4321\n200,NaN,inf,-0\n"
        );
        let back = CsvTrace::parse(&text).unwrap();
        assert_eq!(back.columns(), t.columns());
        for (a, b) in t.rows().iter().flatten().zip(back.rows().iter().flatten()) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a} {b}");
        }
        assert_eq!(back.column("sweep"), Some(vec![0.0, 100.0, 200.0]));
        assert_eq!(back.column("nope"), None);
        assert_eq!(back.len(), 3);
    }

    #[test]
    fn random_doubles_round_trip() {
        let mut t = CsvTrace::new(["x"]).unwrap();
        let mut s = 7u64;
        for _ in 0..5000 {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let x = f64::from_bits(s);
            if !x.is_nan() {
                t.push(&[x]).unwrap();
            }
        }
        let back = CsvTrace::parse(&t.to_string()).unwrap();
        let bits = |t: &CsvTrace| t.rows().iter().map(|r| r[0].to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&t));
    }

    #[test]
    fn validates_columns_and_rows() {
        for (cols, fragment) in [
            (vec![], "at least one column"),
            (vec!["a", ""], "must not be empty"),
            (vec!["a,b"], "contains ','"),
            (vec!["a\nb"], "contains '\\n'"),
            (vec!["say \"hi\""], "quotes"),
            (vec![" a"], "leading or trailing spaces"),
            (vec!["a", "b", "a"], "`a` appears twice"),
        ] {
            let e = CsvTrace::new(cols).unwrap_err().to_string();
            assert!(e.contains(fragment), "want {fragment:?}, got {e}");
        }
        let mut t = CsvTrace::new(["sweep", "E"]).unwrap();
        let e = t.push(&[1.0]).unwrap_err().to_string();
        assert_eq!(e, "row has 1 values but the trace has 2 columns (sweep, E)");
        assert!(t.is_empty());
        assert!(CsvTrace::parse("a,b\n1,2\n3\n")
            .unwrap_err()
            .to_string()
            .starts_with("line 3: row has 1 values"));
        assert!(CsvTrace::parse("a,b\n1,x\n")
            .unwrap_err()
            .to_string()
            .contains("line 2: `x` is not a number"));
        assert!(CsvTrace::parse("").is_err());
    }

    #[test]
    fn write_atomic_writes_the_text() {
        let dir = std::env::temp_dir().join(format!("flippy_csv_{}", std::process::id()));
        let path = dir.join("trace.csv");
        let mut t = CsvTrace::new(["sweep", "E"]).unwrap();
        t.push(&[1.0, 2.5]).unwrap();
        t.write_atomic(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "sweep,E\n1,2.5\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
