//! A run's log tables (`metrics.csv`, `eval.csv`, `probs.csv`, for either learner): one typed
//! row per line, written and read through serde and the `csv` crate. The header is the row
//! type's field names and readers find each column by that name, so a column added to a table
//! cannot shift what a reader reads, and no table has a hand-written header, row or parser.
//!
//! A resumed run cuts each table back to the rows its checkpoint covers ([`LogTable::open`])
//! and appends after them, so a killed-and-resumed run has one continuous table.

use crate::LearnError;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// One CSV log of rows of type `R` (a struct of scalars: the CSV format has no nesting).
pub struct LogTable<R> {
    path: PathBuf,
    what: &'static str,
    row: PhantomData<fn(R) -> R>,
}

impl<R: Serialize + DeserializeOwned + Default> LogTable<R> {
    /// The header line: `R`'s field names in declaration order.
    pub fn header() -> Result<String, LearnError> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(R::default()).map_err(|e| encode("log row", &e))?;
        let bytes = w.into_inner().map_err(|e| encode("log row", &e.into_error()))?;
        let text = String::from_utf8_lossy(&bytes);
        Ok(text.lines().next().unwrap_or_default().to_string())
    }

    /// Opens `path` keeping its header and first `keep` rows (rewritten atomically; 0 starts
    /// the table afresh). A table with fewer than `keep` rows, or another header while rows are
    /// kept, is corrupt for the checkpoint that asked: refused, nothing rewritten.
    pub fn open(path: &Path, what: &'static str, keep: usize) -> Result<Self, LearnError> {
        let header = Self::header()?;
        let mut lines = vec![header.clone()];
        if keep > 0 {
            let text = std::fs::read_to_string(path).map_err(|e| LearnError::io(path, e))?;
            let mut old = text.lines();
            let old_header = old.next().unwrap_or_default();
            let rows: Vec<&str> = old.take(keep).collect();
            if old_header != header || rows.len() != keep {
                return Err(LearnError::Corrupt {
                    what,
                    path: path.to_path_buf(),
                    message: format!(
                        "has {} rows under header `{old_header}`; the checkpoint covers {keep} under `{header}`",
                        rows.len()
                    ),
                });
            }
            lines.extend(rows.into_iter().map(str::to_string));
        }
        let mut text = lines.join("\n");
        text.push('\n');
        crate::run::checkpoint::atomic_write(path, text.as_bytes())?;
        Ok(LogTable { path: path.to_path_buf(), what, row: PhantomData })
    }

    /// Appends `row` (one line, on disk when this returns).
    pub fn append(&self, row: &R) -> Result<(), LearnError> {
        let file =
            std::fs::OpenOptions::new().append(true).open(&self.path).map_err(|e| LearnError::io(&self.path, e))?;
        let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(file);
        w.serialize(row).map_err(|e| encode(self.what, &e))?;
        w.flush().map_err(|e| LearnError::io(&self.path, e))
    }

    /// Reads every row of `path` by the header's column names (a column the file lacks reads as
    /// its field's serde default; one it has beyond `R`'s fields is ignored).
    pub fn read(path: &Path, what: &'static str) -> Result<Vec<R>, LearnError> {
        let corrupt = |m: String| LearnError::Corrupt { what, path: path.to_path_buf(), message: m };
        let mut reader = csv::Reader::from_path(path).map_err(|e| match e.into_kind() {
            csv::ErrorKind::Io(io) => LearnError::io(path, io),
            other => corrupt(format!("{other:?}")),
        })?;
        reader.deserialize().map(|row| row.map_err(|e| corrupt(e.to_string()))).collect()
    }
}

fn encode(what: &'static str, e: &dyn std::fmt::Display) -> LearnError {
    LearnError::Encode { what, message: e.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Default, Clone, PartialEq, Serialize, Deserialize)]
    struct Row {
        step: u64,
        value: f32,
        #[serde(default)]
        added_later: f32,
    }

    fn row(i: u64) -> Row {
        Row { step: i, value: 0.1 * i as f32, added_later: if i == 2 { f32::NAN } else { 1.0 } }
    }

    #[test]
    fn rows_read_back_by_name_and_a_resume_keeps_what_the_checkpoint_covers() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("t.csv");
        let table = LogTable::<Row>::open(&path, "test log", 0).expect("open");
        for i in 1..=4 {
            table.append(&row(i)).expect("append");
        }
        let back = LogTable::<Row>::read(&path, "test log").expect("read");
        assert_eq!(back.len(), 4);
        assert_eq!((back[3].step, back[3].value), (4, 0.4));
        assert!(back[1].added_later.is_nan());
        // Resumed from a checkpoint that covers two rows: the rest go, appending continues.
        let table = LogTable::<Row>::open(&path, "test log", 2).expect("reopen");
        table.append(&row(9)).expect("append");
        let back = LogTable::<Row>::read(&path, "test log").expect("read");
        assert_eq!(back.iter().map(|r| r.step).collect::<Vec<_>>(), vec![1, 2, 9]);
        // More rows than the table has: refused, the table untouched.
        let before = std::fs::read(&path).expect("read bytes");
        assert!(LogTable::<Row>::open(&path, "test log", 7).is_err());
        assert_eq!(std::fs::read(&path).expect("read bytes"), before);
    }

    #[test]
    fn columns_are_found_by_name_in_any_order_and_a_missing_one_takes_its_default() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("t.csv");
        std::fs::write(&path, "value,extra,step\n2.5,x,7\nNaN,y,8\n").expect("write");
        let back = LogTable::<Row>::read(&path, "test log").expect("read");
        assert_eq!((back[0].step, back[0].value, back[0].added_later), (7, 2.5, 0.0));
        assert!(back[1].value.is_nan());
        std::fs::write(&path, "value,step\n2.5,seven\n").expect("write");
        let err = LogTable::<Row>::read(&path, "test log").expect_err("a bad field is refused");
        assert!(err.to_string().contains("test log"), "{err}");
    }
}
