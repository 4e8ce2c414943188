//! Population files (TOML, `schema_version`, unknown keys refused): explicit subjects, named ANSUR II
//! percentile subjects, and a statistical sample of ANSUR II (sex mix, seeded design, optional stature
//! truncation). Parsing goes to raw `*Spec` types, then every problem is reported together with its key.

use super::mvn::MultivariateNormal;
use super::percentile::{AnsurDerived, normal_quantile, percentile_subject};
use crate::model::{Sex, Subject};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

pub const SCHEMA_VERSION: u32 = 1;

/// Sampling designs of a statistical population.
pub const DESIGNS: [&str; 4] = ["random", "latin_hypercube", "sobol", "stratified"];

/// Bytes of one drawn subject (its record and a short label), to size the message of a count past
/// `input::limits::MAX_SUBJECTS`.
const SUBJECT_BYTES: f64 = (std::mem::size_of::<Subject>() + 16) as f64;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationSpec {
    pub schema_version: u32,
    pub name: String,
    #[serde(default)]
    pub subjects: Vec<SubjectSpec>,
    /// Named ANSUR II percentile subjects: `F05`, `M95` … (stature percentile, mass and sitting height
    /// at their means given it).
    #[serde(default)]
    pub percentiles: Vec<String>,
    pub sample: Option<SampleSpec>,
    /// Overrides of the scaling rules for every subject of the file (docs/design.md §4.3 defaults otherwise).
    pub scaling: Option<crate::model::scaling::ScalingRules>,
    /// Model features for every subject of the file, on top of the sweep's (`muscle_tension`,
    /// `no_head_in_space` …).
    #[serde(default)]
    pub features: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubjectSpec {
    pub label: String,
    pub sex: String,
    pub stature_m: f64,
    pub mass_kg: f64,
    pub sitting_height_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSpec {
    /// `ansur2`: the multivariate normal of populations/ansur2_derived.toml; `ansur2_rows`: a bootstrap
    /// of the real rows of an ANSUR II file (`path`; its sex is the file's); `nhanes`: a bootstrap of
    /// NHANES adults weighted by their survey weights (`path`).
    pub source: String,
    /// The data file of a bootstrap source (`nhanes`), relative to the working folder.
    pub path: Option<String>,
    pub count: usize,
    /// Share of women, 0–1.
    pub female_fraction: f64,
    /// `random`, `latin_hypercube`, `sobol` or `stratified` (by sex and stature percentile band).
    pub design: String,
    /// For `design = "stratified"`: equal-probability stature bands per sex (default 5: P0–20, …, P80–100
    /// of the truncated range).
    pub bands: Option<usize>,
    pub seed: u64,
    /// Optional stature range as two percentile subjects, for example `["F05", "M95"]`.
    pub truncate: Option<[String; 2]>,
    /// For `source = "normal"`: the distribution of (stature m, ln mass, sitting height m) per sex.
    pub female: Option<NormalSpec>,
    pub male: Option<NormalSpec>,
}

/// A multivariate normal given by means, standard deviations and correlations.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalSpec {
    pub mean: [f64; 3],
    pub sd: [f64; 3],
    pub correlation: [[f64; 3]; 3],
}

impl NormalSpec {
    /// The distribution, or the problems with it (each naming its key).
    fn resolve(&self, key: &str) -> Result<MultivariateNormal<3>, Vec<String>> {
        let mut problems = Vec::new();
        for (k, v) in self.sd.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                problems.push(format!("{key}.sd[{k}] = {v} is not valid; valid: a standard deviation > 0"));
            }
        }
        for i in 0..3 {
            if self.correlation[i][i] != 1.0 {
                problems.push(format!(
                    "{key}.correlation[{i}][{i}] = {} is not valid; valid: 1 on the diagonal",
                    self.correlation[i][i]
                ));
            }
            for j in 0..3 {
                let r = self.correlation[i][j];
                if !(-1.0..=1.0).contains(&r) || r != self.correlation[j][i] {
                    problems.push(format!(
                        "{key}.correlation[{i}][{j}] = {r} is not valid; valid: symmetric, between −1 and 1"
                    ));
                }
            }
        }
        if !problems.is_empty() {
            return Err(problems);
        }
        let cov = std::array::from_fn(|i| std::array::from_fn(|j| self.sd[i] * self.correlation[i][j] * self.sd[j]));
        MultivariateNormal::new(self.mean, cov).map_err(|e| vec![format!("{key}.correlation: {e}")])
    }
}

