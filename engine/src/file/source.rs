//! Source files, spans and diagnostics located as file:line:col with an excerpt.

use std::fmt;
use std::path::{Path, PathBuf};

/// Index of a file in a [`Sources`] map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FileId(pub u32);

/// A byte range in one source file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Span {
    pub file: FileId,
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub fn new(file: FileId, start: usize, end: usize) -> Self {
        Span {
            file,
            start: start as u32,
            end: end as u32,
        }
    }

    /// The same range `by` bytes further on (a span parsed from text embedded at `by`).
    pub fn shifted(self, by: u32) -> Span {
        Span {
            start: self.start + by,
            end: self.end + by,
            ..self
        }
    }

    /// A sub-range, `offset` bytes in from this span's start.
    pub fn sub(self, offset: usize, len: usize) -> Span {
        let start = (self.start as usize + offset).min(self.end as usize);
        Span::new(
            self.file,
            start,
            (start + len.max(1)).min(self.end as usize).max(start),
        )
    }
}

pub struct SourceFile {
    pub path: PathBuf,
    pub text: String,
    line_starts: Vec<usize>,
}

impl SourceFile {
    fn new(path: PathBuf, text: String) -> Self {
        let line_starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        SourceFile {
            path,
            text,
            line_starts,
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        // A span may end inside a multi-byte character: count it from the character's start.
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.line_starts.partition_point(|&s| s <= offset) - 1;
        let start = self.line_starts[line];
        let col = self.text[start..offset].chars().count() + 1;
        (line + 1, col)
    }

    fn line_text(&self, line: usize) -> &str {
        let start = self.line_starts[line - 1];
        let end = self
            .line_starts
            .get(line)
            .map(|e| e - 1)
            .unwrap_or(self.text.len());
        self.text[start..end].trim_end_matches('\r')
    }
}

/// Every file read while loading a tree (the tree file, its includes, rig files).
#[derive(Default)]
pub struct Sources {
    files: Vec<SourceFile>,
}

impl Sources {
    pub fn add(&mut self, path: impl Into<PathBuf>, text: String) -> FileId {
        self.files.push(SourceFile::new(path.into(), text));
        FileId(self.files.len() as u32 - 1)
    }

    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }

    pub fn find(&self, path: &Path) -> Option<FileId> {
        self.files
            .iter()
            .position(|f| f.path == path)
            .map(|i| FileId(i as u32))
    }

    pub fn text(&self, span: Span) -> &str {
        let f = self.get(span.file);
        f.text
            .get(span.start as usize..span.end as usize)
            .unwrap_or("")
    }
}

/// An error (or note) about a place in a file.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Diagnostic {
    pub span: Span,
    pub message: String,
    /// A suggestion ("did you mean `PreTouchClose`?") or explanation.
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn new(span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            span,
            message: message.into(),
            help: None,
        }
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// Renders the diagnostic like a compiler does:
    ///
    /// ```text
    /// error: unknown node kind `Sequense`
    ///   --> trees/demo.ron:12:9
    ///    |
    /// 12 |         Sequense([
    ///    |         ^^^^^^^^
    ///    = help: did you mean `Sequence`?
    /// ```
    pub fn render(&self, sources: &Sources) -> String {
        let f = sources.get(self.span.file);
        let (line, col) = f.line_col(self.span.start as usize);
        let text = f.line_text(line);
        let (end_line, end_col) = f.line_col(self.span.end as usize);
        let width = if end_line == line {
            end_col.saturating_sub(col).max(1)
        } else {
            text.chars().count().saturating_sub(col - 1).max(1)
        };
        let gutter = line.to_string().len();
        let pad = " ".repeat(gutter);
        // Keep tabs in the marker line so it lines up under the excerpt.
        let lead: String = text
            .chars()
            .take(col - 1)
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        let mut out = format!(
            "error: {}\n{pad}--> {}:{line}:{col}\n{pad} |\n{line} | {text}\n{pad} | {lead}{}\n",
            self.message,
            f.path.display(),
            "^".repeat(width)
        );
        if let Some(h) = &self.help {
            out.push_str(&format!("{pad} = help: {h}\n"));
        }
        out
    }

    /// `file:line:col: message` on one line.
    pub fn short(&self, sources: &Sources) -> String {
        let f = sources.get(self.span.file);
        let (line, col) = f.line_col(self.span.start as usize);
        format!("{}:{line}:{col}: {}", f.path.display(), self.message)
    }
}

/// All the errors found in a set of files.
#[derive(Debug)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    pub fn render(&self, sources: &Sources) -> String {
        let mut out = String::new();
        for d in &self.0 {
            out.push_str(&d.render(sources));
            out.push('\n');
        }
        let n = self.0.len();
        out.push_str(&format!("{n} error{}\n", if n == 1 { "" } else { "s" }));
        out
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Names in `candidates` close to `name` (for "did you mean" hints), best first.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let lower = name.to_lowercase();
    let mut best: Vec<(usize, &str)> = candidates
        .into_iter()
        .map(|c| (edit_distance(&lower, &c.to_lowercase()), c))
        .filter(|(d, c)| {
            let c = c.to_lowercase();
            // Close in spelling, or an abbreviation of it (`secs` for `seconds`).
            *d <= (c.len().max(name.len()) / 3).max(1)
                || (lower.len() >= 3
                    && (c.starts_with(&lower) || *d == c.len().abs_diff(lower.len())))
        })
        .collect();
    best.sort();
    best.dedup_by(|a, b| a.1 == b.1);
    match best.as_slice() {
        [] => None,
        [(_, one)] => Some(format!("did you mean `{one}`?")),
        [(_, a), (_, b), ..] => Some(format!("did you mean `{a}` or `{b}`?")),
    }
}

/// Edit distance on characters, counting a swap of two neighbours as one edit
/// (optimal string alignment): `Retyr` is one edit from `Retry`.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            d[i][j] = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d[i][j] = d[i][j].min(d[i - 2][j - 2] + 1);
            }
        }
    }
    d[a.len()][b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based_in_characters() {
        let mut s = Sources::default();
        let id = s.add("t.ron", "ab\n  éx\n".into());
        let f = s.get(id);
        assert_eq!(f.line_col(0), (1, 1));
        assert_eq!(f.line_col(3), (2, 1));
        assert_eq!(f.line_col(7), (2, 4), "é is one column");
        assert_eq!(
            f.line_col(6),
            (2, 3),
            "an offset inside é counts from its start"
        );
    }

    #[test]
    fn suggestions_find_near_names() {
        let c = ["Sequence", "Fallback", "Parallel"];
        assert_eq!(suggest("Sequense", c).unwrap(), "did you mean `Sequence`?");
        assert_eq!(suggest("sequence", c).unwrap(), "did you mean `Sequence`?");
        assert!(suggest("Grasp", c).is_none());
        assert_eq!(suggest("Para", c).unwrap(), "did you mean `Parallel`?");
        assert_eq!(
            suggest("secs", ["seconds", "name"]).unwrap(),
            "did you mean `seconds`?"
        );
    }

    #[test]
    fn render_points_at_the_span() {
        let mut s = Sources::default();
        let id = s.add("t.ron", "(\n    Sequense([])\n)".into());
        let d = Diagnostic::new(Span::new(id, 6, 14), "unknown node kind `Sequense`");
        let r = d.render(&s);
        assert!(r.contains("--> t.ron:2:5"), "{r}");
        assert!(
            r.contains("2 |     Sequense([])\n  |     ^^^^^^^^\n"),
            "{r}"
        );
    }
}
