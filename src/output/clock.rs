//! A wall clock read only every so many steps: the progress bar and log lines need the time
//! a few times a second, and one `clock_gettime` a step was 1.5 % of a four-tether sail's run.

use std::time::Instant;

/// Reads the clock once in `every` calls, `every` adjusted so that reads come about once a
/// millisecond whatever the step rate (a slow step reads it every time).
pub struct SparseClock {
    every: u32,
    count: u32,
    last: Instant,
}

const AIM: std::time::Duration = std::time::Duration::from_millis(1);
const MOST: u32 = 4096;

impl SparseClock {
    pub fn new() -> Self {
        Self {
            every: 1,
            count: 0,
            last: Instant::now(),
        }
    }

    /// The time now if this call reads the clock.
    pub fn tick(&mut self) -> Option<Instant> {
        self.count += 1;
        if self.count < self.every {
            return None;
        }
        self.count = 0;
        let now = Instant::now();
        let since = now.duration_since(self.last);
        if since < AIM {
            self.every = (2 * self.every).min(MOST);
        } else if since > 4 * AIM {
            self.every = (self.every / 2).max(1);
        }
        self.last = now;
        Some(now)
    }
}

impl Default for SparseClock {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_calls_read_the_clock_ever_more_rarely_and_slow_ones_every_time() {
        let mut c = SparseClock::new();
        let reads = (0..100_000).filter(|_| c.tick().is_some()).count();
        assert!(reads < 10_000, "{reads} reads in 100,000 fast calls");
        let mut c = SparseClock::new();
        for _ in 0..5 {
            std::thread::sleep(std::time::Duration::from_millis(5));
            assert!(c.tick().is_some());
        }
    }
}
