//! Real time is lockstep paced by the wall clock (issue 10, defect 4): at x1, x10 and x50, with
//! and without two busy CPU hogs, a flight started paused gives the lockstep flight's truth log
//! (the pause makes every command land at vehicle time 0; the pace only decides when periods run).

mod common;

use common::{assert_flew, first_difference, flight_of, reproducible_flight, FLIGHT_S};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Two threads spinning until dropped (or 120 s at most, whatever happens to the test).
struct Hogs(Arc<AtomicBool>);

impl Hogs {
    fn start() -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        for _ in 0..2 {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let end = Instant::now() + Duration::from_secs(120);
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) && Instant::now() < end {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            });
        }
        Self(stop)
    }
}

impl Drop for Hogs {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Rows of `a` and `b` agree up to the shorter one's last row (whose input is the one in effect
/// at the cut, not the next answer).
fn same_prefix(a: &str, b: &str) -> Option<(usize, String, String)> {
    let n = a.lines().count().min(b.lines().count()) - 1;
    let cut = |s: &str| s.lines().take(n).collect::<Vec<_>>().join("\n");
    first_difference(&cut(a), &cut(b))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn paced_flights_at_x1_x10_x50_with_and_without_load_equal_the_lockstep_flight() {
    let lockstep = reproducible_flight(&[], None, false).await;
    assert_flew(&lockstep.truth);
    // A generous hold timeout: a loaded machine may stall the autopilot for a while, and only a
    // dead one may cut the rotors.
    for speed in ["50", "10", "1"] {
        for loaded in [false, true] {
            let hogs = loaded.then(Hogs::start);
            let args = ["--realtime", "--speed", speed, "--hold-timeout-s", "3"];
            // x1 runs in real time: a takeoff and the start of the goto are enough.
            let duration = if speed == "1" { 6.0 } else { FLIGHT_S };
            let paced = flight_of(duration, &args, None, false).await;
            drop(hogs);
            let rtf: Vec<&String> = paced
                .texts
                .iter()
                .filter(|t| t.contains("rotors cut"))
                .collect();
            assert!(rtf.is_empty(), "x{speed} loaded={loaded}: {rtf:?}");
            eprintln!(
                "x{speed}, hogs {loaded}: {} rows",
                paced.truth.lines().count() - 1
            );
            assert_eq!(
                same_prefix(&lockstep.truth, &paced.truth),
                None,
                "x{speed} (hogs: {loaded}) differs from lockstep"
            );
        }
    }
}
