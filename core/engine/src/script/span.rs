//! Where a character of a YAML string value was written in the file.
//!
//! The YAML reader gives each scalar the position where it starts; a script error
//! points at a token inside it. The raw scalar is walked from that position alongside
//! the decoded value (escapes, `''`, line folding and block indentation are what can
//! differ), so the column is the token's own, in plain, quoted and block scalars alike.
//! If the walk ever loses step, the scalar's start is the answer: never a wrong spot.

use crate::diag::Pos;

/// The position of byte `offset` of `value`, a string scalar starting at `start` in
/// `text` (the file's contents).
pub(crate) fn locate(text: &str, start: Pos, value: &str, offset: usize) -> Pos {
    walk(text, start, value, offset).unwrap_or(start)
}

fn walk(text: &str, start: Pos, value: &str, offset: usize) -> Option<Pos> {
    let begin = byte_at(text, start.line, start.col)?;
    let src = &text[begin..];
    let (style, mut sp) = match src.as_bytes().first()? {
        b'"' => (Style::Double, 1),
        b'\'' => (Style::Single, 1),
        // Block scalars: the content starts on the line after the indicator.
        b'|' | b'>' => (Style::Plain, src.find('\n')? + 1),
        _ => (Style::Plain, 0),
    };
    let mut found = None;
    for (vi, c) in value.char_indices() {
        loop {
            let (dc, len) = decode(&src[sp..], style)?;
            if dc == Some(c) {
                if vi >= offset && found.is_none() {
                    found = Some(sp);
                }
                sp += len;
                break;
            }
            let raw = src[sp..].chars().next()?;
            if !raw.is_whitespace() && dc.is_some() {
                return None;
            }
            sp += len;
        }
        if found.is_some() {
            break;
        }
    }
    // An offset at the very end (an unexpected end of script) points just past it.
    let at = found.unwrap_or(sp);
    let before = &src[..at];
    let newlines = before.matches('\n').count() as u32;
    Some(if newlines == 0 {
        Pos {
            col: start.col + before.chars().count() as u32,
            ..start
        }
    } else {
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Pos {
            file: start.file,
            line: start.line + newlines,
            col: before[line_start..].chars().count() as u32 + 1,
        }
    })
}

#[derive(Clone, Copy)]
enum Style {
    Plain,
    Single,
    Double,
}

/// The value character the source at `s` stands for (None: nothing, as a line-break
/// escape), and how many source bytes it takes.
fn decode(s: &str, style: Style) -> Option<(Option<char>, usize)> {
    let c = s.chars().next()?;
    Some(match (style, c) {
        (Style::Single, '\'') if s[1..].starts_with('\'') => (Some('\''), 2),
        (Style::Double, '\\') => {
            let e = s[1..].chars().next()?;
            let simple = match e {
                'n' => Some('\n'),
                't' | '\t' => Some('\t'),
                'r' => Some('\r'),
                '0' => Some('\0'),
                'a' => Some('\x07'),
                'b' => Some('\x08'),
                'e' => Some('\x1b'),
                'f' => Some('\x0c'),
                'v' => Some('\x0b'),
                ' ' => Some(' '),
                '"' => Some('"'),
                '/' => Some('/'),
                '\\' => Some('\\'),
                'N' => Some('\u{85}'),
                '_' => Some('\u{a0}'),
                'L' => Some('\u{2028}'),
                'P' => Some('\u{2029}'),
                _ => None,
            };
            if let Some(ch) = simple {
                (Some(ch), 1 + e.len_utf8())
            } else {
                let n = match e {
                    'x' => 2,
                    'u' => 4,
                    'U' => 8,
                    '\n' => return Some((None, 2)),
                    _ => return None,
                };
                let hex = s.get(2..2 + n)?;
                let ch = char::from_u32(u32::from_str_radix(hex, 16).ok()?)?;
                (Some(ch), 2 + n)
            }
        }
        _ => (Some(c), c.len_utf8()),
    })
}

/// Byte index of 1-based (line, col), col counted in characters.
fn byte_at(text: &str, line: u32, col: u32) -> Option<usize> {
    let mut at = 0;
    for _ in 1..line {
        at += text[at..].find('\n')? + 1;
    }
    let rest = &text[at..];
    let skip = rest
        .char_indices()
        .nth(col.saturating_sub(1) as usize)
        .map_or(rest.len(), |(i, _)| i);
    Some(at + skip)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pos(line: u32, col: u32) -> Pos {
        Pos { file: 0, line, col }
    }

    #[test]
    fn plain_quoted_and_block_scalars() {
        let text = "a:\n  code: x := 1 + y\n";
        assert_eq!(locate(text, pos(2, 9), "x := 1 + y", 9), pos(2, 18));
        let text = "code: \"x := \\\"1\\\" + y\"\n";
        assert_eq!(locate(text, pos(1, 7), "x := \"1\" + y", 11), pos(1, 21));
        let text = "code: 'it''s + y'\n";
        assert_eq!(locate(text, pos(1, 7), "it's + y", 7), pos(1, 16));
        let text = "code: |\n  a := 1\n  b := a ? 2\n";
        assert_eq!(
            locate(text, pos(1, 7), "a := 1\nb := a ? 2\n", 14),
            pos(3, 10)
        );
        let text = "code: >\n  a := 1;\n  b := 2\n";
        assert_eq!(locate(text, pos(1, 7), "a := 1; b := 2\n", 8), pos(3, 3));
        let text = "k: \"é + ü\"\n";
        assert_eq!(locate(text, pos(1, 4), "é + ü", "é + ".len()), pos(1, 9));
    }

    #[test]
    fn a_mismatch_falls_back_to_the_start() {
        let text = "code: something else\n";
        assert_eq!(locate(text, pos(1, 7), "x := 1", 3), pos(1, 7));
        assert_eq!(locate("", pos(9, 9), "x", 0), pos(9, 9));
    }
}
