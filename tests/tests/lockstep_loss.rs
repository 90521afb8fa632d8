//! Lockstep survives a lossy link: whole flights through a loopback proxy that drops, duplicates
//! and reorders 1 % and 10 % of the datagrams in both directions (seeded) give the truth log of
//! the lossless flight, byte for byte (issue 10, defect 1).

mod common;

use common::{assert_flew, first_difference, reproducible_flight};
use sitl_harness::LossSpec;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flights_through_1_and_10_percent_loss_equal_the_lossless_flight() {
    // Re-send an unanswered state after 20 ms (not 100): a lost datagram costs less wall time.
    let fast = ["--resend-ms", "20"];
    let clean = reproducible_flight(&fast, None, false).await;
    assert_flew(&clean.truth);
    for (p, seed) in [(0.01, 1), (0.10, 2)] {
        let lossy = reproducible_flight(&fast, Some(LossSpec::uniform(p, seed)), false).await;
        let [up, down] = lossy.proxy.unwrap();
        eprintln!(
            "loss {:.0} %: to plant (rx, dropped, duplicated, reordered) {up:?}, to autopilot {down:?}",
            p * 100.0
        );
        // The attack really happened, in both directions.
        for d in [up, down] {
            assert!(d[1] > 0 && d[2] > 0 && d[3] > 0, "{d:?}");
        }
        let diff = first_difference(&clean.truth, &lossy.truth);
        if diff.is_some() {
            let dir = std::env::temp_dir();
            std::fs::write(dir.join("lockstep-clean.csv"), &clean.truth).unwrap();
            std::fs::write(dir.join("lockstep-lossy.csv"), &lossy.truth).unwrap();
            eprintln!(
                "truth logs kept in {}/lockstep-{{clean,lossy}}.csv",
                dir.display()
            );
            eprintln!("texts: {:?}", lossy.texts);
        }
        assert_eq!(
            diff,
            None,
            "truth log at {} % loss differs from the lossless one",
            p * 100.0
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_paused_flight_is_bit_for_bit_reproducible() {
    let a = reproducible_flight(&[], None, false).await;
    let b = reproducible_flight(&[], None, false).await;
    assert_flew(&a.truth);
    assert_eq!(first_difference(&a.truth, &b.truth), None);
}
