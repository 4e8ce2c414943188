//! The tables of one batch: `variants`, `spectra` and the time histories, built from its variants and
//! their recordings (the metrics are `metrics_table`'s).

use super::spec::SweepPlan;
use super::variant::Variant;
use crate::excitation::BaseMotion;
use crate::metrics::streaming::SpectraStream;
use crate::output::parquet::{ColumnData, write_parquet};
use crate::solver::reduce::{initial_frame, stream_spectrum_channels};
use crate::solver::{INPUT_AXES, OutputLayout, Recording, VariantStatus};
use std::path::Path;

/// `variants.parquet` rows of a batch; `seat_variables` are the design and fixed seat variables of
/// the sweep (a column each, `seat_design_<name>`). The static forces are the first frame's, or, for
/// a run that brought no frames back, the first frame's evaluated here at the initial state on `base`.
pub fn write_variants(
    path: &Path,
    variants: &[Variant],
    recordings: &[Recording],
    seat_variables: &[String],
    (base, time_step_s): (&[BaseMotion<f64>], f64),
) -> anyhow::Result<()> {
    let s = |f: &dyn Fn(&Variant) -> String| ColumnData::Str(variants.iter().map(f).collect());
    let x = |f: &dyn Fn(&Variant) -> f64| ColumnData::F64(variants.iter().map(f).collect());
    // Per variant, its first frame's seat-pan and backrest forces.
    let statics: Vec<[f64; 2]> = variants
        .iter()
        .zip(recordings)
        .map(|(v, r)| {
            let frame = r.frames.first().cloned().or_else(|| initial_frame(&v.model, &v.initial, base, time_step_s));
            let layout = OutputLayout::new(&v.model);
            ["seat_pan.force_z_n", "backrest.force_x_n"]
                .map(|name| layout.index(name).zip(frame.as_ref()).map_or(f64::NAN, |(k, f)| f[k]))
        })
        .collect();
    let first = |k: usize| ColumnData::F64(statics.iter().map(|s| s[k]).collect());
    let mut columns: Vec<(String, ColumnData)> = vec![
        ("variant_id".into(), ColumnData::U64(variants.iter().map(|v| v.id).collect())),
        ("excitation_id".into(), ColumnData::U64(variants.iter().map(|v| v.key.excitation as u64).collect())),
        ("excitation".into(), s(&|v| v.excitation_label.clone())),
        ("design_point".into(), ColumnData::U64(variants.iter().map(|v| v.seat.index as u64).collect())),
        ("subject".into(), s(&|v| v.model.subject.label.clone())),
        ("sex".into(), s(&|v| v.model.subject.sex.label().to_string())),
        ("stature_m".into(), x(&|v| v.model.subject.stature_m)),
        ("mass_kg".into(), x(&|v| v.model.total_mass_kg())),
        ("sitting_height_m".into(), x(&|v| v.model.subject.sitting_height_m)),
        ("posture".into(), s(&|v| v.model.posture.name.clone())),
        ("back_support".into(), s(&|v| format!("{:?}", v.model.posture.back_support).to_lowercase())),
        ("seat_surface".into(), s(&|v| v.model.posture.surface.name().to_string())),
        ("feet".into(), s(&|v| v.model.posture.feet.name().to_string())),
        ("backrest_angle_deg".into(), x(&|v| v.model.posture.backrest_angle_deg)),
        ("features".into(), s(&|v| v.features.enabled().join(","))),
        ("feature_parameters_json".into(), s(&|v| serde_json::to_string(&v.features).unwrap_or_default())),
        ("dof_count".into(), ColumnData::U64(variants.iter().map(|v| v.model.dof_count() as u64).collect())),
        ("status".into(), ColumnData::Str(recordings.iter().map(|r| r.status.label().to_string()).collect())),
        (
            "failed_at_s".into(),
            ColumnData::OptF64(
                recordings
                    .iter()
                    .map(|r| match r.status {
                        VariantStatus::Unstable { time_s, .. } => Some(time_s),
                        VariantStatus::Ok => None,
                    })
                    .collect(),
            ),
        ),
        ("equilibrium_residual".into(), x(&|v| v.residual)),
        ("seat_pan_static_force_n".into(), first(0)),
        ("backrest_static_force_x_n".into(), first(1)),
    ];
    for name in seat_variables {
        let value = |v: &Variant| v.seat.values.iter().find(|(k, _)| k == name).map(|(_, x)| *x);
        columns.push((crate::model::seat::seat_column(name), ColumnData::OptF64(variants.iter().map(value).collect())));
    }
    write_parquet(path, columns)
}

