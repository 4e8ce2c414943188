//! Every key of every input file has an entry in the docs: the keys are found by asking the parsers
//! themselves (a key the parser does not know is refused with the fields it expects, table by table,
//! recursively from a shipped example of each kind of file), and each must appear in backticks in the
//! key reference, `docs/keys.md`. A key added to a parser without a line there fails here.

mod common;
use std::collections::BTreeSet;

const PROBE: &str = "zz_probe";

/// A file kind's parser: `Err` with its message for text it refuses.
type Parser<'a> = &'a dyn Fn(&str) -> Result<(), String>;

/// A step into a TOML document: a table's key, or the first table of an array of tables.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    First,
}

/// What the parser says of a table at a path given an unknown key.
enum Probe {
    /// A table of these fields.
    Fields(Vec<String>),
    /// An array of tables (probe its first).
    Array,
    /// Not a table of fixed fields (a value, or a map of free names).
    Other,
}

/// The fields of `unknown field `zz_probe`, expected one of `a`, `b`` (or `expected `a``).
fn expected_fields(message: &str) -> Option<Vec<String>> {
    let at = message.find(&format!("unknown field `{PROBE}`"))?;
    let rest = &message[at..];
    let Some(list) = rest.find("expected") else { return Some(vec![]) };
    let line = rest[list..].lines().next().unwrap_or("");
    Some(line.split('`').skip(1).step_by(2).map(str::to_string).collect())
}

/// `doc` with the probe key inserted at `path` (tables made where missing; a value there replaced by a
/// table; an array of tables' first table used, or one made).
fn probed(doc: &toml::Table, path: &[Step]) -> toml::Table {
    let mut doc = doc.clone();
    insert_probe(&mut doc, path);
    doc
}

fn insert_probe(table: &mut toml::Table, path: &[Step]) {
    use toml::Value;
    match path {
        [] => {
            table.insert(PROBE.into(), Value::Integer(1));
        }
        [Step::Key(k), Step::First, rest @ ..] => {
            let entry = table.entry(k.clone()).or_insert_with(|| Value::Array(vec![]));
            if !entry.as_array().is_some_and(|a| a.first().is_some_and(Value::is_table)) {
                *entry = Value::Array(vec![Value::Table(toml::Table::new())]);
            }
            insert_probe(entry.as_array_mut().unwrap()[0].as_table_mut().unwrap(), rest)
        }
        [Step::Key(k), rest @ ..] => {
            let entry = table.entry(k.clone()).or_insert_with(|| Value::Table(toml::Table::new()));
            if !entry.is_table() {
                *entry = Value::Table(toml::Table::new());
            }
            insert_probe(entry.as_table_mut().unwrap(), rest)
        }
        [Step::First, ..] => unreachable!("a first table follows its key"),
    }
}

fn probe(parse: Parser, doc: &toml::Table, path: &[Step]) -> Probe {
    let text = toml::to_string(&probed(doc, path)).unwrap();
    let Err(message) = parse(&text) else { return Probe::Other };
    if let Some(fields) = expected_fields(&message) {
        return Probe::Fields(fields);
    }
    if message.contains("expected a sequence") || message.contains("expected an array") {
        return Probe::Array;
    }
    Probe::Other
}

/// Every key path (`seat.design.kind`) the parser knows, from the example `text`.
fn keys(parse: Parser, text: &str) -> BTreeSet<String> {
    let doc: toml::Table = toml::from_str(text).unwrap();
    let mut found = BTreeSet::new();
    let mut queue: Vec<Vec<Step>> = vec![vec![]];
    while let Some(path) = queue.pop() {
        if path.len() > 8 {
            continue;
        }
        let fields = match probe(parse, &doc, &path) {
            Probe::Fields(f) => f,
            Probe::Array => {
                let mut p = path.clone();
                p.push(Step::First);
                if let Probe::Fields(_) = probe(parse, &doc, &p) {
                    queue.push(p);
                }
                continue;
            }
            Probe::Other => continue,
        };
        let name: Vec<String> = path
            .iter()
            .filter_map(|s| match s {
                Step::Key(k) => Some(k.clone()),
                Step::First => None,
            })
            .collect();
        for f in fields {
            found.insert(name.iter().cloned().chain([f.clone()]).collect::<Vec<_>>().join("."));
            let mut p = path.clone();
            p.push(Step::Key(f));
            queue.push(p);
        }
    }
    found
}