/// Parses a percentile label `F05` … `M95` into sex and percent.
fn parse_label(label: &str) -> Result<(Sex, f64), String> {
    let sex = match label.chars().next() {
        Some('F') => Sex::Female,
        Some('M') => Sex::Male,
        _ => {
            return Err(format!(
                "\"{label}\" is not a percentile label; valid: F or M and a percentile 1–99, like F05 or M95"
            ));
        }
    };
    match label[1..].parse::<f64>() {
        Ok(p) if p > 0.0 && p < 100.0 => Ok((sex, p)),
        _ => Err(format!("\"{label}\": the percentile must be between 0 and 100 (exclusive), like F05 or M95")),
    }
}

/// An ANSUR II percentile subject as a sweep names it (`ansur_F05`, `ansur_M95`): one name per
/// subject in every file, since `M50` alone is seed 001's 75.3 kg man, not ANSUR's 84.4 kg one.
fn percentile_name(name: &str) -> Result<(Sex, f64), String> {
    match name.strip_prefix("ansur_") {
        Some(label) => parse_label(label).map_err(|e| {
            e.replacen(&format!("\"{label}\""), &format!("\"{name}\""), 1)
                .replace("like F05 or M95", "like ansur_F05 or ansur_M95")
        }),
        None if parse_label(name).is_ok() => Err(format!(
            "\"{name}\": write \"ansur_{name}\" (ANSUR II's percentile subject, as a sweep names it; \"M50\" alone is seed 001's 75.3 kg man)"
        )),
        None => Err(format!(
            "\"{name}\" is not a percentile subject; valid: ansur_ then F or M and a percentile 1–99, like ansur_F05 or ansur_M95"
        )),
    }
}

fn parse_sex(s: &str) -> Option<Sex> {
    match s {
        "female" => Some(Sex::Female),
        "male" => Some(Sex::Male),
        _ => None,
    }
}

/// Parses and expands a population file into subjects; `file` names it in messages.
pub fn load_population(file: &str, text: &str) -> anyhow::Result<Vec<Subject>> {
    let spec: PopulationSpec = toml::from_str(text).map_err(|e| crate::input::toml_error(file, e))?;
    let ansur = AnsurDerived::built_in();
    let mut problems = Vec::new();
    if spec.schema_version != SCHEMA_VERSION {
        problems.push(format!("schema_version = {} is not supported; valid: {SCHEMA_VERSION}", spec.schema_version));
    }
    let mut subjects = listed_subjects(&spec.subjects, &mut problems);
    for (k, name) in spec.percentiles.iter().enumerate() {
        match percentile_name(name).and_then(|(sex, p)| percentile_subject(&ansur, sex, p)) {
            Ok(s) => subjects.push(Subject { label: name.clone(), ..s }),
            Err(e) => problems.push(format!("percentiles[{k}]: {e}")),
        }
    }
    if let Some(sample) = &spec.sample {
        let given = check_sample(sample, &mut problems);
        let range = stature_range(sample, &ansur, &mut problems);
        if problems.is_empty() {
            let range = range.expect("checked");
            subjects.extend(draw_sample(sample, &ansur, &given, range, &mut problems));
        }
    }
    if problems.is_empty() && subjects.is_empty() {
        problems.push("the population is empty: give subjects, percentiles or a sample".into());
    }
    if !spec.features.is_empty() {
        match crate::model::Features::from_names(&spec.features) {
            Ok(_) => subjects.iter_mut().for_each(|s| s.features = spec.features.clone()),
            Err(e) => problems.push(format!("features: {e}")),
        }
    }
    if let Some(rules) = &spec.scaling {
        problems.extend(rules.problems("scaling"));
        subjects.iter_mut().for_each(|s| s.scaling = rules.clone());
    }
    if !problems.is_empty() {
        return Err(crate::input::report(file, text, &problems).into());
    }
    Ok(subjects)
}

