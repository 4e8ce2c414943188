//! The benchmark's cases: families × effects × strengths × seeds, each crossed with one condition
//! hold-out in turn; and each case's files (the measured CSV and the diagnosis file), written before
//! the diagnosis runs, with the truth sealed (a BLAKE3 commitment of the truth and a salt).

use super::effects::{self, OutOfLibrary, Withheld};
use super::spec::{self, Bench};
use super::truth::{self, CONDITIONS};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// What a case withholds (its truth), sealed until it has been diagnosed.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Truth {
    pub withheld: Vec<Withheld>,
    pub outside: Option<OutOfLibrary>,
    /// Base parameters of the truth, by calibration name (the null and parameter-only cases).
    pub perturbed: Vec<(String, f64)>,
}

/// One case.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Case {
    pub id: String,
    pub family: String,
    pub strength: f64,
    pub holdout: String,
    pub seed: u64,
    pub truth: Truth,
    /// Sensor noise r.m.s. over each recorded channel's r.m.s. (0: noise-free; the noise family).
    #[serde(default)]
    pub noise: f64,
}

/// Skin-mounted sensors a sensor artefact is put on.
const ARTEFACT_SENSORS: [&str; 3] = ["head", "chest", "pelvis"];

/// Every case of the benchmark, in a fixed order.
pub fn cases(bench: &Bench) -> Vec<Case> {
    let s = &bench.spec;
    let mut out: Vec<Case> = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x6a9be4c);
    let push = |family: &str, strength: f64, truth: Truth, seed: u64, out: &mut Vec<Case>| {
        push_case(bench, out, family, strength, truth, seed, 0.0)
    };
    for k in 0..s.seeds {
        let seed = s.seed.wrapping_add(1 + k as u64);
        for family in &s.families {
            match family.as_str() {
                "null" | "parameter_only" => {
                    let perturbed = perturb(bench, family == "null", &mut rng);
                    push(
                        family,
                        if family == "null" { 0.0 } else { 1.0 },
                        Truth { withheld: vec![], outside: None, perturbed },
                        seed,
                        &mut out,
                    );
                }
                "leave_one_out" => {
                    for e in &bench.effects {
                        for &st in &s.strengths {
                            let w = effects::draw(e, st, None, &mut rng);
                            push(
                                family,
                                st,
                                Truth { withheld: vec![w], outside: None, perturbed: vec![] },
                                seed,
                                &mut out,
                            );
                        }
                    }
                }
                "pairs" => {
                    for _ in 0..s.pairs {
                        let a = rng.random_range(0..bench.effects.len());
                        let mut b = rng.random_range(0..bench.effects.len() - 1);
                        if b >= a {
                            b += 1;
                        }
                        let withheld = vec![
                            effects::draw(&bench.effects[a], 1.0, None, &mut rng),
                            effects::draw(&bench.effects[b.min(bench.effects.len() - 1)], 1.0, None, &mut rng),
                        ];
                        push(family, 1.0, Truth { withheld, outside: None, perturbed: vec![] }, seed, &mut out);
                    }
                }
                "out_of_library" => {
                    for i in 0..2 {
                        let st = s.strengths[(i + k) % s.strengths.len()];
                        let o = effects::draw_outside(i, st, &mut rng);
                        push(
                            family,
                            st,
                            Truth { withheld: vec![], outside: Some(o), perturbed: vec![] },
                            seed,
                            &mut out,
                        );
                    }
                }
                "sensor_artefact" => {
                    for (i, sensor) in ARTEFACT_SENSORS.iter().enumerate() {
                        let st = s.strengths[(i + k) % s.strengths.len()];
                        let w = effects::draw("sensor_mounting", st, Some(sensor), &mut rng);
                        push(family, st, Truth { withheld: vec![w], outside: None, perturbed: vec![] }, seed, &mut out);
                    }
                }
                _ => {}
            }
        }
    }
    noise_cases(bench, &mut out);
    out
}

/// The noise family, after every noise-free case (so that adding it leaves their ids and draws as
/// they were): at each noise level, the null case and every leave-one-out effect at strength 1, on
/// the first seed, with draws of their own.
fn noise_cases(bench: &Bench, out: &mut Vec<Case>) {
    let s = &bench.spec;
    let seed = s.seed.wrapping_add(1);
    for &noise in &s.noise_levels {
        let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x7e15e ^ noise.to_bits());
        let mut truths =
            vec![("null", 0.0, Truth { withheld: vec![], outside: None, perturbed: perturb(bench, true, &mut rng) })];
        for e in &bench.effects {
            let w = effects::draw(e, 1.0, None, &mut rng);
            truths.push(("leave_one_out", 1.0, Truth { withheld: vec![w], outside: None, perturbed: vec![] }));
        }
        for (family, strength, truth) in truths {
            push_case(bench, out, family, strength, truth, seed, noise);
        }
    }
}

