//! The truth log: one CSV row per control period with the exact (noise-free) state, so tests
//! judge a flight by what happened, not by what the autopilot believes.

use crate::disturbance::Disturbances;
use quad_model::{Input4, State12};
use std::collections::HashMap;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// The CSV header, in column order.
pub const HEADER: &str = "t_s,wx,wy,wz,roll,pitch,yaw,vx,vy,vz,x,y,z,u1,u2,u3,u4,\
extra_mass_kg,rotor_bias,wind_e_n,wind_n_n,wind_u_n,landed";

/// Buffered CSV writer; call [`TruthLog::flush`] before exit.
pub struct TruthLog<W: Write = BufWriter<File>> {
    out: W,
}

impl TruthLog {
    /// Create (truncate) the file at `path` and write the header.
    pub fn create(path: &Path) -> io::Result<Self> {
        TruthLog::new(BufWriter::with_capacity(1 << 16, File::create(path)?))
    }
}

impl<W: Write> TruthLog<W> {
    /// Wrap any writer and write the header.
    pub fn new(mut out: W) -> io::Result<Self> {
        writeln!(out, "{HEADER}")?;
        Ok(Self { out })
    }

    /// One row: state at `t_s`, the input applied from `t_s` on, the disturbances in effect.
    pub fn row(
        &mut self,
        t_s: f64,
        x: &State12,
        u: &Input4,
        d: &Disturbances,
        landed: bool,
    ) -> io::Result<()> {
        // `{}` prints the shortest representation that parses back to the same f64: lossless.
        write!(self.out, "{t_s}")?;
        for v in x.iter().chain(u.iter()) {
            write!(self.out, ",{v}")?;
        }
        let w = d.wind_enu_n;
        writeln!(
            self.out,
            ",{},{},{},{},{},{}",
            d.extra_mass_kg,
            d.rotor_bias,
            w[0],
            w[1],
            w[2],
            u8::from(landed)
        )
    }

    /// Push buffered rows to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The inner writer (tests).
    pub fn into_inner(self) -> W {
        self.out
    }
}

// ---- Reading a truth log back (tests, the demo's summary, plots) ----

/// One row of the truth log, only the columns the summary needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSample {
    /// Simulated time, s.
    pub t_s: f64,
    /// Position, local ENU, m.
    pub pos_enu_m: [f64; 3],
    /// Roll and pitch (model convention), rad.
    pub roll_pitch_rad: [f64; 2],
    /// Rotor commands.
    pub u: [f64; 4],
    /// True extra mass on board, kg.
    pub extra_mass_kg: f64,
    /// On the ground.
    pub landed: bool,
}

/// A sample's horizontal position: the cross-track, corner-miss and closest-approach measures
/// of [`quad_model::path`] work on a truth log directly.
impl quad_model::path::Xy for TruthSample {
    fn xy(&self) -> [f64; 2] {
        [self.pos_enu_m[0], self.pos_enu_m[1]]
    }
}

/// Why a truth log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    /// File system error.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A column is missing or a value does not parse.
    #[error("truth log line {line}: {what}")]
    Format {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        what: String,
    },
}

/// Parse a truth log from CSV text.
pub fn parse(text: &str) -> Result<Vec<TruthSample>, TruthError> {
    let mut lines = text.lines();
    let header = lines.next().ok_or(TruthError::Format {
        line: 1,
        what: "empty file".into(),
    })?;
    let col: HashMap<&str, usize> = header
        .split(',')
        .enumerate()
        .map(|(i, n)| (n.trim(), i))
        .collect();
    let names = [
        "t_s",
        "x",
        "y",
        "z",
        "roll",
        "pitch",
        "u1",
        "u2",
        "u3",
        "u4",
        "extra_mass_kg",
        "landed",
    ];
    let mut idx = [0usize; 12];
    for (k, n) in names.iter().enumerate() {
        idx[k] = *col.get(n).ok_or(TruthError::Format {
            line: 1,
            what: format!("no column {n}"),
        })?;
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let get = |k: usize| -> Result<f64, TruthError> {
            let s = f.get(idx[k]).ok_or(TruthError::Format {
                line: i + 2,
                what: "short row".into(),
            })?;
            match s.trim() {
                "true" => Ok(1.0),
                "false" => Ok(0.0),
                v => v.parse().map_err(|_| TruthError::Format {
                    line: i + 2,
                    what: format!("bad number {v:?}"),
                }),
            }
        };
        out.push(TruthSample {
            t_s: get(0)?,
            pos_enu_m: [get(1)?, get(2)?, get(3)?],
            roll_pitch_rad: [get(4)?, get(5)?],
            u: [get(6)?, get(7)?, get(8)?, get(9)?],
            extra_mass_kg: get(10)?,
            landed: get(11)? != 0.0,
        });
    }
    Ok(out)
}

/// Read and parse a truth log file.
pub fn read(path: &Path) -> Result<Vec<TruthSample>, TruthError> {
    let text = std::fs::read_to_string(path).map_err(|source| TruthError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse(&text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_one_value_per_header_column_and_round_trip() {
        let mut log = TruthLog::new(Vec::new()).unwrap();
        let x = State12::from_fn(|i, _| 0.1 * i as f64 + 1e-17);
        log.row(
            0.01,
            &x,
            &Input4::repeat(0.7),
            &Disturbances::default(),
            true,
        )
        .unwrap();
        let text = String::from_utf8(log.into_inner()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        let cols = HEADER.split(',').count();
        let values: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(values.len(), cols);
        assert_eq!(values[3].parse::<f64>().unwrap(), x[2]);
        assert_eq!(values[cols - 1], "1");
    }
}

#[cfg(test)]
mod read_tests {
    use super::*;

    #[test]
    fn parses_named_columns_in_any_order() {
        let text = "t_s,landed,x,y,z,roll,pitch,u1,u2,u3,u4,extra_mass_kg\n0.01,1,0,0,0,0,0,0,0,0,0,0\n0.02,0,1,2,3,0.1,0.2,0.7,0.7,0.7,0.7,1.1\n";
        let s = parse(text).unwrap();
        assert_eq!(s.len(), 2);
        assert!(s[0].landed && !s[1].landed);
        assert_eq!(s[1].pos_enu_m, [1.0, 2.0, 3.0]);
        assert_eq!(s[1].extra_mass_kg, 1.1);
    }

    #[test]
    fn refuses_missing_columns_and_bad_numbers() {
        assert!(parse("t_s,x\n1,2\n").is_err());
        let text =
            "t_s,landed,x,y,z,roll,pitch,u1,u2,u3,u4,extra_mass_kg\n0.01,1,zz,0,0,0,0,0,0,0,0,0\n";
        assert!(matches!(
            parse(text),
            Err(TruthError::Format { line: 2, .. })
        ));
    }
}
