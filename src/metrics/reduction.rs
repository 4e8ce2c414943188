//! Reductions of a recording that need no frames kept: Welch spectra as segment-wise single-bin DFT
//! sums at the reported bins, and running moments of a signal (mean, dynamic r.m.s., minimum,
//! trapezoidal integral). These are the definitions the stepping kernel mirrors in f32
//! (`kernels/step.wgsl`, `reduce_spectra` and `reduce_moments`; the slot layouts below are generated
//! into it), and the CPU reduces its frames through the same code, so both backends fill
//! `spectra.parquet` and `metrics.parquet` the same way.
//!
//! The spectra are scipy's Welch estimate (`metrics::spectral::WelchConfig::scipy`: periodic Hann,
//! 50 % overlap, segment mean removed) evaluated at chosen bins only: segment s's DFT at bin k is
//! X_s(k) = Σ_m w(m) x(s·hop + m) e^{−2πikm/N} − x̄_s W(k), with W(k) the window's own DFT (the mean
//! removal, non-zero only at k = 0, ±1 for Hann), and H1 = Σ_s X̄_s Y_s / Σ_s |X_s|², coherence
//! |Σ X̄ Y|² / (Σ|X|² Σ|Y|²): Welch's scale factors cancel in both.

use realfft::num_complex::Complex;
use std::f64::consts::TAU;

/// Most samples in one Welch segment the kernel handles: bin × sample products stay below 2³¹ in u32.
pub const MAX_SEGMENT_LEN: usize = 65_536;

/// The segments of a Welch estimate over a record of `samples`: scipy's default cut (overlap N/2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SegmentGrid {
    pub segment_len: usize,
    pub hop: usize,
    pub segments: usize,
}

impl SegmentGrid {
    /// Segments of `segment_len` samples with 50 % overlap over `samples`; `None` when the record is
    /// shorter than one segment (or the segment is too long for the kernel).
    pub fn welch(segment_len: usize, samples: usize) -> Option<SegmentGrid> {
        if segment_len < 2 || segment_len > samples || segment_len > MAX_SEGMENT_LEN {
            return None;
        }
        let hop = segment_len - segment_len / 2;
        Some(SegmentGrid { segment_len, hop, segments: (samples - segment_len) / hop + 1 })
    }

    /// Segments open at any one sample: the slots a running estimate keeps.
    pub fn active(&self) -> usize {
        self.segment_len.div_ceil(self.hop)
    }

    /// Samples the segments cover, from the first.
    pub fn span(&self) -> usize {
        (self.segments - 1) * self.hop + self.segment_len
    }

    /// The segments that hold sample `rel` (from the first), as (segment, position in it).
    pub fn holding(&self, rel: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let first = (rel + 1).saturating_sub(self.segment_len).div_ceil(self.hop);
        let last = (rel / self.hop).min(self.segments - 1);
        (first..=last).map(move |s| (s, rel - s * self.hop))
    }
}

/// The periodic Hann window's sample `m` of `n` (scipy's `get_window("hann", n)`).
pub fn hann(m: usize, n: usize) -> f64 {
    0.5 - 0.5 * (TAU * m as f64 / n as f64).cos()
}

/// The periodic Hann window's DFT at bin `k`: N/2 at 0, −N/4 at ±1, else 0 (real: the window is
/// symmetric about m = N/2 in the DFT's sense).
pub fn hann_dft(k: usize, n: usize) -> f64 {
    match k % n {
        0 => n as f64 / 2.0,
        1 => -(n as f64) / 4.0,
        r if r == n - 1 => -(n as f64) / 4.0,
        _ => 0.0,
    }
}

/// e^{−2πi·km/N}, from the exact index product (no phase drift over a long record).
pub fn phasor(k: usize, m: usize, n: usize) -> Complex<f64> {
    let r = ((k as u64 * m as u64) % n as u64) as f64 / n as f64;
    Complex::from_polar(1.0, -TAU * r)
}

/// The cross- and auto-power sums of an input and several outputs at a set of bins, over whole
/// segments (unscaled: Welch's one-sided density is these times 2/(fs·Σw²·segments)).
#[derive(Clone, Debug, PartialEq)]
pub struct ReducedSpectra {
    /// DFT bin indices (frequency k·fs/N).
    pub bins: Vec<usize>,
    pub segment_len: usize,
    pub segments: usize,
    /// Σ|X|² per bin.
    pub pxx: Vec<f64>,
    /// Σ|Y|² per output and bin.
    pub pyy: Vec<Vec<f64>>,
    /// Σ X̄·Y per output and bin.
    pub pxy: Vec<Vec<Complex<f64>>>,
}