/// What the solver reduces for `spectra.parquet` (`metrics::reduction`): every Welch bin of the
/// excitation's band that `output.spectra` keeps, for the kept sensors, input along the excitation's
/// dominant axis, over the record from the analysis window's start; none for an excitation without a
/// band.
pub fn spectra_stream(
    plan: &SweepPlan,
    excitation: &crate::excitation::Excitation,
    motion: &crate::excitation::SampledMotion,
) -> Option<SpectraStream> {
    let [f_lo, f_hi] = excitation.spectral_band_hz()?;
    let n = plan.welch_segment_len;
    let fs = 1.0 / (plan.time_step_s * plan.decimation as f64);
    let band: Vec<usize> = (0..=n / 2).filter(|&k| (f_lo..=f_hi).contains(&(k as f64 * fs / n as f64))).collect();
    let freqs: Vec<f64> = band.iter().map(|&k| k as f64 * fs / n as f64).collect();
    Some(SpectraStream {
        input_axis: motion.dominant_axis(),
        start_sample: motion.analysis_start / plan.decimation,
        segment_len: n,
        bins: plan.spectra.kept_bins(&freqs).into_iter().map(|j| band[j]).collect(),
        sensors: plan.spectra.sensors.clone(),
    })
}

/// `spectra.parquet` rows of a batch: the Welch H1 the solver reduced (`Recording::reduced`, for the
/// channels `stream` names) and the linearised model's response at the same bins.
pub fn write_spectra(
    path: &Path,
    plan: &SweepPlan,
    stream: Option<&SpectraStream>,
    variants: &[Variant],
    recordings: &[Recording],
) -> anyhow::Result<()> {
    let (mut vid, mut input_axis, mut sensor, mut quantity, mut output_axis, mut method) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut gain_unit = vec![];
    let keep = &plan.spectra;
    let fs = 1.0 / (plan.time_step_s * plan.decimation as f64);
    let (mut freq, mut gain, mut phase, mut coherence) = (vec![], vec![], vec![], vec![]);
    for (v, r) in variants.iter().zip(recordings) {
        let (Some(s), Some(reduced)) = (stream, r.reduced.as_ref().and_then(|x| x.spectra.as_ref())) else { continue };
        if r.status != VariantStatus::Ok || reduced.segments == 0 {
            continue;
        }
        let axis = s.input_axis;
        let channels = stream_spectrum_channels(&v.model, s);
        let freqs = reduced.freqs_hz(fs);
        let outputs: Vec<usize> = channels.iter().map(|c| c.channel).collect();
        let lin = v.linear.frequency_response(&freqs, axis, &outputs);
        for (k, ch) in channels.iter().enumerate() {
            for (j, &f) in freqs.iter().enumerate() {
                let jw = if ch.differentiate {
                    realfft::num_complex::Complex::new(0.0, std::f64::consts::TAU * f)
                } else {
                    realfft::num_complex::Complex::new(1.0, 0.0)
                };
                let estimates = [
                    ("welch_h1", reduced.h1(k, j) * jw, Some(reduced.coherence(k, j))),
                    ("linearised", lin[j][k] * jw, None),
                ];
                for (m, h, coh) in estimates.into_iter().filter(|(m, _, _)| keep.keeps_method(m)) {
                    vid.push(v.id);
                    input_axis.push(INPUT_AXES[axis].to_string());
                    sensor.push(ch.sensor.clone());
                    quantity.push(ch.quantity.to_string());
                    output_axis.push(ch.output_axis.to_string());
                    method.push(m.to_string());
                    gain_unit.push(ch.gain_unit(axis).to_string());
                    freq.push(f);
                    gain.push(h.norm());
                    phase.push(h.arg().to_degrees());
                    coherence.push(coh);
                }
            }
        }
    }
    write_parquet(
        path,
        vec![
            ("variant_id", ColumnData::U64(vid)),
            ("input_axis", ColumnData::Str(input_axis)),
            ("sensor", ColumnData::Str(sensor)),
            ("quantity", ColumnData::Str(quantity)),
            ("output_axis", ColumnData::Str(output_axis)),
            ("method", ColumnData::Str(method)),
            ("freq_hz", ColumnData::F64(freq)),
            ("gain", ColumnData::F64(gain)),
            ("gain_unit", ColumnData::Str(gain_unit)),
            ("phase_deg", ColumnData::F64(phase)),
            ("coherence", ColumnData::OptF64(coherence)),
        ],
    )
}

