//! The plant's truth log: CSV with a header (see `docs/plant.md`).

use std::collections::HashMap;
use std::path::Path;

/// The log, column-wise.
#[derive(Clone, Debug, Default)]
pub struct TruthLog {
    cols: HashMap<String, Vec<f64>>,
    /// Number of rows.
    pub len: usize,
}

impl TruthLog {
    /// Read a CSV file.
    pub fn read(path: &Path) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut cols: HashMap<String, Vec<f64>> =
            header.iter().map(|h| (h.clone(), vec![])).collect();
        let mut len = 0;
        for l in lines {
            let vals: Vec<f64> = l
                .split(',')
                .map(|v| v.trim().parse().unwrap_or(f64::NAN))
                .collect();
            if vals.len() != header.len() {
                continue;
            }
            for (h, v) in header.iter().zip(vals) {
                if let Some(c) = cols.get_mut(h) {
                    c.push(v);
                }
            }
            len += 1;
        }
        Ok(Self { cols, len })
    }

    /// A column (empty if absent).
    pub fn col(&self, name: &str) -> &[f64] {
        self.cols.get(name).map(|v| v.as_slice()).unwrap_or(&[])
    }
}