/// Appends a case: its id is its place in the list, its hold-out the next of the bench's in turn.
fn push_case(bench: &Bench, out: &mut Vec<Case>, family: &str, strength: f64, truth: Truth, seed: u64, noise: f64) {
    let holdouts = &bench.spec.holdouts;
    let holdout = holdouts[out.len() % holdouts.len()].clone();
    let id = format!("case-{:03}", out.len());
    out.push(Case { id, family: family.into(), strength, holdout, seed, truth, noise });
}

/// Base parameters moved from their references: by a factor within ×/÷1.1 (null: inside the
/// priors), or between ×/÷1.3 and 1.8 (parameter only), clamped to the fit's bounds.
fn perturb(bench: &Bench, small: bool, rng: &mut ChaCha8Rng) -> Vec<(String, f64)> {
    let (lo, hi): (f64, f64) = if small { (0.0, 1.1f64.ln()) } else { (1.3f64.ln(), 1.8f64.ln()) };
    bench
        .spec
        .parameters
        .iter()
        .filter_map(|p| {
            let name = p.get("name")?.as_str()?.to_string();
            let reference = spec::number(p, "reference")?;
            let (min, max) = (spec::number(p, "min")?, spec::number(p, "max")?);
            let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
            let factor = (sign * (lo + (hi - lo) * rng.random::<f64>())).exp();
            Some((name, (reference * factor).clamp(min, max)))
        })
        .collect()
}

/// The truth's candidate names (what a perfect diagnosis names).
pub fn truth_names(case: &Case) -> Vec<String> {
    case.truth.withheld.iter().map(|w| w.candidate.clone()).collect()
}

/// What measuring a case gave.
#[derive(Clone, Debug, PartialEq)]
pub enum Measurement {
    /// The diagnosis file to run (beside `measured.csv` and the sealed truth).
    Measured(std::path::PathBuf),
    /// Too few subjects ran stably under a condition for a mean and a between-subject spread: the
    /// case cannot be measured, and is recorded as `not_measured` with this reason (the condition,
    /// the count, and the first subject's instability as the solver gave it).
    Unstable(String),
}

/// The fewest subjects that must run stably under every condition for a case to be measured (a
/// mean and a spread).
const MIN_STABLE_SUBJECTS: usize = 2;

/// Writes the case's measured data and diagnosis file into `dir` and the sealed commitment of its
/// truth; returns the diagnosis file's path, or the condition under which too few subjects ran
/// stably (then nothing is sealed and no diagnosis file is written).
pub fn write_case(bench: &Bench, case: &Case, dir: &Path, log: &mut dyn FnMut(&str)) -> anyhow::Result<Measurement> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
    let s = &bench.spec;
    let subjects = crate::population::load_population(
        &format!("{} subjects", case.id),
        &format!(
            "schema_version = 1\nname = \"{}\"\n[sample]\nsource = \"ansur2\"\ncount = {}\nfemale_fraction = 0.0\ndesign = \"latin_hypercube\"\nseed = {}\ntruncate = [\"{}\", \"{}\"]\n",
            case.id, s.subjects, case.seed, s.stature_band[0], s.stature_band[1]
        ),
    )?;
    let features = effects::truth_features(&case.truth.withheld);
    let mut assignments = case.truth.perturbed.clone();
    assignments.extend(case.truth.withheld.iter().flat_map(|w| w.parameters.clone()));
    let mut csv = String::from(
        "# ridesweep gapbench: mean over subjects of Welch H1 from the time-domain solver; spread = between-subject sd\ncondition_id,sensor,quantity,output_axis,freq_hz,gain,spread\n",
    );
    if case.noise > 0.0 {
        csv.insert_str(0, &format!("# sensor noise r.m.s. {} × each channel's r.m.s.\n", case.noise));
    }
    let mut fewest = usize::MAX;
    for (i, c) in CONDITIONS.iter().enumerate() {
        let measured = truth::measure(
            c,
            &subjects,
            &features,
            &assignments,
            case.truth.outside.as_ref(),
            &truth::Record {
                record_s: s.record_s,
                segment_s: s.welch_segment_s,
                seed: case.seed.wrapping_mul(31).wrapping_add(i as u64),
                noise: case.noise,
            },
        );
        let used = measured.used;
        if used < MIN_STABLE_SUBJECTS {
            let instability = measured.first_instability.unwrap_or_else(|| "non-finite estimates".into());
            return Ok(Measurement::Unstable(format!(
                "its truth ran stably for only {used} of {} subjects under {} (a mean and a spread need {MIN_STABLE_SUBJECTS}); {instability}",
                subjects.len(),
                c.id
            )));
        }
        fewest = fewest.min(used);
        for r in measured.rows {
            csv.push_str(&format!(
                "{},{},{},{},{},{:.8e},{:.8e}\n",
                c.id,
                r.sensor,
                r.quantity,
                r.axis,
                r.freq_hz,
                r.mean,
                r.sd.max(1e-3 * r.mean)
            ));
        }
    }
    log(&format!("{}: measured {} conditions over {fewest} or more subjects", case.id, CONDITIONS.len()));
    crate::output::atomic::write_atomically(&dir.join("measured.csv"), csv.as_bytes())?;
    seal(case, dir)?;
    let path = dir.join("diag.toml");
    crate::output::atomic::write_atomically(&path, diagnosis_file(bench, case, fewest)?.as_bytes())?;
    Ok(Measurement::Measured(path))
}

