//! The truth log: one CSV row per control period with the exact (noise-free) state, so tests
//! judge a flight by what happened, not by what the autopilot believes.

use crate::disturbance::Disturbances;
use quad_model::{Input4, State12};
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
