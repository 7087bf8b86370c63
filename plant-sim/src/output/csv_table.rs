//! A CSV file read by column name, for the files other commands wrote (a campaign's `runs.csv`
//! and `envelopes.csv`, a campaign run's decimated `trajectory.csv`). Fields may be quoted
//! (RFC 4180: `"a, b"`, `""` for a quote), as `runs.csv` quotes its reasons. Every error names
//! the file, the line and the column.

use std::path::{Path, PathBuf};

/// A CSV file's header and rows, as text.
#[derive(Clone, Debug)]
pub struct CsvTable {
    pub path: PathBuf,
    pub header: Vec<String>,
    /// Each row's fields (as many as the header: checked on reading).
    pub rows: Vec<Vec<String>>,
    /// The file line each row starts on (the header is line 1).
    pub lines: Vec<usize>,
}

/// The records of `text`: fields split at commas outside quotes, records at newlines outside
/// quotes; an unterminated quote is an error naming its line.
fn records(text: &str) -> Result<Vec<(usize, Vec<String>)>, String> {
    let mut out = Vec::new();
    let (mut fields, mut field) = (Vec::new(), String::new());
    let (mut quoted, mut line, mut start) = (false, 1usize, 1usize);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => fields.push(std::mem::take(&mut field)),
            (false, '\n') => {
                fields.push(std::mem::take(&mut field));
                out.push((start, std::mem::take(&mut fields)));
                line += 1;
                start = line;
            }
            (false, '\r') if chars.peek() == Some(&'\n') => {}
            (_, c) => {
                if c == '\n' {
                    line += 1;
                }
                field.push(c);
            }
        }
    }
    if quoted {
        return Err(format!("line {start}: a quoted field is not closed"));
    }
    if !field.is_empty() || !fields.is_empty() {
        fields.push(field);
        out.push((start, fields));
    }
    Ok(out)
}

impl CsvTable {
    /// Read `path`; a row whose field count is not the header's is an error naming its line.
    pub fn read(path: &Path) -> Result<CsvTable, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let mut recs = records(&text)
            .map_err(|e| format!("{}: {e}", path.display()))?
            .into_iter();
        let (_, header) = recs
            .next()
            .ok_or_else(|| format!("{}: empty file", path.display()))?;
        let (mut rows, mut lines) = (Vec::new(), Vec::new());
        for (line, r) in recs {
            if r.len() != header.len() {
                return Err(format!(
                    "{}: line {line}: {} fields, the header has {}",
                    path.display(),
                    r.len(),
                    header.len()
                ));
            }
            rows.push(r);
            lines.push(line);
        }
        Ok(CsvTable {
            path: path.to_path_buf(),
            header,
            rows,
            lines,
        })
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Result<usize, String> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| format!("{}: no column '{name}'", self.path.display()))
    }

    fn line(&self, k: usize) -> usize {
        self.lines[k]
    }

    /// Column `c` of every row as numbers; an empty field is `None`, any other text that is not
    /// a number is an error naming the line, the column and the text.
    pub fn numbers(&self, c: usize) -> Result<Vec<Option<f64>>, String> {
        self.rows
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let s = r[c].trim();
                if s.is_empty() {
                    return Ok(None);
                }
                s.parse::<f64>().map(Some).map_err(|_| {
                    format!(
                        "{}: line {}: column '{}' = '{s}' is not a number",
                        self.path.display(),
                        self.line(k),
                        self.header[c]
                    )
                })
            })
            .collect()
    }

    /// As [`CsvTable::numbers`], every field required.
    pub fn required_numbers(&self, c: usize) -> Result<Vec<f64>, String> {
        let v = self.numbers(c)?;
        v.iter()
            .enumerate()
            .map(|(k, x)| {
                x.ok_or_else(|| {
                    format!(
                        "{}: line {}: column '{}' is empty",
                        self.path.display(),
                        self.line(k),
                        self.header[c]
                    )
                })
            })
            .collect()
    }

    /// The numbers of the column named `name`.
    pub fn numbers_of(&self, name: &str) -> Result<Vec<Option<f64>>, String> {
        self.numbers(self.column(name)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoted_fields_keep_commas_quotes_and_newlines() {
        let r = records("a,b,c\n1,\"x, \"\"y\"\"\",\"two\nlines\"\n2,,z").unwrap();
        assert_eq!(r.len(), 3);
        assert_eq!(r[1].1, vec!["1", "x, \"y\"", "two\nlines"]);
        assert_eq!(r[2], (4, vec!["2".into(), "".into(), "z".into()]));
        assert!(records("a\n\"open").unwrap_err().contains("line 2"));
    }

    #[test]
    fn bad_numbers_name_line_and_column() {
        let dir = std::env::temp_dir().join(format!("csv_table_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.csv");
        std::fs::write(&p, "t,x\n0,1\n1,oops\n").unwrap();
        let t = CsvTable::read(&p).unwrap();
        let e = t.numbers_of("x").unwrap_err();
        assert!(e.contains("t.csv: line 3: column 'x' = 'oops'"), "{e}");
        assert!(t.column("y").unwrap_err().contains("no column 'y'"));
        std::fs::write(&p, "t,x\n0,1,2\n").unwrap();
        let e = CsvTable::read(&p).unwrap_err();
        assert!(e.contains("line 2: 3 fields, the header has 2"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