/// `[[subjects]]`: each subject as given, its measures checked against plausible adult ranges.
fn listed_subjects(listed: &[SubjectSpec], problems: &mut Vec<String>) -> Vec<Subject> {
    let mut subjects = Vec::new();
    for (k, s) in listed.iter().enumerate() {
        let key = format!("subjects[{k}]");
        if s.label.trim().is_empty() {
            problems.push(format!(
                "{key}.label = \"{}\" is not valid; valid: a non-empty name (it labels the subject's rows)",
                s.label
            ));
        }
        let sex = parse_sex(&s.sex);
        if sex.is_none() {
            problems.push(format!("{key}.sex = \"{}\" is not valid; valid: female, male", s.sex));
        }
        for (name, v) in [("stature_m", s.stature_m), ("mass_kg", s.mass_kg), ("sitting_height_m", s.sitting_height_m)]
        {
            if let Err(e) = Subject::check_measure(&format!("{key}.{name}"), name, v) {
                problems.push(e);
            }
        }
        if s.sitting_height_m >= s.stature_m {
            problems.push(format!(
                "{key}.sitting_height_m = {} is not below stature_m = {}",
                s.sitting_height_m, s.stature_m
            ));
        }
        if let Some(sex) = sex {
            subjects.push(Subject {
                label: s.label.clone(),
                sex,
                stature_m: s.stature_m,
                mass_kg: s.mass_kg,
                sitting_height_m: s.sitting_height_m,
                scaling: Default::default(),
                features: Vec::new(),
            });
        }
    }
    subjects
}

/// Checks `[sample]`'s keys; returns the given normal distributions (female, male) of a `normal` source.
fn check_sample(sample: &SampleSpec, problems: &mut Vec<String>) -> [Option<MultivariateNormal<3>>; 2] {
    if !["ansur2", "ansur2_rows", "nhanes", "normal"].contains(&sample.source.as_str()) {
        problems.push(format!(
            "sample.source = \"{}\" is not valid; valid: ansur2, ansur2_rows, nhanes, normal",
            sample.source
        ));
    }
    let mut given = [None, None];
    if sample.source == "normal" {
        for (k, (name, spec)) in [("female", &sample.female), ("male", &sample.male)].into_iter().enumerate() {
            match spec {
                Some(n) => match n.resolve(&format!("sample.{name}")) {
                    Ok(mvn) => given[k] = Some(mvn),
                    Err(p) => problems.extend(p),
                },
                None => problems.push(format!(
                    "sample.{name} is missing: source = \"normal\" needs mean, sd and correlation per sex"
                )),
            }
        }
    }
    if !["ansur2", "normal"].contains(&sample.source.as_str()) && sample.path.is_none() {
        problems.push(format!(
            "sample.path is missing: source = \"{}\" needs its data file (for example data/nhanes/nhanes_p_demo_bmx_2020.csv or data/ansur2/ANSUR_II_MALE_Public.csv)",
            sample.source
        ));
    }
    if sample.count == 0 {
        problems.push("sample.count = 0 is not valid; valid: 1 or more".into());
    }
    if let Err(e) = crate::input::limits::check_count(
        "sample.count",
        sample.count as f64,
        crate::input::limits::MAX_SUBJECTS,
        "subjects",
        SUBJECT_BYTES,
    ) {
        problems.push(e);
    }
    if !(0.0..=1.0).contains(&sample.female_fraction) {
        problems.push(format!("sample.female_fraction = {} is not valid; valid: 0–1", sample.female_fraction));
    }
    if !DESIGNS.contains(&sample.design.as_str()) {
        problems.push(format!("sample.design = \"{}\" is not valid; valid: {}", sample.design, DESIGNS.join(", ")));
    }
    if let Some(b) = sample.bands {
        if sample.design != "stratified" {
            problems.push(format!("sample.bands is for design = \"stratified\", not \"{}\"", sample.design));
        } else if !(1..=100).contains(&b) || b > sample.count.max(1) {
            problems.push(format!("sample.bands = {b} is not valid; valid: 1–100 and at most sample.count"));
        }
    }
    given
}

