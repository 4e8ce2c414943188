//! Where two tied candidates' predictions differ most: each fitted model's linearised responses under
//! every translational input axis in every posture of the diagnosis, compared channel by channel over
//! 0.5–20 Hz. The answer names the experiment that would tell them apart.

use super::fit::ModelFit;
use crate::calibrate::evaluate::build;
use crate::solver::channels::spectrum_channels;
use crate::solver::{INPUT_AXES, linearise};

/// Sensors compared (the occupant's body and the seat pan's apparent mass).
const COMPARED: [&str; 4] = ["head", "chest", "pelvis", "seat_pan"];

/// Input axes in words.
pub fn axis_words(axis: usize) -> &'static str {
    ["fore-aft", "lateral", "vertical", "roll", "pitch", "yaw"][axis.min(5)]
}

/// A sentence naming the input, posture, channel and frequency where `a` and `b` differ most.
pub fn separating_condition(
    plan: &crate::calibrate::spec::CalibrationPlan,
    (name_a, a): (&str, &ModelFit),
    (name_b, b): (&str, &ModelFit),
) -> String {
    let freqs: Vec<f64> = (0..30).map(|i| 0.5 * 40f64.powf(i as f64 / 29.0)).collect();
    let mut best: Option<(f64, String)> = None;
    let mut postures: Vec<usize> = Vec::new();
    for (i, c) in plan.conditions.iter().enumerate() {
        if !postures.iter().any(|&k| plan.conditions[k].posture.name == c.posture.name) {
            postures.push(i);
        }
    }
    for &ci in &postures {
        let (Ok((ma, sa)), Ok((mb, sb))) = (
            build(&a.plan.conditions[ci], &a.values_of_parameters()),
            build(&b.plan.conditions[ci], &b.values_of_parameters()),
        ) else {
            continue;
        };
        let (la, lb) = (linearise(&ma, &sa), linearise(&mb, &sb));
        for (axis, axis_name) in INPUT_AXES.iter().enumerate().take(3) {
            let ca = spectrum_channels(&ma, axis);
            let cb = spectrum_channels(&mb, axis);
            for x in ca.iter().filter(|c| COMPARED.contains(&c.sensor.as_str()) && c.quantity != "ang_accel") {
                let Some(y) = cb
                    .iter()
                    .find(|y| y.sensor == x.sensor && y.quantity == x.quantity && y.output_axis == x.output_axis)
                else {
                    continue;
                };
                let ha = la.frequency_response(&freqs, axis, &[x.channel]);
                let hb = lb.frequency_response(&freqs, axis, &[y.channel]);
                for (k, f) in freqs.iter().enumerate() {
                    let (ga, gb) = (ha[k][0].norm(), hb[k][0].norm());
                    // Only responses of some size: a tenth of a unit gain (or 1 kg).
                    if ga.max(gb) < 0.1 {
                        continue;
                    }
                    let d = (ga / gb.max(1e-12)).ln().abs();
                    if best.as_ref().is_none_or(|(b, _)| d > *b) {
                        best = Some((
                            d,
                            format!(
                                "{} input ({}) in posture {}: {} {} {} at {:.1} Hz, where {} predicts {:.0} % {} than {}",
                                axis_words(axis),
                                axis_name,
                                plan.conditions[ci].posture.name,
                                x.sensor,
                                x.quantity,
                                x.output_axis,
                                f,
                                name_a,
                                100.0 * ((ga / gb.max(1e-12)) - 1.0).abs(),
                                if ga > gb { "more" } else { "less" },
                                name_b
                            ),
                        ));
                    }
                }
            }
        }
    }
    best.map_or_else(|| "no condition separates them in the linearised responses".into(), |(_, s)| s)
}