/// Every word of the key reference (`docs/keys.md`) that stands in backticks (`a.b`, `x = 1` and `[t]`
/// give their names).
fn documented() -> BTreeSet<String> {
    let files = [common::repo_root().join("docs/keys.md")];
    let mut words = BTreeSet::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let mut code =
            text.split("```").enumerate().filter(|(i, _)| i % 2 == 1).map(|(_, b)| b.to_string()).collect::<Vec<_>>();
        code.extend(text.split('`').skip(1).step_by(2).map(str::to_string));
        for span in code {
            for w in span.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
                if !w.is_empty() {
                    words.insert(w.to_string());
                }
            }
        }
    }
    words
}

fn shipped(path: &str) -> String {
    std::fs::read_to_string(common::repo_root().join(path)).unwrap()
}

fn err(r: anyhow::Result<impl Sized>) -> Result<(), String> {
    r.map(|_| ()).map_err(|e| format!("{e:#}"))
}

#[test]
fn every_key_of_every_input_file_is_in_the_docs() {
    let root = common::repo_root();
    let folder = |f: &str| root.join(f).display().to_string();
    let sweep = |t: &str| err(ridesweep::sweep::spec::parse_sweep(&folder("sweeps/probe.toml"), t));
    let calibration = |t: &str| err(ridesweep::calibrate::spec::parse_calibration(&folder("sweeps/probe.toml"), t));
    let diagnosis = |t: &str| err(ridesweep::diagnose::spec::parse_diagnosis(&folder("sweeps/probe.toml"), t));
    let population = |t: &str| err(ridesweep::population::load_population(&folder("populations/probe.toml"), t));
    let bench = |t: &str| err(ridesweep::gapbench::spec::parse_bench(&folder("sweeps/probe.toml"), t));
    let kinds: [(&str, Parser, Vec<&str>); 5] = [
        (
            "sweep",
            &sweep,
            vec![
                "sweeps/quickstart.toml",
                "sweeps/seat_design.toml",
                "sweeps/road_class_c.toml",
                "sweeps/sine_dwell_seed000.toml",
                "sweeps/combined_xz.toml",
                "sweeps/measured.toml",
                "sweeps/vehicle_pullaway.toml",
                "sweeps/population.toml",
                "sweeps/seed000_test_matrix.toml",
            ],
        ),
        ("calibration", &calibration, vec!["sweeps/calibrate_seed000.toml", "sweeps/calibrate_reference.toml"]),
        ("diagnosis", &diagnosis, vec!["sweeps/diagnose_seed000.toml"]),
        ("population", &population, vec!["populations/ansur_mixed.toml"]),
        ("benchmark", &bench, vec!["sweeps/gapbench_smoke.toml"]),
    ];
    let words = documented();
    let mut missing = Vec::new();
    let mut total = 0;
    for (kind, parse, examples) in kinds {
        let mut all = BTreeSet::new();
        for example in examples {
            all.extend(keys(parse, &shipped(example)));
        }
        // The excitation kinds, each with its own keys, through a sweep's [excitation].
        if kind == "sweep" {
            // A combined excitation's only keys are `kind` and `parts` (each part one of the others).
            all.extend(["excitation.kind".to_string(), "excitation.parts (combined)".to_string()]);
            for k in ridesweep::excitation::KINDS.into_iter().filter(|k| *k != "combined") {
                let text = shipped("sweeps/quickstart.toml");
                let mut doc: toml::Table = toml::from_str(&text).unwrap();
                let mut table = toml::Table::new();
                table.insert("kind".into(), toml::Value::String(k.into()));
                doc.insert("excitation".into(), toml::Value::Table(table));
                let Probe::Fields(fields) = probe(parse, &doc, &[Step::Key("excitation".into())]) else {
                    panic!("excitation kind {k}: the parser named no fields")
                };
                all.extend(fields.into_iter().map(|f| format!("excitation.{f} ({k})")));
            }
        }
        if std::env::var_os("RIDESWEEP_PRINT_KEYS").is_some() {
            all.iter().for_each(|k| eprintln!("KEY {kind}: {k}"));
        }
        total += all.len();
        for key in all {
            let leaf = key.split(' ').next().unwrap().rsplit('.').next().unwrap().to_string();
            if !words.contains(&leaf) {
                missing.push(format!("{kind}: {key}"));
            }
        }
    }
    assert!(total > 80, "the probe found only {total} keys");
    assert!(
        missing.is_empty(),
        "{} of {total} keys have no entry in docs/keys.md:\n{}",
        missing.len(),
        missing.join("\n")
    );
}
