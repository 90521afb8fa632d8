//! Sensor calibration (MAV_CMD_PREFLIGHT_CALIBRATION) told as PX4's commander tells it: the
//! `[cal]` STATUSTEXT protocol that QGroundControl and MAVSDK's calibration plugin parse
//! (PX4 `commander/calibration_messages.h`, `gyro_calibration.cpp`,
//! `accelerometer_calibration.cpp`, `mag_calibration.cpp`, `level_calibration.cpp`; MAVSDK
//! `calibration_statustext_parser.cpp`), paced in vehicle time. Pure: time is passed in.
//!
//! What SITL can do honestly: the sensors here are the plant's reported state (no simulated
//! IMU biases or magnetometer to fit yet), so a calibration measures nothing and changes no
//! parameter; it runs the protocol so clients can be exercised. The accelerometer and the
//! magnetometer need the vehicle on six sides in turn, which nobody can do to a simulated
//! vehicle: each side is taken as presented in PX4's order after a pause, and the texts say so
//! (`[cal] SITL: ... side simulated`, which the clients show as an instruction).

use crate::core::notice::{Notice, Severity};

/// The sensor being calibrated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// param1 = 1.
    Gyro,
    /// param2 = 1.
    Mag,
    /// param5 = 1.
    Accel,
    /// param5 = 2 (board level horizon).
    Level,
}

impl Sensor {
    /// PX4's name in the `[cal]` texts.
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Gyro => "gyro",
            Sensor::Mag => "mag",
            Sensor::Accel => "accel",
            Sensor::Level => "level",
        }
    }
}

/// Why a calibration did not start.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    /// PX4: TEMPORARILY_REJECTED while armed.
    #[error("calibration refused: vehicle armed")]
    Armed,
    /// PX4: TEMPORARILY_REJECTED while another calibration runs.
    #[error("calibration refused: {0} calibration in progress")]
    Busy(&'static str),
}

/// The six sides, in the order PX4 lists them as pending.
const SIDES: [&str; 6] = ["back", "front", "left", "right", "up", "down"];

/// Vehicle time per step of the scripts, s.
const GYRO_S: f64 = 2.0;
const SIDE_WAIT_S: f64 = 1.0;
const SIDE_SAMPLE_S: f64 = 1.5;

/// A running calibration: its texts, each due at a time after the start.
#[derive(Clone, Debug, PartialEq)]
struct Run {
    sensor: Sensor,
    script: Vec<(f64, String)>,
    next: usize,
    start_s: f64,
}

/// The calibration state: idle or one run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Calibration {
    run: Option<Run>,
}

fn progress_steps(script: &mut Vec<(f64, String)>, t0: f64, dur: f64, from: u32, to: u32) {
    for k in 1..=5u32 {
        let p = from + (to - from) * k / 5;
        script.push((t0 + dur * k as f64 / 5.0, format!("[cal] progress <{p}>")));
    }
}

fn script(sensor: Sensor) -> Vec<(f64, String)> {
    let name = sensor.name();
    let mut s = vec![(0.0, format!("[cal] calibration started: 2 {name}"))];
    match sensor {
        Sensor::Gyro | Sensor::Level => {
            s.push((0.0, "[cal] hold vehicle still".into()));
            progress_steps(&mut s, 0.0, GYRO_S, 0, 100);
        }
        Sensor::Accel | Sensor::Mag => {
            let mut t = 0.0;
            for (i, side) in SIDES.iter().enumerate() {
                let pending = SIDES[i..].join(" ");
                s.push((t, format!("[cal] pending: {pending}")));
                s.push((t, "[cal] hold vehicle still on a pending side".into()));
                t += SIDE_WAIT_S;
                s.push((t, format!("[cal] SITL: {side} side simulated")));
                s.push((t, format!("[cal] {side} orientation detected")));
                let (from, to) = (i as u32 * 100 / 6, (i as u32 + 1) * 100 / 6);
                if sensor == Sensor::Accel {
                    progress_steps(&mut s, t, SIDE_SAMPLE_S, from, to);
                } else {
                    for k in 1..=5u32 {
                        s.push((
                            t + SIDE_SAMPLE_S * k as f64 / 5.0,
                            format!(
                                "[cal] {side} side calibration: progress <{}>",
                                from + (to - from) * k / 5
                            ),
                        ));
                    }
                }
                t += SIDE_SAMPLE_S;
                s.push((
                    t,
                    format!("[cal] {side} side done, rotate to a different side"),
                ));
            }
        }
    }
    let end = s.last().map(|(t, _)| *t).unwrap_or(0.0);
    s.push((end, format!("[cal] calibration done: {name}")));
    s
}