/// The case's diagnosis file: the conditions (with the base model's features), the bench's
/// parameters, optimiser and diagnosis settings, the case's hold-out.
fn diagnosis_file(bench: &Bench, case: &Case, subjects: usize) -> anyhow::Result<String> {
    use toml::Value;
    let s = &bench.spec;
    let base: Vec<Value> = effects::base_feature_names(&case.truth.withheld).into_iter().map(Value::String).collect();
    let mut root = toml::Table::new();
    root.insert("schema_version".into(), Value::Integer(1));
    root.insert("name".into(), Value::String(case.id.clone()));
    root.insert("objective".into(), Value::String("log_gain".into()));
    root.insert("evaluation".into(), Value::String("linearised".into()));
    root.insert("welch_segment_s".into(), Value::Float(s.welch_segment_s));
    if let Some(dt) = s.time_step_s {
        root.insert("time_step_s".into(), Value::Float(dt));
    }
    if let Some(integrator) = &s.integrator {
        root.insert("integrator".into(), Value::String(integrator.clone()));
    }
    let mut measured = toml::Table::new();
    measured.insert("file".into(), Value::String("measured.csv".into()));
    measured.insert("kind".into(), Value::String("transfer_function".into()));
    root.insert("measured".into(), Value::Table(measured));
    let mut conditions = Vec::new();
    for (i, c) in CONDITIONS.iter().enumerate() {
        let mut t = toml::Table::new();
        t.insert("id".into(), Value::String(c.id.into()));
        t.insert("posture".into(), Value::String(c.posture.into()));
        t.insert("subject".into(), Value::String("ansur_M50".into()));
        t.insert("features".into(), Value::Array(base.clone()));
        let seed = case.seed.wrapping_mul(31).wrapping_add(i as u64);
        t.insert("excitation".into(), Value::Table(toml::from_str(&truth::excitation_toml(c, s.record_s, seed))?));
        conditions.push(Value::Table(t));
    }
    root.insert("conditions".into(), Value::Array(conditions));
    let parameters: Vec<Value> = spec::fitted_parameters(&s.parameters).into_iter().map(Value::Table).collect();
    root.insert("parameters".into(), Value::Array(parameters));
    root.insert("optimiser".into(), Value::Table(s.optimiser.clone()));
    let mut diagnosis = s.diagnosis.clone();
    // The bench names candidate features; each case tries them turned the other way from its base.
    if let Some(Value::Array(names)) = diagnosis.get("candidates").cloned() {
        let off: Vec<String> = effects::base_feature_names(&case.truth.withheld);
        let turned: Vec<Value> = names
            .iter()
            .filter_map(|n| n.as_str())
            .map(|n| {
                let feature = n.split(':').next().unwrap_or(n);
                let on = effects::on_by_default(feature) && !off.contains(&format!("no_{feature}"));
                Value::String(if on { format!("no_{n}") } else { n.to_string() })
            })
            .collect();
        diagnosis.insert("candidates".into(), Value::Array(turned));
    }
    let held = CONDITIONS.iter().find(|c| c.holdout == Some(case.holdout.as_str())).expect("a held-out condition");
    diagnosis.insert("holdout".into(), Value::Array(vec![Value::String(held.id.into())]));
    diagnosis.insert("subjects".into(), Value::Float(subjects as f64));
    root.insert("diagnosis".into(), Value::Table(diagnosis));
    Ok(toml::to_string(&root)?)
}