impl ReducedSpectra {
    /// The bin frequencies (Hz) at `sample_rate_hz`.
    pub fn freqs_hz(&self, sample_rate_hz: f64) -> Vec<f64> {
        self.bins.iter().map(|&k| k as f64 * sample_rate_hz / self.segment_len as f64).collect()
    }

    /// H1 of output `c` at bin index `j` (0 where the input has no power).
    pub fn h1(&self, c: usize, j: usize) -> Complex<f64> {
        if self.pxx[j] > 0.0 { self.pxy[c][j] / self.pxx[j] } else { Complex::new(0.0, 0.0) }
    }

    /// Magnitude-squared coherence of output `c` at bin index `j`, in [0, 1].
    pub fn coherence(&self, c: usize, j: usize) -> f64 {
        let d = self.pxx[j] * self.pyy[c][j];
        if d > 0.0 { (self.pxy[c][j].norm_sqr() / d).min(1.0) } else { 0.0 }
    }
}

/// The running estimate: one open segment per slot (`SegmentGrid::active`), closed into the sums.
pub struct SegmentSpectra {
    grid: SegmentGrid,
    /// Per slot: the input's and each output's DFT so far at every bin, and their sums (for the mean).
    open_x: Vec<Vec<Complex<f64>>>,
    open_y: Vec<Vec<Vec<Complex<f64>>>>,
    sum_x: Vec<f64>,
    sum_y: Vec<Vec<f64>>,
    out: ReducedSpectra,
    /// `phasor(1, r, N)` for r in 0..N and the Hann window's N samples, tabulated once: a sample then
    /// costs no sine or cosine (the same values as computing them each time).
    twiddle: Vec<Complex<f64>>,
    window: Vec<f64>,
    /// Per slot and bin, `k·m mod N` at the slot's current sample `m` (advanced by `k` each sample).
    index: Vec<Vec<usize>>,
    /// The current sample's windowed phasor at each bin (scratch).
    phasors: Vec<Complex<f64>>,
}

impl SegmentSpectra {
    pub fn new(grid: SegmentGrid, bins: Vec<usize>, outputs: usize) -> SegmentSpectra {
        let (a, b) = (grid.active(), bins.len());
        let zero = Complex::new(0.0, 0.0);
        let n = grid.segment_len;
        SegmentSpectra {
            twiddle: (0..n).map(|r| phasor(1, r, n)).collect(),
            window: (0..n).map(|m| hann(m, n)).collect(),
            index: vec![vec![0; b]; a],
            phasors: vec![zero; b],
            open_x: vec![vec![zero; b]; a],
            open_y: vec![vec![vec![zero; b]; outputs]; a],
            sum_x: vec![0.0; a],
            sum_y: vec![vec![0.0; outputs]; a],
            out: ReducedSpectra {
                bins,
                segment_len: grid.segment_len,
                segments: 0,
                pxx: vec![0.0; b],
                pyy: vec![vec![0.0; b]; outputs],
                pxy: vec![vec![zero; b]; outputs],
            },
            grid,
        }
    }

    /// Sample `rel` (from the first of the record's analysed part) of the input and the outputs.
    pub fn push(&mut self, rel: usize, input: f64, outputs: &[f64]) {
        let n = self.grid.segment_len;
        let grid = self.grid;
        for (s, m) in grid.holding(rel) {
            let a = s % grid.active();
            if m == 0 {
                self.open_x[a].iter_mut().for_each(|z| *z = Complex::new(0.0, 0.0));
                self.open_y[a].iter_mut().flatten().for_each(|z| *z = Complex::new(0.0, 0.0));
                self.sum_x[a] = 0.0;
                self.sum_y[a].iter_mut().for_each(|z| *z = 0.0);
                self.index[a].iter_mut().for_each(|r| *r = 0);
            }
            let w = self.window[m];
            self.sum_x[a] += input;
            for (c, y) in outputs.iter().enumerate() {
                self.sum_y[a][c] += y;
            }
            // The windowed phasors of this sample at every bin, then each signal's sums along them.
            for ((e, &k), r) in self.phasors.iter_mut().zip(&self.out.bins).zip(self.index[a].iter_mut()) {
                // phasor(k, m, n) = phasor(1, k·m mod N, N), exactly; k·m mod N moves on by k.
                *e = self.twiddle[*r] * w;
                *r += k;
                while *r >= n {
                    *r -= n;
                }
            }
            for (open, e) in self.open_x[a].iter_mut().zip(&self.phasors) {
                *open += e * input;
            }
            for (open, y) in self.open_y[a].iter_mut().zip(outputs) {
                for (o, e) in open.iter_mut().zip(&self.phasors) {
                    *o += e * *y;
                }
            }
            if m == n - 1 {
                self.close(a);
            }
        }
    }