/// The time histories of the batch's `selected` variants (wide: a column per channel, the union over
/// the variants' layouts, null where a variant's model has no such channel).
pub fn write_timeseries(path: &Path, variants: &[&Variant], recordings: &[&Recording]) -> anyhow::Result<()> {
    let mut names: Vec<String> = Vec::new();
    for v in variants {
        for ch in OutputLayout::new(&v.model).channels {
            if !names.contains(&ch.name) {
                names.push(ch.name);
            }
        }
    }
    let mut vid = Vec::new();
    let mut time = Vec::new();
    let mut inputs: [Vec<f64>; 6] = Default::default();
    let mut channels: Vec<Vec<Option<f64>>> = vec![Vec::new(); names.len()];
    for (v, r) in variants.iter().zip(recordings) {
        let layout = OutputLayout::new(&v.model);
        let index: Vec<Option<usize>> = names.iter().map(|n| layout.index(n)).collect();
        for (n, (frame, u)) in r.frames.iter().zip(&r.input).enumerate() {
            vid.push(v.id);
            time.push(n as f64 * r.sample_interval_s);
            for k in 0..6 {
                inputs[k].push(u[k]);
            }
            for (k, i) in index.iter().enumerate() {
                channels[k].push(i.map(|i| frame[i]));
            }
        }
    }
    let input_names = [
        "seat.accel_x_mps2",
        "seat.accel_y_mps2",
        "seat.accel_z_mps2",
        "seat.ang_acc_roll_radps2",
        "seat.ang_acc_pitch_radps2",
        "seat.ang_acc_yaw_radps2",
    ];
    let mut cols: Vec<(&str, ColumnData)> =
        vec![("variant_id", ColumnData::U64(vid)), ("time_s", ColumnData::F64(time))];
    for (name, data) in input_names.iter().zip(inputs) {
        cols.push((name, ColumnData::F64(data)));
    }
    for (name, data) in names.iter().zip(channels) {
        cols.push((name.as_str(), ColumnData::OptF64(data)));
    }
    write_parquet(path, cols)
}

/// The columns of a `spectra.parquet` read back (for plots, studies and recordings).
pub struct SpectraColumns {
    pub variant_id: Vec<u64>,
    pub input_axis: Vec<String>,
    pub sensor: Vec<String>,
    pub quantity: Vec<String>,
    pub output_axis: Vec<String>,
    pub method: Vec<String>,
    pub freq_hz: Vec<Option<f64>>,
    pub gain: Vec<Option<f64>>,
}

impl SpectraColumns {
    /// The columns `from_frame` reads.
    pub const NAMES: [&'static str; 8] =
        ["variant_id", "input_axis", "sensor", "quantity", "output_axis", "method", "freq_hz", "gain"];

    /// Calls `f` on the rows of `path` (a spectra.parquet) slice by slice, keeping memory bounded.
    pub fn scan(path: &Path, f: &mut dyn FnMut(&SpectraColumns) -> anyhow::Result<()>) -> anyhow::Result<()> {
        crate::output::parquet::for_each_slice(path, Some(&Self::NAMES), &mut |df| f(&SpectraColumns::from_frame(df)?))
    }

    pub fn from_frame(df: &polars::prelude::DataFrame) -> anyhow::Result<SpectraColumns> {
        use crate::output::parquet::{column_f64, column_str, column_u64};
        Ok(SpectraColumns {
            variant_id: column_u64(df, "variant_id")?,
            input_axis: column_str(df, "input_axis")?,
            sensor: column_str(df, "sensor")?,
            quantity: column_str(df, "quantity")?,
            output_axis: column_str(df, "output_axis")?,
            method: column_str(df, "method")?,
            freq_hz: column_f64(df, "freq_hz")?,
            gain: column_f64(df, "gain")?,
        })
    }

    pub fn len(&self) -> usize {
        self.variant_id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.variant_id.is_empty()
    }

    /// Whether row `i` is the head's acceleration along the input axis (its transmissibility).
    pub fn is_head_transmissibility(&self, i: usize) -> bool {
        self.sensor[i] == "head" && self.quantity[i] == "accel" && self.output_axis[i] == self.input_axis[i]
    }
}
