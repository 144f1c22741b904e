//! Multi-rate scheduling: decides on which 240 Hz calls an outer loop runs, from the simulated time
//! alone (deterministic, like gym-pybullet-drones' `ctrl_every_n_steps`).

/// Tolerance on "the period has elapsed", s (well below one plant step).
const TIME_EPS: f64 = 1e-9;

/// Runs a loop every `period` seconds of simulated time; the first call after a reset runs it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Schedule {
    period: f64,
    next: Option<f64>,
}

impl Schedule {
    /// A schedule with period `period`, s.
    pub(crate) fn new(period: f64) -> Self {
        Self { period, next: None }
    }

    /// Forget the last run: the next call runs the loop.
    pub(crate) fn reset(&mut self) {
        self.next = None;
    }

    /// True when the loop is due at time `t` (s); advances the schedule.
    pub(crate) fn due(&mut self, t: f64) -> bool {
        match self.next {
            // Time went backwards (a new episode without reset): start over.
            Some(next) if next - t > self.period + TIME_EPS => {
                self.next = Some(t + self.period);
                true
            }
            Some(next) if t + TIME_EPS < next => false,
            Some(next) => {
                // Accumulate to avoid drift; resynchronise if the caller skipped periods.
                let n = next + self.period;
                self.next = Some(if n <= t + TIME_EPS {
                    t + self.period
                } else {
                    n
                });
                true
            }
            None => {
                self.next = Some(t + self.period);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_every_fifth_plant_step() {
        let mut s = Schedule::new(1.0 / 48.0);
        let runs: Vec<usize> = (0..20).filter(|&i| s.due(i as f64 / 240.0)).collect();
        assert_eq!(runs, vec![0, 5, 10, 15]);
    }
}