/// `sample.truncate`: the stature range (m) between two percentile labels, or every stature.
fn stature_range(sample: &SampleSpec, ansur: &AnsurDerived, problems: &mut Vec<String>) -> Option<(f64, f64)> {
    let Some([lo, hi]) = &sample.truncate else { return Some((f64::NEG_INFINITY, f64::INFINITY)) };
    let mut get = |k: usize, l: &str| match parse_label(l).and_then(|(sex, p)| percentile_subject(ansur, sex, p)) {
        Ok(s) => Some(s.stature_m),
        Err(e) => {
            problems.push(format!("sample.truncate[{k}]: {e}"));
            None
        }
    };
    match (get(0, lo), get(1, hi)) {
        (Some(a), Some(b)) if a >= b => {
            problems.push(format!(
                "sample.truncate = [\"{lo}\", \"{hi}\"] keeps no subject: its lower bound's stature {a:.3} m is not below its upper bound's {b:.3} m; give the shorter percentile first"
            ));
            None
        }
        (Some(a), Some(b)) => Some((a, b)),
        _ => None,
    }
}

/// Draws the `[sample]` inside the stature `range`, from its source.
fn draw_sample(
    sample: &SampleSpec,
    ansur: &AnsurDerived,
    given: &[Option<MultivariateNormal<3>>; 2],
    range: (f64, f64),
    problems: &mut Vec<String>,
) -> Vec<Subject> {
    match sample.source.as_str() {
        "ansur2_rows" => sample_ansur_rows(sample, range, problems),
        "nhanes" => {
            let path = sample.path.as_deref().expect("checked");
            match super::nhanes::read_nhanes(std::path::Path::new(path)) {
                Ok(adults) => sample_nhanes(&adults, ansur, sample, range),
                Err(e) => {
                    problems.push(format!("sample.path = \"{path}\": {e}"));
                    Vec::new()
                }
            }
        }
        _ => {
            let of = |sex: Sex, k: usize| {
                given[k].clone().unwrap_or_else(|| {
                    let st = ansur.for_sex(sex);
                    MultivariateNormal::new(st.mean, st.covariance)
                        .expect("the derived covariance is positive definite")
                })
            };
            let mvns = [of(Sex::Female, 0), of(Sex::Male, 1)];
            sample_normal(&mvns, sample, range)
        }
    }
}

/// Draws `count` rows (with replacement, seeded) of an ANSUR II file inside the stature `range`; the
/// file's name says the sex.
fn sample_ansur_rows(sample: &SampleSpec, range: (f64, f64), problems: &mut Vec<String>) -> Vec<Subject> {
    let path = sample.path.as_deref().expect("checked");
    let sex = if path.to_uppercase().contains("FEMALE") { Sex::Female } else { Sex::Male };
    let rows = match super::ansur::read_ansur(std::path::Path::new(path)) {
        Ok(rows) => rows,
        Err(e) => {
            problems.push(format!("sample.path = \"{path}\": {e}"));
            return Vec::new();
        }
    };
    let rows: Vec<_> = rows.into_iter().filter(|r| r.stature_m >= range.0 && r.stature_m <= range.1).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(sample.seed);
    if rows.is_empty() {
        problems.push(format!("sample.truncate leaves no row of {path} to draw from"));
    }
    (0..if rows.is_empty() { 0 } else { sample.count })
        .map(|k| {
            let r = rows[rng.random_range(0..rows.len())];
            Subject {
                label: format!("{}{k:05}", if sex == Sex::Female { "f" } else { "m" }),
                sex,
                stature_m: r.stature_m,
                mass_kg: r.mass_kg,
                sitting_height_m: r.sitting_height_m,
                scaling: Default::default(),
                features: Vec::new(),
            }
        })
        .collect()
}

/// Draws `count` NHANES adults (each sex's share) by weighted bootstrap, inside the stature range.
fn sample_nhanes(
    adults: &[super::nhanes::NhanesAdult],
    ansur: &AnsurDerived,
    spec: &SampleSpec,
    (lo, hi): (f64, f64),
) -> Vec<Subject> {
    let women = (spec.count as f64 * spec.female_fraction).round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut out = Vec::new();
    for (sex, n) in [(Sex::Female, women), (Sex::Male, spec.count - women)] {
        let in_range: Vec<_> = adults.iter().filter(|a| a.stature_m >= lo && a.stature_m <= hi).copied().collect();
        for mut s in super::nhanes::bootstrap(&in_range, ansur, sex, n, &mut rng) {
            s.label = format!("{}{:05}", if sex == Sex::Female { "f" } else { "m" }, out.len());
            out.push(s);
        }
    }
    out
}

