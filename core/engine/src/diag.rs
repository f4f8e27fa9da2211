//! Load-time problems, each pinned to a file, line and column.
//!
//! The loader keeps going after the first problem so that `tines validate` can list
//! every mistake in a tree at once, the way a compiler does.

use std::fmt;
use std::path::{Path, PathBuf};

/// A position in a source file; line and column start at 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Pos {
    pub file: u32,
    pub line: u32,
    pub col: u32,
}

/// One problem found while loading.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Diagnostic {
    pub file: PathBuf,
    pub line: u32,
    pub col: u32,
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Line 0: no place in a file (a command-line flag, named in `file`).
        if self.line == 0 {
            return write!(f, "{}: {}", self.file.display(), self.message);
        }
        write!(
            f,
            "{}:{}:{}: {}",
            self.file.display(),
            self.line,
            self.col,
            self.message
        )
    }
}

/// Every problem of one load, in the order found.
#[derive(Clone, Debug, Default)]
pub struct LoadError {
    pub diagnostics: Vec<Diagnostic>,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for LoadError {}

/// The files of one load and the problems found in them.
#[derive(Debug, Default)]
pub struct Sources {
    files: Vec<PathBuf>,
    /// Each file's text, kept so that a script error can point inside a YAML string.
    texts: Vec<Option<std::sync::Arc<str>>>,
    pub(crate) diags: Vec<Diagnostic>,
    seen: std::collections::HashSet<Diagnostic>,
    /// Every `error` call, repeats included.
    reported: usize,
}

impl Sources {
    pub fn add_file(&mut self, path: &Path) -> u32 {
        self.files.push(path.to_path_buf());
        self.texts.push(None);
        (self.files.len() - 1) as u32
    }

    pub(crate) fn set_text(&mut self, file: u32, text: &str) {
        if let Some(t) = self.texts.get_mut(file as usize) {
            *t = Some(text.into());
        }
    }

    pub(crate) fn text(&self, file: u32) -> Option<std::sync::Arc<str>> {
        self.texts.get(file as usize).cloned().flatten()
    }

    pub fn path(&self, file: u32) -> &Path {
        &self.files[file as usize]
    }

    pub fn error(&mut self, pos: Pos, message: impl Into<String>) {
        let file = self
            .files
            .get(pos.file as usize)
            .cloned()
            .unwrap_or_default();
        let d = Diagnostic {
            file,
            line: pos.line.max(1),
            col: pos.col.max(1),
            message: message.into(),
        };
        // One report per cause: the same problem at the same place (a tree reached
        // through several SubTrees) is said once.
        self.reported += 1;
        if self.seen.insert(d.clone()) {
            self.diags.push(d);
        }
    }

    /// Problems found so far (to tell whether one step added any).
    pub fn error_count(&self) -> usize {
        // Repeats folded into one report still count: a step that hit a known problem
        // again has failed too.
        self.reported
    }

    pub fn has_errors(&self) -> bool {
        !self.diags.is_empty()
    }

    pub fn into_error(self) -> LoadError {
        LoadError {
            diagnostics: self.diags,
        }
    }

    pub fn location(&self, pos: Pos) -> String {
        format!("{}:{}:{}", self.path(pos.file).display(), pos.line, pos.col)
    }
}

/// The known name closest to `name`, if it is close enough to be a likely typo.
pub fn nearest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = name.to_ascii_lowercase();
    known
        .into_iter()
        .map(|k| {
            let kl = k.to_ascii_lowercase();
            // A name cut short (`acquire` for `acquire_one`) is as likely as a typo.
            let d = if kl.len() > lower.len() && kl.starts_with(&lower) && lower.len() >= 3 {
                1
            } else {
                edit_distance(&lower, &kl)
            };
            (d, k)
        })
        .filter(|(d, k)| *d <= (k.len().max(name.len()) / 3).max(2))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_names_only() {
        let known = ["Sequence", "Fallback", "RetryUntilSuccessful"];
        assert_eq!(nearest("Sequnce", known), Some("Sequence"));
        assert_eq!(
            nearest("retryuntilsuccesful", known),
            Some("RetryUntilSuccessful")
        );
        assert_eq!(nearest("Banana", known), None);
    }
}
