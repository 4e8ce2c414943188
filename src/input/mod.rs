//! Input files: where a key sits in TOML text, so that every semantic problem names its line.
//!
//! Problems are written as `key.path[index].leaf = value is not valid …` (or `key.path: …`); `locate`
//! prefixes each with the line of the deepest part of that path that the text spells out. The bounds
//! on sizes that a file can set are in [`limits`]; delimited text files are read by [`table`], Parquet
//! files by [`parquet`].

pub mod limits;
pub mod parquet;
pub mod table;

/// The 1-based line of `path` (for example `sample.female.sd[1]` or `subjects[2].mass_kg`) in the TOML
/// `text`: the line of its deepest key found, its table header, or `None` when not even the first part
/// is there (a key left at its default).
pub fn line_of(text: &str, path: &str) -> Option<usize> {
    let parts: Vec<String> = split_path(path);
    let mut table: Vec<String> = Vec::new();
    let mut counters: std::collections::HashMap<String, usize> = Default::default();
    let mut best: Option<(usize, usize)> = None;
    let mut consider = |depth: usize, line: usize| {
        if depth > 0 && best.is_none_or(|(d, _)| depth > d) {
            best = Some((depth, line));
        }
    };
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('#') || line.is_empty() {
            continue;
        }
        if let Some(name) = line.strip_prefix("[[").and_then(|l| l.split("]]").next()) {
            let name = name.trim().to_string();
            let n = counters.entry(name.clone()).or_insert(0);
            table = split_path(&format!("{name}[{n}]"));
            *n += 1;
            consider(matching(&parts, &table), i + 1);
        } else if let Some(name) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
            table = split_path(name.trim());
            consider(matching(&parts, &table), i + 1);
        } else if let Some((key, _)) = line.split_once('=') {
            let mut full = table.clone();
            full.extend(split_path(key.trim()));
            consider(matching(&parts, &full), i + 1);
        }
    }
    best.map(|(_, line)| line)
}

/// `a.b[2].c` → `["a", "b", "[2]", "c"]`.
fn split_path(path: &str) -> Vec<String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let mut rest = part.trim();
        while let Some(open) = rest.find('[') {
            if open > 0 {
                out.push(rest[..open].trim_matches('"').to_string());
            }
            let close = rest[open..].find(']').map_or(rest.len(), |c| open + c + 1);
            out.push(rest[open..close].to_string());
            rest = &rest[close..];
        }
        if !rest.is_empty() {
            out.push(rest.trim_matches('"').to_string());
        }
    }
    out
}

/// How many leading parts of `want` the candidate `have` spells out (0 unless `have` is a prefix of
/// `want`, indices aside: a key holding an array matches its elements).
fn matching(want: &[String], have: &[String]) -> usize {
    if have.len() > want.len() || have.iter().zip(want).any(|(h, w)| h != w) {
        return 0;
    }
    have.len()
}

/// Prefixes each problem with its line: `file: N problem(s):` then `line L, key …` per problem.
pub fn report(file: &str, text: &str, problems: &[String]) -> InputProblems {
    let lines: Vec<String> = problems
        .iter()
        .map(|p| {
            let key = p.split([' ', ':']).next().unwrap_or("");
            match line_of(text, key) {
                Some(line) => format!("line {line}: {p}"),
                None => p.clone(),
            }
        })
        .collect();
    InputProblems { file: file.to_string(), problems: lines, unparsed: false }
}

/// Every problem found in one input file, each with its line where the key is found: the error of a
/// file that does not validate (the Python package raises it as `ValidationError` with `.problems`).
#[derive(Debug, Clone, PartialEq)]
pub struct InputProblems {
    pub file: String,
    pub problems: Vec<String>,
    /// The file did not parse into its tables: its one problem is the TOML parser's message.
    pub unparsed: bool,
}

impl std::fmt::Display for InputProblems {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.unparsed {
            return write!(f, "{}: {}", self.file, self.problems.join("\n"));
        }
        write!(f, "{}: {} problem(s):\n  - {}", self.file, self.problems.len(), self.problems.join("\n  - "))
    }
}

impl std::error::Error for InputProblems {}

/// A TOML file that does not parse into its tables: the parser's message (which shows the line) as
/// the file's one problem.
pub fn toml_error(file: &str, error: toml::de::Error) -> InputProblems {
    InputProblems { file: file.to_string(), problems: vec![error.to_string().trim_end().to_string()], unparsed: true }
}

/// The value named `name` under `key`, if given and valid: a bad name is pushed to `problems` (with the
/// valid names `by_name` lists) and gives `None`.
pub fn by_name_or<T>(
    name: Option<&str>,
    key: &str,
    by_name: fn(&str) -> Result<T, String>,
    problems: &mut Vec<String>,
) -> Option<T> {
    by_name(name?).map_err(|e| problems.push(format!("{key}: {e}"))).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "schema_version = 1\npercentiles = [\"F05\", \"M150\"]\n\n[[subjects]]\nlabel = \"a\"\nmass_kg = 61.0\n\n[[subjects]]\nlabel = \"b\"\nmass_kg = -1.0\n\n[sample]\ncount = 3\n\n[sample.female]\nsd = [0.1, -0.2, 0.3]\n";

    #[test]
    fn keys_are_found_in_tables_arrays_of_tables_and_arrays() {
        assert_eq!(line_of(TEXT, "schema_version"), Some(1));
        assert_eq!(line_of(TEXT, "percentiles[1]"), Some(2));
        assert_eq!(line_of(TEXT, "subjects[1].mass_kg"), Some(10));
        assert_eq!(line_of(TEXT, "subjects[0].mass_kg"), Some(6));
        assert_eq!(line_of(TEXT, "sample.count"), Some(13));
        assert_eq!(line_of(TEXT, "sample.female.sd[1]"), Some(16));
        assert_eq!(line_of(TEXT, "sample.design"), Some(12), "a missing key points at its table");
        assert_eq!(line_of(TEXT, "output.rate"), None);
    }

    #[test]
    fn report_prefixes_lines() {
        let problems =
            report("p.toml", TEXT, &["subjects[1].mass_kg = -1 is not valid".into(), "the population is empty".into()]);
        assert_eq!(problems.problems.len(), 2);
        let r = problems.to_string();
        assert!(r.contains("p.toml: 2 problem(s)") && r.contains("line 10: subjects[1].mass_kg = -1"), "{r}");
        assert!(r.contains("  - the population is empty"), "{r}");
    }
}