/// Normal scores (independent standard normals, one per body dimension) of `n` draws by `design`:
/// `random` independent draws; `latin_hypercube` one draw in each of `n` equal-probability strata of
/// every score; `sobol` a digitally shifted Sobol sequence continued from `sobol`; `stratified` the
/// stature score spread evenly over `bands` equal-probability bands of the stature range
/// `(p_lo, p_hi)` (in probability), the other scores random. The Cholesky factor is lower triangular, so
/// stature depends on the first score alone and its strata are stature strata.
fn design_scores(
    mvn: &MultivariateNormal<3>,
    design: &str,
    n: usize,
    bands: usize,
    (p_lo, p_hi): (f64, f64),
    rng: &mut ChaCha8Rng,
    sobol: &mut crate::math::sobol::Sobol,
) -> Vec<[f64; 3]> {
    let normal = |rng: &mut ChaCha8Rng| normal_quantile(rng.random::<f64>().clamp(1e-12, 1.0 - 1e-12));
    match design {
        "latin_hypercube" => crate::math::sampling::latin_hypercube(n, 3, rng)
            .iter()
            .map(|u| std::array::from_fn(|k| normal_quantile(u[k])))
            .collect(),
        "sobol" => (0..n).map(|_| sobol.next_point()).map(|u| std::array::from_fn(|k| normal_quantile(u[k]))).collect(),
        "stratified" => (0..n)
            .map(|i| {
                let band = i * bands / n;
                let u = (band as f64 + rng.random::<f64>()) / bands as f64;
                [normal_quantile(p_lo + (p_hi - p_lo) * u), normal(rng), normal(rng)]
            })
            .collect(),
        _ => mvn.sample(n, rng.random()).iter().map(|x| mvn.scores(x)).collect(),
    }
}

