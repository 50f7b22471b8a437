//! Benchmark suite (issue 6): steps per second, Newton iterations and factorisations per step.
