//! Bounds on every size an input file can set, checked before anything of that size is allocated, so
//! that a typo (`duration_s = 1e9`, `count = 1000000000`) is an error that says what it would cost
//! instead of an allocation abort or a run that grows until it is killed.
//!
//! Each check returns the problem as the other validators do (`key = value is not valid: …`), with the
//! memory or the number of steps the value would need and the limit.

/// Shortest solver time step (s): a tenth of the 0.1 ms `f64` reference step of the accuracy tests.
pub const MIN_TIME_STEP_S: f64 = 1.0e-5;
/// Longest solver time step (s): 10 ms, five steps per period at 20 Hz, the top of the band the models
/// are fitted over; a coarser step cannot resolve the response.
pub const MAX_TIME_STEP_S: f64 = 1.0e-2;
/// Most solver steps of one variant: 2·10⁷ (5.6 h of seat motion at the default 1 ms step). Its
/// sampled seat motion alone (displacement, velocity and acceleration in `f64` per moving axis) takes
/// 480 MB at that length for one axis.
pub const MAX_STEPS_PER_VARIANT: f64 = 2.0e7;
/// Bytes of sampled seat motion per solver step and moving axis (three `f64`).
const MOTION_BYTES_PER_STEP_AXIS: f64 = 24.0;
/// Most subjects a population file may draw, and most points of a seat design: 10⁶.
/// The largest seat acceleration an excitation may reach (m/s²): 100 g. Ride vibration stays below
/// about 2 g and seat shock tests below 20–60 g for milliseconds; a record beyond 100 g is a unit
/// mistake (mm/s² read as m/s², a g record read as m/s² ×9.81 …), not a motion a seated person meets.
pub const MAX_SEAT_ACCEL_MPS2: f64 = 100.0 * 9.80665;
pub const MAX_SUBJECTS: usize = 1_000_000;
/// Most points of one seat design (grid, sample or sensitivity design): 10⁶.
pub const MAX_DESIGN_POINTS: usize = 1_000_000;
/// Most variants one sweep may expand to: 10⁷ (at about 1 kB of plan per variant, 10 GB; split a
/// larger study into several sweeps or shards).
pub const MAX_VARIANTS: usize = 10_000_000;

/// `key = h` must be a time step the solver can take: finite and in
/// [`MIN_TIME_STEP_S`]–[`MAX_TIME_STEP_S`].
pub fn check_time_step(key: &str, h: f64) -> Result<(), String> {
    if h.is_finite() && (MIN_TIME_STEP_S..=MAX_TIME_STEP_S).contains(&h) {
        Ok(())
    } else {
        Err(format!(
            "{key} = {h} is not valid: need {MIN_TIME_STEP_S} s ≤ time_step_s ≤ {MAX_TIME_STEP_S} s (the default is 0.001 s)"
        ))
    }
}

/// An excitation of `duration_s` in all (the value of `key` and whatever precedes it) stepped at `h`
/// (a valid step) must stay within [`MAX_STEPS_PER_VARIANT`].
pub fn check_duration(key: &str, duration_s: f64, h: f64) -> Result<(), String> {
    let steps = duration_s / h;
    if duration_s.is_finite() && steps <= MAX_STEPS_PER_VARIANT {
        return Ok(());
    }
    let megabytes = steps * MOTION_BYTES_PER_STEP_AXIS / 1e6;
    Err(format!(
        "{key}: {duration_s} s in all (with any settling, phase-in or transients) would take {steps:.1e} steps of {h} s per variant (about {megabytes:.1e} MB of sampled seat motion per axis); the limit is {MAX_STEPS_PER_VARIANT:.0e} steps per variant ({:.0} s at this step)",
        MAX_STEPS_PER_VARIANT * h
    ))
}

/// `key = count` of `what` must be at most `limit`; `bytes_each` (an estimate) sizes the message.
pub fn check_count(key: &str, count: f64, limit: usize, what: &str, bytes_each: f64) -> Result<(), String> {
    if count <= limit as f64 {
        return Ok(());
    }
    Err(format!(
        "{key} = {count:.0} {what} would need about {:.1e} MB before the first step; the limit is {limit} {what}",
        count * bytes_each / 1e6
    ))
}

/// The product of `factors` as `f64` (no overflow: a grid of 10¹⁰ points is counted, not built).
pub fn product(factors: impl IntoIterator<Item = usize>) -> f64 {
    factors.into_iter().map(|n| n as f64).product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_steps_outside_the_range_are_refused_by_key() {
        assert!(check_time_step("solver.time_step_s", 1e-3).is_ok());
        for h in [0.0, -1e-3, f64::NAN, f64::INFINITY, 1e-9, 1.0] {
            let e = check_time_step("solver.time_step_s", h).unwrap_err();
            assert!(e.starts_with(&format!("solver.time_step_s = {h} is not valid")), "{e}");
        }
    }

    #[test]
    fn a_long_duration_is_refused_with_what_it_would_cost() {
        assert!(check_duration("excitation.duration_s", 3600.0, 1e-3).is_ok());
        let e = check_duration("excitation.duration_s", 1e9, 1e-3).unwrap_err();
        // 10¹² steps of 24 bytes: 2.4·10⁷ MB.
        assert!(e.contains("1.0e12 steps") && e.contains("2.4e7 MB") && e.contains("20000 s"), "{e}");
        assert!(check_duration("excitation.duration_s", f64::INFINITY, 1e-3).is_err());
    }

    #[test]
    fn counts_are_compared_without_overflow() {
        assert_eq!(product([100_000, 100_000, 1_000_000]), 1e16);
        let e = check_count("sample.count", 1e9, MAX_SUBJECTS, "subjects", 200.0).unwrap_err();
        assert!(e.contains("1000000000 subjects") && e.contains("2.0e5 MB"), "{e}");
        assert!(check_count("sample.count", 1e6, MAX_SUBJECTS, "subjects", 200.0).is_ok());
    }
}
