//! The truth-started detectability label of a scored case: a single-effect case whose diagnosis
//! found the withheld effect not supported in training is checked again with the effect fitted from
//! its true parameters (`diagnose::oracle`), so that an optimiser stall in the diagnosis's own refit
//! is not scored as an effect that cannot show. Read from the case's folder after its truth is
//! revealed (`case_score.json`), never by the diagnosis.

use super::cases::Truth;
use super::score::CaseScore;
use crate::diagnose::oracle::{RecordedBase, TruthStart, support_from_truth};
use std::path::Path;

/// Whether `s` still needs the label: a measured single-effect case whose diagnosis found its
/// effect not supported in training, not yet checked from the truth.
pub fn needs_label(s: &CaseScore) -> bool {
    s.not_measured.is_none() && s.detectable == Some(false) && s.detectable_from_truth.is_none()
}

/// The withheld effect of the case in `dir` (its `diag.toml`, `diagnosis/diagnosis.json`, and the
/// truth revealed in `s`) fitted from its true parameters.
pub fn check(s: &CaseScore, dir: &Path, log: &mut dyn FnMut(&str)) -> anyhow::Result<TruthStart> {
    let read = |name: &str| {
        let path = dir.join(name);
        let text = std::fs::read_to_string(&path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        anyhow::Ok((path.display().to_string(), text))
    };
    let truth: Truth = serde_json::from_str(&s.truth_parameters_json)
        .map_err(|e| anyhow::anyhow!("{}: truth_parameters_json: {e}", s.case))?;
    let [withheld] = truth.withheld.as_slice() else {
        anyhow::bail!(
            "{}: the truth-started check takes a single withheld effect, not {}",
            s.case,
            truth.withheld.len()
        )
    };
    let (plan_path, plan_text) = read("diag.toml")?;
    let plan = crate::diagnose::spec::parse_diagnosis(&plan_path, &plan_text)?;
    let (json_path, json_text) = read("diagnosis/diagnosis.json")?;
    let base = RecordedBase::from_diagnosis_json(&json_path, &json_text)?;
    let candidate = plan
        .candidates
        .iter()
        .find(|c| c.name == withheld.candidate)
        .ok_or_else(|| anyhow::anyhow!("{plan_path}: no candidate {}", withheld.candidate))?;
    let runner = crate::solver::backend::Runner::new(crate::solver::backend::Backend::Cpu, log)?;
    support_from_truth(&plan, &runner, &base, candidate, &withheld.parameters)
}

/// Labels the scored case `s` in `dir` if it needs it, and writes its `case_score.json` again; a case
/// whose files cannot be read (a folder with only its score) keeps no label, with a line in the log.
pub fn label(s: &mut CaseScore, dir: &Path, log: &mut dyn FnMut(&str)) -> anyhow::Result<()> {
    if !needs_label(s) {
        return Ok(());
    }
    match check(s, dir, log) {
        Ok(t) => {
            log(&format!(
                "{}: {} fitted from its true parameters (training χ² {:.1} there): {:.1} against the base's {:.1} (p {:.2e}), held-out closure {:.2}: {}",
                s.case,
                s.truth,
                t.start_chi2,
                t.candidate_chi2,
                t.base_chi2,
                t.lrt_p,
                t.heldout_closure,
                if t.supported { "detectable (the diagnosis's own fit stopped short)" } else { "not detectable" }
            ));
            s.detectable_from_truth = Some(t.supported);
            // Where only this fit shows the effect, it is the oracle (the truth effect refitted):
            // the diagnosis's own refit stopped short, so its closure is no oracle's.
            if t.supported {
                s.oracle_closure = t.heldout_closure;
            }
            super::write_case_score(dir, s)
        }
        Err(e) => {
            log(&format!("{}: no truth-started label: {e}", s.case));
            Ok(())
        }
    }
}
