//! Script text to tokens, each with the byte range it came from.
//!
//! The token set is BehaviorTree.CPP 4.10's: single-quoted strings, decimal and hex
//! integers, reals with a fraction or an exponent, `true`/`false`, identifiers (which may
//! start with `@` for the root blackboard), and the operators of its grammar. A malformed
//! number (`3foo`, `65.`, `0x`) is one error token, as there.

use super::Span;

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tok {
    Int(i64),
    Real(f64),
    Str(String),
    Bool(bool),
    Ident(String),
    Op(Op),
    End,
    /// Text the lexer could not read, with why.
    Error(&'static str),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Op {
    Plus,
    Minus,
    Star,
    Slash,
    DotDot,
    Amp,
    Pipe,
    Caret,
    Tilde,
    Bang,
    AmpAmp,
    PipePipe,
    EqEq,
    BangEq,
    Less,
    Greater,
    LessEq,
    GreaterEq,
    ColonEq,
    Eq,
    PlusEq,
    MinusEq,
    StarEq,
    SlashEq,
    Question,
    Colon,
    LParen,
    RParen,
    Semi,
}

impl Op {
    pub(crate) fn text(self) -> &'static str {
        use Op::*;
        match self {
            Plus => "+",
            Minus => "-",
            Star => "*",
            Slash => "/",
            DotDot => "..",
            Amp => "&",
            Pipe => "|",
            Caret => "^",
            Tilde => "~",
            Bang => "!",
            AmpAmp => "&&",
            PipePipe => "||",
            EqEq => "==",
            BangEq => "!=",
            Less => "<",
            Greater => ">",
            LessEq => "<=",
            GreaterEq => ">=",
            ColonEq => ":=",
            Eq => "=",
            PlusEq => "+=",
            MinusEq => "-=",
            StarEq => "*=",
            SlashEq => "/=",
            Question => "?",
            Colon => ":",
            LParen => "(",
            RParen => ")",
            Semi => ";",
        }
    }
}

fn two_char(a: u8, b: u8) -> Option<Op> {
    use Op::*;
    Some(match (a, b) {
        (b'.', b'.') => DotDot,
        (b'&', b'&') => AmpAmp,
        (b'|', b'|') => PipePipe,
        (b'=', b'=') => EqEq,
        (b'!', b'=') => BangEq,
        (b'<', b'=') => LessEq,
        (b'>', b'=') => GreaterEq,
        (b':', b'=') => ColonEq,
        (b'+', b'=') => PlusEq,
        (b'-', b'=') => MinusEq,
        (b'*', b'=') => StarEq,
        (b'/', b'=') => SlashEq,
        _ => return None,
    })
}

fn one_char(c: u8) -> Option<Op> {
    use Op::*;
    Some(match c {
        b'+' => Plus,
        b'-' => Minus,
        b'*' => Star,
        b'/' => Slash,
        b'&' => Amp,
        b'|' => Pipe,
        b'^' => Caret,
        b'~' => Tilde,
        b'!' => Bang,
        b'<' => Less,
        b'>' => Greater,
        b'=' => Eq,
        b'?' => Question,
        b':' => Colon,
        b'(' => LParen,
        b')' => RParen,
        b';' => Semi,
        _ => return None,
    })
}

fn ident_start(c: u8) -> bool {
    c.is_ascii_alphabetic() || c == b'_' || c == b'@'
}

fn ident_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// Splits `src` into tokens; the last is always `End`.
pub(crate) fn tokenize(src: &str) -> Vec<(Tok, Span)> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if matches!(c, b' ' | b'\t' | b'\n' | b'\r') {
            i += 1;
            continue;
        }
        let start = i;
        let tok = if c == b'\'' {
            match src[i + 1..].find('\'') {
                Some(len) => {
                    i += len + 2;
                    Tok::Str(src[start + 1..i - 1].to_owned())
                }
                None => {
                    i = b.len();
                    Tok::Error("a string that is never closed (strings are written 'like this')")
                }
            }
        } else if c.is_ascii_digit() {
            number(src, &mut i)
        } else if ident_start(c) {
            i += 1;
            while i < b.len() && ident_char(b[i]) {
                i += 1;
            }
            match &src[start..i] {
                "true" => Tok::Bool(true),
                "false" => Tok::Bool(false),
                s => Tok::Ident(s.to_owned()),
            }
        } else if let Some(op) = b.get(i + 1).and_then(|&n| two_char(c, n)) {
            i += 2;
            Tok::Op(op)
        } else if let Some(op) = one_char(c) {
            i += 1;
            Tok::Op(op)
        } else {
            // One whole character, so the span never splits a UTF-8 sequence.
            i += src[i..].chars().next().map_or(1, char::len_utf8);
            Tok::Error("a character that is not part of the script language")
        };
        out.push((
            tok,
            Span {
                start: start as u32,
                end: i as u32,
            },
        ));
    }
    out.push((
        Tok::End,
        Span {
            start: b.len() as u32,
            end: b.len() as u32,
        },
    ));
    out
}

/// Skips the rest of a malformed number so that it is reported as one token.
fn eat_garbage(b: &[u8], i: &mut usize) {
    while *i < b.len() && (ident_char(b[*i]) || b[*i] == b'.') {
        *i += 1;
    }
}

fn number(src: &str, i: &mut usize) -> Tok {
    let b = src.as_bytes();
    let start = *i;
    if b[start] == b'0' && matches!(b.get(start + 1), Some(b'x' | b'X')) {
        *i += 2;
        let digits = *i;
        while *i < b.len() && b[*i].is_ascii_hexdigit() {
            *i += 1;
        }
        if *i == digits {
            eat_garbage(b, i);
            return Tok::Error("a hex number with no digits after 0x");
        }
        if *i < b.len() && (b[*i] == b'.' || ident_char(b[*i])) {
            eat_garbage(b, i);
            return Tok::Error("a malformed hex number");
        }
        return match i64::from_str_radix(&src[digits..*i], 16) {
            Ok(v) => Tok::Int(v),
            Err(_) => Tok::Error("a hex number too large for 64 bits"),
        };
    }
    while *i < b.len() && b[*i].is_ascii_digit() {
        *i += 1;
    }
    let mut real = false;
    if *i < b.len() && b[*i] == b'.' {
        match b.get(*i + 1) {
            // `65..` is the integer 65 then the `..` operator.
            Some(b'.') => {}
            Some(d) if d.is_ascii_digit() => {
                real = true;
                *i += 1;
                while *i < b.len() && b[*i].is_ascii_digit() {
                    *i += 1;
                }
            }
            _ => {
                *i += 1;
                eat_garbage(b, i);
                return Tok::Error("a number ending in `.` (write 65.0 or 65)");
            }
        }
    }
    if *i < b.len() && matches!(b[*i], b'e' | b'E') {
        real = true;
        *i += 1;
        if *i < b.len() && matches!(b[*i], b'+' | b'-') {
            *i += 1;
        }
        if !(*i < b.len() && b[*i].is_ascii_digit()) {
            eat_garbage(b, i);
            return Tok::Error("a number whose exponent has no digits");
        }
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
    }
    if *i < b.len() && ident_start(b[*i]) {
        eat_garbage(b, i);
        return Tok::Error("a number followed by letters");
    }
    let text = &src[start..*i];
    if real {
        match text.parse::<f64>() {
            Ok(v) => Tok::Real(v),
            Err(_) => Tok::Error("a malformed number"),
        }
    } else {
        match text.parse::<i64>() {
            Ok(v) => Tok::Int(v),
            Err(_) => Tok::Error("an integer too large for 64 bits"),
        }
    }
}
