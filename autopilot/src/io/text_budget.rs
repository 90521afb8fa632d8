//! A budget for the STATUSTEXTs that answer ground-station traffic (refusals of commands,
//! parameters, mission items): a burst of [`BURST`] texts, refilled at [`RATE_HZ`] per wall
//! second. A garbage storm then costs the real ground stations a few texts a second instead of
//! one per frame (PX4 likewise drops log texts once its small queue is full). What was held back
//! is counted and reported in one text when the budget allows again. Vehicle events (armed, home
//! set, mission progress) do not go through here. Pure: wall time is passed in.

use crate::core::time::WallTime;

/// Texts that may go out at once.
pub const BURST: f64 = 20.0;
/// Texts per wall second after a burst.
pub const RATE_HZ: f64 = 10.0;

/// The budget's state.
#[derive(Clone, Debug)]
pub struct TextBudget {
    tokens: f64,
    last: Option<WallTime>,
    suppressed: u64,
}

impl Default for TextBudget {
    fn default() -> Self {
        Self {
            tokens: BURST,
            last: None,
            suppressed: 0,
        }
    }
}

/// The verdict on one text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Send it; `held_back` texts were suppressed since the last one that went out (say so).
    Send {
        /// Texts suppressed before this one.
        held_back: u64,
    },
    /// Over budget: drop it (counted).
    Drop,
}

impl TextBudget {
    /// May a text go out at wall time `now`?
    pub fn admit(&mut self, now: WallTime) -> Verdict {
        let dt = self.last.map_or(0.0, |l| now.since(l).max(0.0));
        self.last = Some(now);
        self.tokens = (self.tokens + dt * RATE_HZ).min(BURST);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            let held_back = std::mem::take(&mut self.suppressed);
            Verdict::Send { held_back }
        } else {
            self.suppressed += 1;
            Verdict::Drop
        }
    }

    /// Texts suppressed and not yet reported.
    pub fn suppressed(&self) -> u64 {
        self.suppressed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_then_the_rate_and_a_count_of_what_was_held_back() {
        let mut b = TextBudget::default();
        let sent = (0..100)
            .filter(|_| matches!(b.admit(WallTime::ZERO), Verdict::Send { .. }))
            .count();
        assert_eq!(sent, BURST as usize);
        let held = 100 - BURST as u64;
        assert_eq!(b.suppressed(), held);
        // One second later: RATE_HZ more, the first of them reports what was held back.
        assert_eq!(
            b.admit(WallTime::from_s(1.0)),
            Verdict::Send { held_back: held }
        );
        let more = (0..100)
            .filter(|_| matches!(b.admit(WallTime::from_s(1.0)), Verdict::Send { .. }))
            .count();
        assert_eq!(more + 1, RATE_HZ as usize);
        // A quiet ground station never notices the budget.
        let mut q = TextBudget::default();
        for k in 0..1000 {
            assert_eq!(
                q.admit(WallTime::from_s(k as f64 * 0.5)),
                Verdict::Send { held_back: 0 }
            );
        }
    }
}