    /// Closes the segment in slot `a`: its mean removed, its products added to the sums.
    fn close(&mut self, a: usize) {
        let n = self.grid.segment_len;
        for (j, &k) in self.out.bins.iter().enumerate() {
            let w = hann_dft(k, n);
            let x = self.open_x[a][j] - w * self.sum_x[a] / n as f64;
            self.out.pxx[j] += x.norm_sqr();
            for c in 0..self.out.pyy.len() {
                let y = self.open_y[a][c][j] - w * self.sum_y[a][c] / n as f64;
                self.out.pyy[c][j] += y.norm_sqr();
                self.out.pxy[c][j] += x.conj() * y;
            }
        }
        self.out.segments += 1;
    }

    pub fn finish(self) -> ReducedSpectra {
        self.out
    }
}

/// What a running moment reduces a sample to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MomentOp {
    /// The first signal itself.
    Value,
    /// Its square.
    Square,
    /// |first · second|.
    AbsProduct,
}

impl MomentOp {
    /// The kernel's code of the operation.
    pub fn code(self) -> u32 {
        match self {
            MomentOp::Value => 0,
            MomentOp::Square => 1,
            MomentOp::AbsProduct => 2,
        }
    }

    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            MomentOp::Value => a,
            MomentOp::Square => a * a,
            MomentOp::AbsProduct => (a * b).abs(),
        }
    }
}

/// Slots of one running moment in the kernel's accumulators; sums are of g − shift (the first sample),
/// so a force of 700 N with 50 N of dynamics keeps its digits in f32; `_C` are Kahan compensations.
pub const MOMENT_SLOTS: &[(&str, usize)] = &[
    ("MS_SHIFT", 1),
    ("MS_SUM", 1),
    ("MS_SUM_C", 1),
    ("MS_SUM_SQ", 1),
    ("MS_SUM_SQ_C", 1),
    ("MS_MIN", 1),
    ("MS_LAST", 1),
];
pub const MOMENT_FLOATS: usize = 7;

/// Running moments of one sampled signal g.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MomentSums {
    pub count: usize,
    /// The first sample; the sums are of g − shift.
    pub shift: f64,
    pub sum: f64,
    pub sum_sq: f64,
    pub min: f64,
    pub last: f64,
}

impl MomentSums {
    pub fn push(&mut self, g: f64) {
        if self.count == 0 {
            *self = MomentSums { count: 0, shift: g, sum: 0.0, sum_sq: 0.0, min: g, last: g };
        }
        let d = g - self.shift;
        self.count += 1;
        self.sum += d;
        self.sum_sq += d * d;
        self.min = self.min.min(g);
        self.last = g;
    }

    /// The moments of `count` samples from the kernel's slots (`slot(k)` is slot k of `MOMENT_SLOTS`).
    pub fn from_slots(slot: impl Fn(usize) -> f64, count: usize) -> MomentSums {
        MomentSums { count, shift: slot(0), sum: slot(1), sum_sq: slot(3), min: slot(5), last: slot(6) }
    }

    pub fn mean(&self) -> f64 {
        self.shift + self.sum / self.count.max(1) as f64
    }

    /// r.m.s. about the mean (population form, as `metrics_table` reports the seat force's).
    pub fn dynamic_rms(&self) -> f64 {
        let n = self.count.max(1) as f64;
        (self.sum_sq / n - (self.sum / n).powi(2)).max(0.0).sqrt()
    }

    /// ∫g dt by the trapezoidal rule at step `dt_s` (`metrics::effort::effort`'s rule).
    pub fn trapezoid(&self, dt_s: f64) -> f64 {
        if self.count < 2 {
            return 0.0;
        }
        let first = self.shift;
        (self.count as f64 * self.shift + self.sum - 0.5 * (first + self.last)) * dt_s
    }
}

