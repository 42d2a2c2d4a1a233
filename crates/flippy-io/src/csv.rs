//! Per-sweep traces (sweep, energy, area, volume, acceptance, ...) as CSV.
//!
//! A header line of column names, then one line of numbers per row. Values are
//! written so they read back bit-identically: integers without a decimal point
//! (so a `sweep` column looks like one), everything else in shortest round-trip
//! form, non-finite values as `NaN`, `inf`, `-inf` (which numpy and pandas read).
//! Column names are checked so that the file never needs quoting.

use std::fmt;
use std::path::Path;

/// An in-memory trace: fixed columns, rows of equal length.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTrace {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl CsvTrace {
    /// A trace with the given column names. Names must be non-empty, unique, free
    /// of commas, quotes, line breaks and surrounding spaces.
    pub fn new<S: AsRef<str>>(columns: impl IntoIterator<Item = S>) -> Result<Self, String> {
        let header: Vec<String> = columns
            .into_iter()
            .map(|c| c.as_ref().to_string())
            .collect();
        if header.is_empty() {
            return Err("a trace needs at least one column".to_string());
        }
        for (i, name) in header.iter().enumerate() {
            check_column(name)?;
            if header[..i].contains(name) {
                return Err(format!("column `{name}` appears twice"));
            }
        }
        Ok(CsvTrace {
            header,
            rows: Vec::new(),
        })
    }

    /// Appends a row; it must have one value per column.
    pub fn push(&mut self, row: &[f64]) -> Result<(), String> {
        if row.len() != self.header.len() {
            return Err(format!(
                "row has {} values but the trace has {} columns ({})",
                row.len(),
                self.header.len(),
                self.header.join(", ")
            ));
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
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let (_, head) = lines.next().ok_or("empty CSV: expected a header line")?;
        let mut trace = CsvTrace::new(head.split(',')).map_err(|e| format!("line 1: {e}"))?;
        for (n, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let row = line
                .split(',')
                .map(|v| {
                    parse_value(v.trim()).ok_or_else(|| format!("line {n}: `{v}` is not a number"))
                })
                .collect::<Result<Vec<f64>, String>>()?;
            trace.push(&row).map_err(|e| format!("line {n}: {e}"))?;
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

fn check_column(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("column names must not be empty".to_string());
    }
    if let Some(c) = name
        .chars()
        .find(|&c| c == ',' || c == '"' || c.is_control())
    {
        return Err(format!(
            "column name {name:?} contains {c:?}; commas, quotes and line breaks are not allowed"
        ));
    }
    if name.trim() != name {
        return Err(format!(
            "column name {name:?} has leading or trailing spaces"
        ));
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
            let e = CsvTrace::new(cols).unwrap_err();
            assert!(e.contains(fragment), "want {fragment:?}, got {e}");
        }
        let mut t = CsvTrace::new(["sweep", "E"]).unwrap();
        let e = t.push(&[1.0]).unwrap_err();
        assert_eq!(e, "row has 1 values but the trace has 2 columns (sweep, E)");
        assert!(t.is_empty());
        assert!(CsvTrace::parse("a,b\n1,2\n3\n")
            .unwrap_err()
            .starts_with("line 3: row has 1 values"));
        assert!(CsvTrace::parse("a,b\n1,x\n")
            .unwrap_err()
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
