//! What a diagnosis reports: the fitted parameters, the gaps, each candidate's score, ties, the base's
//! fit, the cost, and the fits it compared.

use super::*;

/// A standardised residual standing in for a failed simulation.
pub(super) const FAILED_Z: f64 = 30.0;

/// One fitted parameter of a candidate.
#[derive(Clone, Debug, Serialize)]
pub struct FittedParameter {
    pub name: String,
    pub value: f64,
    /// Laplace standard deviation (same unit); NaN where not computed or at a bound.
    pub sd: f64,
    /// Profile-likelihood 90 % interval (same unit; a side the profile does not close ends at the
    /// range's bound and is `open`); `None` where not computed.
    pub interval_90: Option<[f64; 2]>,
    /// Whether each side of `interval_90` is open (the profile stays within the threshold to the bound).
    pub interval_open: [bool; 2],
    pub min: f64,
    pub max: f64,
    pub at_bound: bool,
    /// At a bound where the effect does not vanish (a frequency, a damping ratio, a stiffness at the
    /// edge of its valid range): the data ask for more than the effect can physically be.
    pub pinned: bool,
}

/// The gap of one channel (or of everything) on the held-out conditions.
#[derive(Clone, Debug, Serialize)]
pub struct Gap {
    pub channel: String,
    pub points: usize,
    /// r.m.s. standardised residual of the base model (G₀) and of the candidate (G₁).
    pub g_base: f64,
    pub g_candidate: f64,
    /// G₀/G₁.
    pub error_ratio: f64,
    /// (G₀ − G₁)/(G₀ − 1); NaN where the base is within the noise floor.
    pub closure: f64,
}

/// A candidate (or a pair) scored.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateScore {
    pub name: String,
    pub rank: usize,
    /// How its conditions were evaluated (`linearised`, `time_domain`, `corrected`, or a mix).
    pub evaluation: String,
    /// Σ over held-out points of (z₀² − z₁²)/2 (nats), and its bootstrap 95 % interval over the held-out points.
    pub heldout_gain_nats: f64,
    pub heldout_gain_ci: [f64; 2],
    /// The gain's lower bound simultaneous over every candidate scored (so that picking the largest
    /// gain is accounted for: `stats::simultaneous_lower_bounds`); acceptance reads it.
    pub heldout_gain_lower_simultaneous: f64,
    /// ΔBIC on the training data, base minus candidate (positive favours the candidate), fold mean.
    pub delta_bic: f64,
    /// The likelihood-ratio statistic χ²₀ − χ²₁ on the training data (fold mean) and its χ̄² p-value.
    pub lrt_statistic: f64,
    pub lrt_p: f64,
    pub added_parameters: usize,
    pub parameters: Vec<FittedParameter>,
    pub overall: Gap,
    pub closure_ci: [f64; 2],
    pub error_ratio_ci: [f64; 2],
    pub per_channel: Vec<Gap>,
    /// p-values of the χ² tests of the candidate's fit: training (n − k degrees of freedom) and held out.
    pub p_fit_train: f64,
    pub p_fit_heldout: f64,
    /// Whether the training data support the candidate: its likelihood-ratio p below `lrt_alpha`
    /// (ΔBIC > 0 for a candidate that adds no parameter). Acceptance needs it, and the ranking puts
    /// the supported candidates first.
    pub supported_in_training: bool,
    pub accepted: bool,
    /// Candidates it cannot be told from.
    pub ties: Vec<String>,
    pub evaluations: usize,
    pub notes: Vec<String>,
}

/// How a condition was evaluated, and why.
#[derive(Clone, Debug, Serialize)]
pub struct ConditionEvaluation {
    pub condition_id: String,
    pub evaluation: Evaluation,
    /// r.m.s. standardised difference between the base model's time-domain and linearised values.
    pub linearisation_misfit: f64,
    pub reason: String,
}

/// Two candidates the data cannot tell apart, and where their predictions differ most.
#[derive(Clone, Debug, Serialize)]
pub struct Tie {
    pub a: String,
    pub b: String,
    pub gain_difference_nats: f64,
    pub difference_sd: f64,
    pub separating_condition: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct BaseFit {
    pub train_chi2: f64,
    pub train_points: usize,
    pub heldout_chi2: f64,
    pub heldout_points: usize,
    pub p_fit_train: f64,
    pub p_fit_heldout: f64,
    pub parameters: Vec<(String, f64)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Cost {
    pub model_evaluations: usize,
    pub fits: usize,
    pub wall_s: f64,
    /// Where the evaluations and the time went, in the order the diagnosis ran.
    pub phases: Vec<Phase>,
}

/// One phase of a diagnosis's cost: its model evaluations and its wall-clock seconds.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Phase {
    pub name: String,
    pub model_evaluations: usize,
    pub wall_s: f64,
}

/// Splits a diagnosis's cost into phases: each [`PhaseClock::mark`] closes the phase since the last.
pub(super) struct PhaseClock {
    since: std::time::Instant,
    evaluations: usize,
    pub(super) phases: Vec<Phase>,
}

impl PhaseClock {
    pub(super) fn new() -> PhaseClock {
        PhaseClock { since: std::time::Instant::now(), evaluations: 0, phases: Vec::new() }
    }

    /// Closes phase `name`, the evaluations so far in all being `evaluations`.
    pub(super) fn mark(&mut self, name: &str, evaluations: usize) {
        let now = std::time::Instant::now();
        self.phases.push(Phase {
            name: name.to_string(),
            model_evaluations: evaluations.saturating_sub(self.evaluations),
            wall_s: (now - self.since).as_secs_f64(),
        });
        self.since = now;
        self.evaluations = evaluations;
    }
}

/// The diagnosis (`diagnosis.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub name: String,
    /// `no_gap`, `explained`, `partially_explained` or `unexplained`.
    pub verdict: String,
    /// The effect (or `a + b`) named, where the verdict names one.
    pub effect: Option<String>,
    pub summary: Vec<String>,
    pub folds: Vec<Fold>,
    pub conditions: Vec<ConditionEvaluation>,
    pub base: BaseFit,
    pub candidates: Vec<CandidateScore>,
    pub ties: Vec<Tie>,
    pub largest_misses: Vec<String>,
    pub thresholds: spec::Thresholds,
    /// The bootstrap's reading of the training tests (`calibration = "bootstrap"`).
    pub test_calibration: Option<calibration::TestCalibration>,
    pub cost: Cost,
}

/// A held-out point of a fold (the bootstrap's resampling unit): its channel, and z² of the base and
/// of the candidate.
#[derive(Clone, Debug)]
pub(super) struct Cell {
    pub(super) channel: String,
    pub(super) base: f64,
    pub(super) candidate: f64,
}

/// The fits of everything a diagnosis compares, per fold.
pub struct Fits {
    pub base: Vec<ModelFit>,
    pub candidates: Vec<(Vec<Candidate>, Vec<ModelFit>)>,
}