/// What a solver reduced of one variant's recording (`StreamPlan::spectra` and `moments`), in the
/// order `solver::reduce` resolves the channels and signals.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reduced {
    /// None when none was asked for or the record holds no whole segment.
    pub spectra: Option<ReducedSpectra>,
    pub moments: Vec<MomentSums>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::effort::effort;
    use crate::metrics::spectral::transfer_estimate;

    fn signals(n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let x: Vec<f64> = (0..n).map(|_| rand() + 0.3).collect();
        // y: a two-tap filter of x plus noise and an offset (so the mean removal matters at bin 1).
        let y: Vec<f64> = (0..n).map(|i| 2.0 * x[i] - 0.7 * x[i.saturating_sub(3)] + 0.2 * rand() + 5.0).collect();
        (x, y)
    }

    /// The running segment sums give scipy's Welch H1 and coherence (the FFT path) at every bin.
    #[test]
    fn segment_sums_are_welch_at_every_bin() {
        let (n, fs) = (64, 100.0);
        for samples in [64, 200, 257, 1000] {
            let (x, y) = signals(samples);
            let grid = SegmentGrid::welch(n, samples).expect("a segment");
            let bins: Vec<usize> = (0..=n / 2).collect();
            let mut running = SegmentSpectra::new(grid, bins.clone(), 2);
            let y2: Vec<f64> = y.iter().map(|v| -v).collect();
            for i in 0..samples {
                running.push(i, x[i], &[y[i], y2[i]]);
            }
            let r = running.finish();
            let welch = transfer_estimate(&x, &y, fs, n);
            assert_eq!(r.segments, (samples - n) / (n / 2) + 1);
            for (j, &k) in bins.iter().enumerate().skip(1) {
                let h = r.h1(0, j);
                assert!(
                    (h - welch.h1[k]).norm() < 1e-9 * welch.h1[k].norm().max(1.0),
                    "bin {k}: {h} vs {}",
                    welch.h1[k]
                );
                assert!((r.h1(1, j) + welch.h1[k]).norm() < 1e-9 * welch.h1[k].norm().max(1.0));
                assert!((r.coherence(0, j) - welch.coherence[k]).abs() < 1e-9, "bin {k}");
            }
            assert!((r.freqs_hz(fs)[3] - welch.freqs_hz[3]).abs() < 1e-12);
        }
    }

    #[test]
    fn every_sample_of_the_span_lies_in_one_or_two_segments() {
        let g = SegmentGrid::welch(9, 40).expect("a segment");
        assert_eq!((g.hop, g.segments, g.active()), (5, 7, 2));
        for rel in 0..g.span() {
            let held: Vec<_> = g.holding(rel).collect();
            assert!((1..=2).contains(&held.len()), "{rel}: {held:?}");
            assert!(held.iter().all(|&(s, m)| s * g.hop + m == rel && m < 9 && s < 7));
        }
        assert_eq!(g.holding(g.span()).count(), 0);
        assert!(SegmentGrid::welch(50, 40).is_none());
    }

    /// The moments give the seat force's statistics and `effort`'s trapezoidal integrals.
    #[test]
    fn moments_are_the_direct_formulas() {
        let (x, y) = signals(501);
        let f: Vec<f64> = x.iter().map(|v| 700.0 + 40.0 * v).collect();
        let mut m = MomentSums::default();
        f.iter().for_each(|v| m.push(*v));
        let mean = f.iter().sum::<f64>() / f.len() as f64;
        let rms = (f.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / f.len() as f64).sqrt();
        assert!((m.mean() - mean).abs() < 1e-9);
        assert!((m.dynamic_rms() - rms).abs() < 1e-9);
        assert_eq!(m.min, f.iter().copied().fold(f64::INFINITY, f64::min));
        let dt = 0.005;
        let e = effort(&x, &y, dt);
        let (mut sq, mut work) = (MomentSums::default(), MomentSums::default());
        for (a, b) in x.iter().zip(&y) {
            sq.push(MomentOp::Square.apply(*a, *b));
            work.push(MomentOp::AbsProduct.apply(*a, *b));
        }
        assert!((sq.trapezoid(dt) - e.torque_sq_integral).abs() < 1e-12);
        assert!((work.trapezoid(dt) - e.absolute_work_j).abs() < 1e-12);
    }
}
