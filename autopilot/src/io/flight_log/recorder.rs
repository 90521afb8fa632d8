//! One flight's ULog content, pure: the definitions at start (info, every parameter, the
//! formats), then samples of each topic on its vehicle-time interval, STATUSTEXTs as logged
//! messages and parameter changes. Time stamps are vehicle time only, so a flight in lockstep
//! gives the same bytes every run. The shell drains the bytes and writes them ([`super::file`]).

use super::topics::TOPICS;
use crate::core::notice::{Notice, Severity};
use crate::io::autopilot_version::FLIGHT_SW_VERSION;
use crate::io::telemetry::Snapshot;
use crate::params::{ParamKind, ParamTable};
use crate::ulog::{Encoder, Level};

/// A sync marker about every second of vehicle time.
const SYNC_INTERVAL_US: u64 = 1_000_000;

/// The log of one flight while it is written.
#[derive(Debug)]
pub struct Recorder {
    enc: Encoder,
    /// Vehicle time of each topic's next sample, µs.
    next_us: Vec<u64>,
    next_sync_us: u64,
    /// The parameter values last logged (DEFS order), to log changes only.
    params: Vec<f64>,
    params_gen: u64,
    /// (armed, PX4 mode) of the last sample: a change logs vehicle_status at once.
    last_state: Option<(bool, (u8, u8))>,
}

/// Linux kernel level of a severity (0 emergency .. 7 debug), as PX4's logger writes it.
fn level(s: Severity) -> Level {
    Level(match s {
        Severity::Emergency => 0,
        Severity::Alert => 1,
        Severity::Critical => 2,
        Severity::Error => 3,
        Severity::Warning => 4,
        Severity::Notice => 5,
        Severity::Info => 6,
        Severity::Debug => 7,
    })
}

impl Recorder {
    /// Start at vehicle time `t_us`: the header and the definitions; `sysid` names the vehicle.
    pub fn start(t_us: u64, params: &ParamTable, sysid: u8) -> Self {
        let mut enc = Encoder::new(t_us);
        // What Flight Review shows in its header table.
        enc.info_str("sys_name", "mpc-sitl");
        enc.info_str("ver_hw", "SITL");
        enc.info_str("ver_sw", env!("CARGO_PKG_VERSION"));
        enc.info_u32("ver_sw_release", FLIGHT_SW_VERSION);
        enc.info_str("sys_os_name", "mpc-sitl autopilot (Rust)");
        enc.info_str("sys_uuid", &format!("mpc-sitl-sys{sysid}"));
        enc.info_str("sys_mcu", "SITL");
        let values: Vec<f64> = (0..params.len()).map(|i| params.value(i)).collect();
        for i in 0..params.len() {
            log_param(&mut enc, params, i);
        }
        for t in TOPICS {
            enc.format(&t.format);
        }
        for t in TOPICS {
            enc.subscribe(&t.format);
        }
        Recorder {
            enc,
            next_us: vec![t_us; TOPICS.len()],
            next_sync_us: t_us,
            params: values,
            params_gen: params.generation(),
            last_state: None,
        }
    }

    /// Log each topic that is due at the snapshot's vehicle time.
    pub fn sample(&mut self, s: &Snapshot) {
        let t = s.time_usec;
        let state = Some((s.armed, s.mode.px4_mode()));
        if state != self.last_state {
            self.last_state = state;
            if let Some(i) = TOPICS
                .iter()
                .position(|t| t.format.name == "vehicle_status")
            {
                self.next_us[i] = t;
            }
        }
        for (i, topic) in TOPICS.iter().enumerate() {
            if t < self.next_us[i] {
                continue;
            }
            // Keep the grid (no drift) but never queue a burst after a pause.
            self.next_us[i] = (self.next_us[i] + topic.interval_us).max(t + 1);
            if let Some(r) = (topic.sample)(s) {
                // The sizes are checked by the topics' test; a mismatch would only lose a sample.
                let _ = self.enc.data(i as u16, &r);
            }
        }
        if t >= self.next_sync_us {
            self.next_sync_us = t + SYNC_INTERVAL_US;
            self.enc.sync();
        }
    }

    /// A STATUSTEXT, as a logged message at vehicle time `t_us`.
    pub fn text(&mut self, t_us: u64, n: &Notice) {
        self.enc.logging(level(n.severity), t_us, &n.text);
    }

    /// Log the parameters that changed since the last call (the table's generation tells).
    pub fn params(&mut self, p: &ParamTable) {
        if p.generation() == self.params_gen {
            return;
        }
        self.params_gen = p.generation();
        for i in 0..p.len().min(self.params.len()) {
            let v = p.value(i);
            if v.to_bits() != self.params[i].to_bits() {
                self.params[i] = v;
                log_param(&mut self.enc, p, i);
            }
        }
    }

    /// The bytes produced since the last call.
    pub fn take(&mut self) -> Vec<u8> {
        self.enc.take()
    }

    /// Bytes waiting.
    pub fn pending(&self) -> usize {
        self.enc.pending()
    }
}

fn log_param(enc: &mut Encoder, p: &ParamTable, i: usize) {
    let Some((def, v)) = p.at(i) else { return };
    match def.kind {
        ParamKind::Real => enc.param_f32(def.name, v as f32),
        ParamKind::Int => enc.param_i32(def.name, v as i32),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::telemetry::Snapshot;
    use crate::io::testing;

    fn count(b: &[u8], ty: u8) -> usize {
        let mut i = 16;
        let mut n = 0;
        while i < b.len() {
            let len = u16::from_le_bytes([b[i], b[i + 1]]) as usize;
            n += (b[i + 2] == ty) as usize;
            i += 3 + len;
        }
        n
    }

    #[test]
    fn definitions_then_samples_on_their_interval_texts_and_changed_parameters() {
        let mut v = testing::vehicle();
        let mut rec = Recorder::start(1_000_000, &v.params, 1);
        let defs = rec.take();
        assert_eq!(count(&defs, b'P'), v.params.len());
        assert_eq!(count(&defs, b'F'), TOPICS.len());
        assert_eq!(count(&defs, b'A'), TOPICS.len());
        let mut s = Snapshot::example(v.estimate().copied());
        let mut data = vec![0u8; 16];
        // One second at the plant's 100 Hz: 50 Hz topics log 50 samples, 1 Hz ones 1.
        for k in 0..100 {
            s.time_usec = 1_000_000 + k * 10_000;
            rec.sample(&s);
        }
        rec.text(1_500_000, &Notice::new(Severity::Warning, "hello"));
        v.params.set("MPC_XY_CRUISE", 1.5, false).unwrap();
        rec.params(&v.params);
        rec.params(&v.params); // no change: nothing more
        data.extend(rec.take());
        let pos = count(&data, b'D');
        // 7 topics at 50 Hz with an estimate (setpoint: disarmed, none), 2 at 5 Hz, 1 at 10 Hz,
        // 1 at 1 Hz.
        assert_eq!(pos, 6 * 50 + 2 * 5 + 10 + 1);
        assert_eq!(count(&data, b'L'), 1);
        assert_eq!(count(&data, b'P'), 1);
        assert_eq!(count(&data, b'S'), 1);
    }

    #[test]
    fn the_same_flight_gives_the_same_bytes() {
        let run = || {
            let v = testing::vehicle();
            let mut rec = Recorder::start(0, &v.params, 1);
            let mut s = Snapshot::example(v.estimate().copied());
            for k in 0..50 {
                s.time_usec = k * 10_000;
                rec.sample(&s);
            }
            rec.take()
        };
        assert_eq!(run(), run());
    }
}