/// Draws `count` subjects: each sex's share, from its multivariate normal of (stature, ln mass, sitting
/// height), through the design's normal scores and the Cholesky factor; draws outside the stature range
/// are replaced (rejection; the stratified design draws inside it by construction).
fn sample_normal(mvns: &[MultivariateNormal<3>; 2], spec: &SampleSpec, (lo, hi): (f64, f64)) -> Vec<Subject> {
    let women = (spec.count as f64 * spec.female_fraction).round() as usize;
    let mut out = Vec::with_capacity(spec.count);
    for (sex, n, salt) in [(Sex::Female, women, 0u64), (Sex::Male, spec.count - women, 1u64)] {
        if n == 0 {
            continue;
        }
        let mvn = &mvns[salt as usize];
        let seed = spec.seed.wrapping_mul(2).wrapping_add(salt);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut sobol = crate::math::sobol::Sobol::new(3, Some(seed)).expect("3 dimensions are in the Sobol table");
        // The stature range in probability, for the stratified design.
        let probability = |x: f64| {
            if x.is_finite() {
                super::percentile::normal_cdf((x - mvn.mean[0]) / mvn.sd(0))
            } else if x > 0.0 {
                1.0
            } else {
                0.0
            }
        };
        let range_p = (probability(lo), probability(hi));
        let mut kept = 0;
        let mut round = 0;
        while kept < n && round < 100 {
            round += 1;
            let scores =
                design_scores(mvn, &spec.design, n - kept, spec.bands.unwrap_or(5), range_p, &mut rng, &mut sobol);
            for z in scores {
                let x = mvn.from_scores(&z);
                if kept < n && x[0] >= lo && x[0] <= hi {
                    kept += 1;
                    out.push(Subject {
                        label: format!("{}{:05}", if sex == Sex::Female { "f" } else { "m" }, out.len()),
                        sex,
                        stature_m: x[0],
                        mass_kg: x[1].exp(),
                        sitting_height_m: x[2],
                        scaling: Default::default(),
                        features: Vec::new(),
                    });
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
schema_version = 1
name = "test"
percentiles = ["ansur_F05", "ansur_M95"]

[[subjects]]
label = "a"
sex = "female"
stature_m = 1.62
mass_kg = 61.0
sitting_height_m = 0.85

[sample]
source = "ansur2"
count = 40
female_fraction = 0.5
design = "latin_hypercube"
seed = 3
truncate = ["F05", "M95"]
"#;

    #[test]
    fn a_population_file_expands_into_subjects_reproducibly() {
        let a = load_population("p.toml", GOOD).unwrap();
        assert_eq!(a.len(), 1 + 2 + 40);
        let b = load_population("p.toml", GOOD).unwrap();
        assert_eq!(a, b, "same seed, same population");
        let c = load_population("p.toml", &GOOD.replace("seed = 3", "seed = 4")).unwrap();
        assert_ne!(a, c, "another seed, another population");
        let f05 = &a[1];
        let m95 = &a[2];
        assert!(a[3..].iter().all(|s| s.stature_m >= f05.stature_m && s.stature_m <= m95.stature_m));
        assert_eq!(a[3..].iter().filter(|s| s.sex == Sex::Female).count(), 20);
    }

    #[test]
    fn a_normal_population_given_in_the_file_is_validated() {
        let file = |sd: &str, r: &str| {
            format!(
                "schema_version = 1\nname = \"n\"\n[sample]\nsource = \"normal\"\ncount = 10\nfemale_fraction = 0.5\ndesign = \"random\"\nseed = 1\n[sample.female]\nmean = [1.63, 4.2, 0.857]\nsd = {sd}\ncorrelation = {r}\n[sample.male]\nmean = [1.76, 4.44, 0.918]\nsd = [0.069, 0.165, 0.036]\ncorrelation = [[1, 0.47, 0.78], [0.47, 1, 0.4], [0.78, 0.4, 1]]\n"
            )
        };
        let ok = load_population(
            "n.toml",
            &file("[0.064, 0.16, 0.033]", "[[1, 0.53, 0.76], [0.53, 1, 0.4], [0.76, 0.4, 1]]"),
        )
        .unwrap();
        assert_eq!(ok.len(), 10);
        let negative = load_population(
            "n.toml",
            &file("[0.064, -0.16, 0.033]", "[[1, 0.53, 0.76], [0.53, 1, 0.4], [0.76, 0.4, 1]]"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            negative.contains("sample.female.sd[1] = -0.16 is not valid; valid: a standard deviation > 0"),
            "{negative}"
        );
        let not_pd = load_population(
            "n.toml",
            &file("[0.064, 0.16, 0.033]", "[[1, 0.99, -0.99], [0.99, 1, 0.99], [-0.99, 0.99, 1]]"),
        )
        .unwrap_err()
        .to_string();
        assert!(not_pd.contains("sample.female.correlation: the covariance is not positive definite"), "{not_pd}");
    }

    #[test]
    fn every_problem_of_a_bad_population_file_is_reported_with_its_key() {
        let bad = GOOD
            .replace("sex = \"female\"", "sex = \"other\"")
            .replace("\"ansur_M95\"]\n\n[[", "\"ansur_M150\"]\n\n[[")
            .replace("female_fraction = 0.5", "female_fraction = 1.5")
            .replace("mass_kg = 61.0", "mass_kg = -61.0")
            .replacen("label = \"", "label = \" \" # was \"", 1);
        let err = load_population("p.toml", &bad).unwrap_err().to_string();
        assert!(err.contains("5 problem(s)"), "{err}");
        assert!(err.contains("subjects[0].label = \" \" is not valid; valid: a non-empty name"), "{err}");
        assert!(err.contains("subjects[0].sex = \"other\" is not valid; valid: female, male"), "{err}");
        assert!(err.contains("subjects[0].mass_kg = -61 is not valid; valid: 30–250"), "{err}");
        assert!(err.contains("percentiles[1]: \"ansur_M150\": the percentile must be between 0 and 100"), "{err}");
        assert!(err.contains("sample.female_fraction = 1.5 is not valid; valid: 0–1"), "{err}");
        for located in [
            "line 8: subjects[0].sex",
            "line 10: subjects[0].mass_kg",
            "line 4: percentiles[1]",
            "line 16: sample.female_fraction",
        ] {
            assert!(err.contains(located), "{located} in {err}");
        }
        let unknown =
            load_population("p.toml", &GOOD.replace("seed = 3", "seed = 3\ncolour = 1")).unwrap_err().to_string();
        assert!(
            unknown.starts_with("p.toml: TOML parse error at line") && unknown.contains("unknown field `colour`"),
            "{unknown}"
        );
    }
}