/// Writes `sealed.json` (the commitment) and keeps the truth with its salt in `truth.sealed`, which
/// nothing reads until scoring.
fn seal(case: &Case, dir: &Path) -> anyhow::Result<()> {
    let salt: [u8; 16] = ChaCha8Rng::seed_from_u64(case.seed ^ 0x5a17).random();
    let truth = serde_json::to_string(&case.truth)?;
    let commitment = commitment(&salt, &truth);
    let sealed = serde_json::json!({ "case": case.id, "blake3_commitment": commitment });
    crate::output::atomic::write_atomically(
        &dir.join("sealed.json"),
        serde_json::to_string_pretty(&sealed)?.as_bytes(),
    )?;
    let hidden =
        serde_json::json!({ "salt": salt.iter().map(|b| format!("{b:02x}")).collect::<String>(), "truth": truth });
    crate::output::atomic::write_atomically(&dir.join("truth.sealed"), hidden.to_string().as_bytes())
}

fn commitment(salt: &[u8], truth: &str) -> String {
    let mut h = blake3::Hasher::new();
    h.update(salt);
    h.update(truth.as_bytes());
    h.finalize().to_hex().to_string()
}

/// Opens the case's seal after its diagnosis: the truth, checked against the commitment.
pub fn unseal(dir: &Path) -> anyhow::Result<Truth> {
    let read =
        |n: &str| std::fs::read_to_string(dir.join(n)).map_err(|e| anyhow::anyhow!("{}: {e}", dir.join(n).display()));
    let sealed: serde_json::Value = serde_json::from_str(&read("sealed.json")?)?;
    let hidden: serde_json::Value = serde_json::from_str(&read("truth.sealed")?)?;
    let salt_hex = hidden["salt"].as_str().unwrap_or("");
    let salt: Vec<u8> =
        (0..salt_hex.len() / 2).filter_map(|i| u8::from_str_radix(&salt_hex[2 * i..2 * i + 2], 16).ok()).collect();
    let truth = hidden["truth"].as_str().unwrap_or("");
    if commitment(&salt, truth) != sealed["blake3_commitment"].as_str().unwrap_or("") {
        anyhow::bail!("{}: the truth does not match its sealed commitment", dir.display());
    }
    Ok(serde_json::from_str(truth)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The noise family comes after every noise-free case and leaves their ids, hold-outs and draws
    /// as they were without it: a benchmark that gains noise levels keeps its scored cases.
    #[test]
    fn the_noise_family_appends_and_leaves_the_noise_free_cases_as_they_were() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/gapbench.toml")).unwrap();
        let with = super::super::spec::parse_bench("gapbench.toml", &text).unwrap();
        let mut without = with.clone();
        without.spec.noise_levels.clear();
        let (a, b) = (cases(&with), cases(&without));
        let json = |c: &Case| serde_json::to_string(c).unwrap();
        assert!(b.iter().all(|c| c.noise == 0.0));
        assert_eq!(a[..b.len()].iter().map(json).collect::<Vec<_>>(), b.iter().map(json).collect::<Vec<_>>());
        let noisy = &a[b.len()..];
        assert_eq!(noisy.len(), with.spec.noise_levels.len() * (1 + with.effects.len()));
        assert!(noisy.iter().all(|c| with.spec.noise_levels.contains(&c.noise)));
        assert_eq!(noisy.iter().filter(|c| c.family == "null").count(), with.spec.noise_levels.len());
        assert!(noisy.iter().filter(|c| c.family == "leave_one_out").all(|c| c.strength == 1.0));
    }

    /// A reference and bounds written as TOML integers are numbers like any other: the null cases
    /// move the parameter within ×/÷1.1 of its reference (they were skipped, silently, before).
    #[test]
    fn integer_references_are_perturbed_within_the_null_factor() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/gapbench.toml")).unwrap();
        let ints =
            text.replacen("min = 10000.0", "min = 10000", 1).replacen("reference = 37000.0", "reference = 37000", 1);
        let bench = super::super::spec::parse_bench("gapbench.toml", &ints).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let moved = perturb(&bench, true, &mut rng);
            let (_, v) = moved.iter().find(|(n, _)| n == "seat.buttock_stiffness_n_per_m").expect("perturbed");
            assert!((37000.0 / 1.1 - 1e-9..=37000.0 * 1.1 + 1e-9).contains(v), "{v}");
        }
    }

    /// A noise level outside 0.01–3 is refused by its key, with the valid range.
    #[test]
    fn bad_noise_levels_are_named() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/gapbench.toml")).unwrap();
        let bad = text.replace("noise_levels = [1.0]", "noise_levels = [1.0, 0.0, 5.0]");
        let err = super::super::spec::parse_bench("gapbench.toml", &bad).unwrap_err().to_string();
        assert!(err.contains("noise_levels[1] = 0 is not valid; valid: 0.01–3"), "{err}");
        assert!(err.contains("noise_levels[2] = 5 is not valid"), "{err}");
    }
}