impl Calibration {
    /// Start calibrating `sensor` at vehicle time `now_s` (`armed`: PX4 refuses).
    pub fn start(&mut self, sensor: Sensor, now_s: f64, armed: bool) -> Result<(), Refused> {
        if armed {
            return Err(Refused::Armed);
        }
        if let Some(r) = &self.run {
            return Err(Refused::Busy(r.sensor.name()));
        }
        self.run = Some(Run {
            sensor,
            script: script(sensor),
            next: 0,
            start_s: now_s,
        });
        Ok(())
    }

    /// The calibration running, if any.
    pub fn running(&self) -> Option<Sensor> {
        self.run.as_ref().map(|r| r.sensor)
    }

    /// Cancel (all parameters 0): the text PX4 sends, if one was running.
    pub fn cancel(&mut self) -> Option<Notice> {
        self.run
            .take()
            .map(|_| Notice::new(Severity::Info, "[cal] calibration cancelled"))
    }

    /// The texts due at vehicle time `now_s`, in order; the last one ends the run.
    pub fn step(&mut self, now_s: f64) -> Vec<Notice> {
        let Some(r) = &mut self.run else {
            return vec![];
        };
        let mut out = vec![];
        while let Some((t, text)) = r.script.get(r.next) {
            if now_s - r.start_s < *t - 1e-9 {
                break;
            }
            out.push(Notice::new(Severity::Info, text.clone()));
            r.next += 1;
        }
        if r.next >= r.script.len() {
            self.run = None;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_to_end(sensor: Sensor) -> (Vec<String>, f64) {
        let mut c = Calibration::default();
        c.start(sensor, 10.0, false).unwrap();
        let mut texts = vec![];
        let mut t = 10.0;
        while c.running().is_some() {
            texts.extend(c.step(t).into_iter().map(|n| n.text));
            t += 0.01;
            assert!(t < 100.0, "{sensor:?} never finished");
        }
        (texts, t - 10.0)
    }

    #[test]
    fn every_sensor_runs_the_px4_protocol_to_done_in_vehicle_time() {
        for sensor in [Sensor::Gyro, Sensor::Accel, Sensor::Mag, Sensor::Level] {
            let (texts, took_s) = run_to_end(sensor);
            let name = sensor.name();
            assert_eq!(texts[0], format!("[cal] calibration started: 2 {name}"));
            assert_eq!(
                texts.last().unwrap(),
                &format!("[cal] calibration done: {name}")
            );
            assert!(
                texts
                    .iter()
                    .all(|t| t.starts_with("[cal] ") && t.len() <= 50),
                "{texts:?}"
            );
            // Progress rises to 100 and never falls.
            let progress: Vec<u32> = texts
                .iter()
                .filter_map(|t| t.split('<').nth(1)?.strip_suffix('>')?.parse().ok())
                .collect();
            assert!(progress.windows(2).all(|w| w[0] <= w[1]), "{progress:?}");
            assert_eq!(progress.last(), Some(&100), "{sensor:?}");
            assert!(took_s > 1.0 && took_s < 30.0, "{sensor:?}: {took_s} s");
        }
        let (accel, _) = run_to_end(Sensor::Accel);
        for side in SIDES {
            assert!(accel.contains(&format!("[cal] {side} orientation detected")));
            assert!(accel.contains(&format!(
                "[cal] {side} side done, rotate to a different side"
            )));
        }
    }

    #[test]
    fn refused_while_armed_or_busy_and_cancel_ends_it() {
        let mut c = Calibration::default();
        assert_eq!(c.start(Sensor::Gyro, 0.0, true), Err(Refused::Armed));
        assert_eq!(c.cancel(), None);
        c.start(Sensor::Accel, 0.0, false).unwrap();
        assert_eq!(
            c.start(Sensor::Gyro, 0.5, false),
            Err(Refused::Busy("accel"))
        );
        assert_eq!(c.step(0.0).len(), 3);
        assert_eq!(c.cancel().unwrap().text, "[cal] calibration cancelled");
        assert!(c.step(5.0).is_empty());
        c.start(Sensor::Gyro, 6.0, false).unwrap();
    }
}
