//! Tokens to a syntax tree, with BehaviorTree.CPP 4.10's precedence.
//!
//! A Pratt parser over the same binding powers as BT.CPP's: assignment (lowest, not
//! associative), the ternary `?:`, `||`, `&&`, comparisons (chainable: `1 < x < 3`
//! means `1 < x && x < 3`), `|` and `^`, `&`, `+ - ..`, `* /`, then the prefix
//! operators `- ! ~`. Statements are separated by `;` (BT.CPP also accepts them with no
//! separator, and so does this parser).

use super::lexer::{tokenize, Op, Tok};
use super::Span;

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Lit {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum UnOp {
    Neg,
    Not,
    BitNot,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Concat,
    BitAnd,
    BitOr,
    BitXor,
    And,
    Or,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CmpOp {
    Eq,
    Ne,
    Lt,
    Gt,
    Le,
    Ge,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum AssignOp {
    /// `:=` creates the entry if needed.
    Create,
    /// `=` needs an entry that exists.
    Existing,
    Add,
    Sub,
    Mul,
    Div,
}

/// A syntax tree node; `span` covers the whole expression, `op` the operator token.
#[derive(Clone, Debug)]
pub(crate) struct Ast {
    pub span: Span,
    pub kind: AstKind,
}

#[derive(Clone, Debug)]
pub(crate) enum AstKind {
    Lit(Lit),
    Name(String),
    Unary(UnOp, Span, Box<Ast>),
    Binary(BinOp, Span, Box<Ast>, Box<Ast>),
    /// `a < b <= c`: operands and the operators between them.
    Compare(Vec<Ast>, Vec<(CmpOp, Span)>),
    Ternary(Box<Ast>, Box<Ast>, Box<Ast>),
    Assign(AssignOp, Span, Box<Ast>, Box<Ast>),
}

/// A parse error: what, and where in the script.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SyntaxError {
    pub span: Span,
    pub message: String,
}

const ASSIGN_BP: i32 = 2;
const TERNARY_BP: i32 = 4;
const COMPARE_BP: i32 = 10;
const PREFIX_BP: i32 = 20;

fn left_bp(t: &Tok) -> i32 {
    use Op::*;
    match t {
        Tok::Op(ColonEq | Eq | PlusEq | MinusEq | StarEq | SlashEq) => ASSIGN_BP,
        Tok::Op(Question) => TERNARY_BP,
        Tok::Op(PipePipe) => 6,
        Tok::Op(AmpAmp) => 8,
        Tok::Op(EqEq | BangEq | Less | Greater | LessEq | GreaterEq) => COMPARE_BP,
        Tok::Op(Pipe | Caret) => 12,
        Tok::Op(Amp) => 14,
        Tok::Op(Plus | Minus | DotDot) => 16,
        Tok::Op(Star | Slash) => 18,
        _ => -1,
    }
}

fn compare_op(t: &Tok) -> Option<CmpOp> {
    Some(match t {
        Tok::Op(Op::EqEq) => CmpOp::Eq,
        Tok::Op(Op::BangEq) => CmpOp::Ne,
        Tok::Op(Op::Less) => CmpOp::Lt,
        Tok::Op(Op::Greater) => CmpOp::Gt,
        Tok::Op(Op::LessEq) => CmpOp::Le,
        Tok::Op(Op::GreaterEq) => CmpOp::Ge,
        _ => return None,
    })
}

fn assign_op(t: &Tok) -> Option<AssignOp> {
    Some(match t {
        Tok::Op(Op::ColonEq) => AssignOp::Create,
        Tok::Op(Op::Eq) => AssignOp::Existing,
        Tok::Op(Op::PlusEq) => AssignOp::Add,
        Tok::Op(Op::MinusEq) => AssignOp::Sub,
        Tok::Op(Op::StarEq) => AssignOp::Mul,
        Tok::Op(Op::SlashEq) => AssignOp::Div,
        _ => return None,
    })
}

fn binary_op(t: &Tok) -> Option<BinOp> {
    use Op::*;
    Some(match t {
        Tok::Op(Plus) => BinOp::Add,
        Tok::Op(Minus) => BinOp::Sub,
        Tok::Op(Star) => BinOp::Mul,
        Tok::Op(Slash) => BinOp::Div,
        Tok::Op(DotDot) => BinOp::Concat,
        Tok::Op(Amp) => BinOp::BitAnd,
        Tok::Op(Pipe) => BinOp::BitOr,
        Tok::Op(Caret) => BinOp::BitXor,
        Tok::Op(AmpAmp) => BinOp::And,
        Tok::Op(PipePipe) => BinOp::Or,
        _ => return None,
    })
}

/// Scripts nested deeper than this (parentheses, prefix operators, chained operators)
/// are refused rather than risking the stack.
pub(crate) const MAX_NESTING: usize = 256;

struct Parser {
    toks: Vec<(Tok, Span)>,
    at: usize,
    depth: usize,
}

type PResult = Result<Ast, SyntaxError>;

/// Parses every statement of `src`. An empty script is an error, as in BT.CPP.
pub(crate) fn parse(src: &str) -> Result<Vec<Ast>, SyntaxError> {
    let mut p = Parser {
        toks: tokenize(src),
        at: 0,
        depth: 0,
    };
    let mut out = Vec::new();
    while !p.at_end() {
        if p.peek() == &Tok::Op(Op::Semi) {
            p.at += 1;
            continue;
        }
        out.push(p.expr(0)?);
    }
    if out.is_empty() {
        return Err(SyntaxError {
            span: p.span(),
            message: "the script is empty".into(),
        });
    }
    Ok(out)
}

impl Parser {
    fn peek(&self) -> &Tok {
        &self.toks[self.at].0
    }

    fn span(&self) -> Span {
        self.toks[self.at].1
    }

    fn at_end(&self) -> bool {
        self.peek() == &Tok::End
    }

    fn bump(&mut self) -> (Tok, Span) {
        let t = self.toks[self.at].clone();
        if !self.at_end() {
            self.at += 1;
        }
        t
    }

    fn error(&self, message: String) -> SyntaxError {
        SyntaxError {
            span: self.span(),
            message,
        }
    }

    fn found(&self) -> String {
        match self.peek() {
            Tok::End => "the end of the script".into(),
            Tok::Int(_) | Tok::Real(_) => "a number".into(),
            Tok::Str(_) => "a string".into(),
            Tok::Bool(b) => format!("`{b}`"),
            Tok::Ident(n) => format!("`{n}`"),
            Tok::Op(o) => format!("`{}`", o.text()),
            Tok::Error(e) => (*e).into(),
        }
    }

    fn expr(&mut self, min_bp: i32) -> PResult {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(self.error(format!("the script nests deeper than {MAX_NESTING} levels")));
        }
        let r = self.expr_inner(min_bp);
        self.depth -= 1;
        r
    }

    fn expr_inner(&mut self, min_bp: i32) -> PResult {
        let mut left = self.prefix()?;
        // Each operator in a chain (`a + b + c`) nests the tree one level deeper on the
        // left: counted with the parentheses, so checking and running stay shallow.
        let mut chain = 0;
        loop {
            chain += 1;
            if self.depth + chain > MAX_NESTING {
                return Err(
                    self.error(format!("the script nests deeper than {MAX_NESTING} levels"))
                );
            }
            let bp = left_bp(self.peek());
            if bp < 0 || bp < min_bp {
                return Ok(left);
            }
            if let Some(op) = assign_op(self.peek()) {
                let (_, op_span) = self.bump();
                let right = self.expr(0)?;
                let span = left.span.to(right.span);
                // Not associative: the loop ends after one assignment.
                return Ok(Ast {
                    span,
                    kind: AstKind::Assign(op, op_span, Box::new(left), Box::new(right)),
                });
            }
            if self.peek() == &Tok::Op(Op::Question) {
                self.bump();
                let then = self.expr(0)?;
                if self.peek() != &Tok::Op(Op::Colon) {
                    return Err(self.error(format!(
                        "expected `:` of the `? :` operator, found {}",
                        self.found()
                    )));
                }
                self.bump();
                let other = self.expr(TERNARY_BP)?;
                let span = left.span.to(other.span);
                return Ok(Ast {
                    span,
                    kind: AstKind::Ternary(Box::new(left), Box::new(then), Box::new(other)),
                });
            }
            if compare_op(self.peek()).is_some() {
                let mut operands = vec![left];
                let mut ops = Vec::new();
                while let Some(op) = compare_op(self.peek()) {
                    let (_, s) = self.bump();
                    ops.push((op, s));
                    operands.push(self.expr(COMPARE_BP + 1)?);
                }
                let span = operands[0].span.to(operands[operands.len() - 1].span);
                left = Ast {
                    span,
                    kind: AstKind::Compare(operands, ops),
                };
                continue;
            }
            let op = binary_op(self.peek()).expect("every infix token has an operator");
            let (_, op_span) = self.bump();
            let right = self.expr(bp + 1)?;
            let span = left.span.to(right.span);
            left = Ast {
                span,
                kind: AstKind::Binary(op, op_span, Box::new(left), Box::new(right)),
            };
        }
    }

    fn prefix(&mut self) -> PResult {
        let (tok, span) = self.toks[self.at].clone();
        let unary = match tok {
            Tok::Op(Op::Minus) => Some(UnOp::Neg),
            Tok::Op(Op::Bang) => Some(UnOp::Not),
            Tok::Op(Op::Tilde) => Some(UnOp::BitNot),
            _ => None,
        };
        if let Some(op) = unary {
            self.bump();
            let operand = self.expr(PREFIX_BP)?;
            return Ok(Ast {
                span: span.to(operand.span),
                kind: AstKind::Unary(op, span, Box::new(operand)),
            });
        }
        let kind = match tok {
            Tok::Op(Op::LParen) => {
                self.bump();
                let inner = self.expr(0)?;
                if self.peek() != &Tok::Op(Op::RParen) {
                    return Err(self.error(format!(
                        "expected `)` to close the `(` at offset {}, found {}",
                        span.start,
                        self.found()
                    )));
                }
                let (_, close) = self.bump();
                return Ok(Ast {
                    span: span.to(close),
                    kind: inner.kind,
                });
            }
            Tok::Int(v) => AstKind::Lit(Lit::Int(v)),
            Tok::Real(v) => AstKind::Lit(Lit::Float(v)),
            Tok::Bool(v) => AstKind::Lit(Lit::Bool(v)),
            Tok::Str(s) => AstKind::Lit(Lit::Str(s)),
            Tok::Ident(n) => AstKind::Name(n),
            Tok::Error(e) => return Err(self.error(format!("cannot read {e}"))),
            _ => {
                return Err(self.error(format!(
                    "expected a value (a number, 'string', entry name or `(`), found {}",
                    self.found()
                )))
            }
        };
        self.bump();
        Ok(Ast { span, kind })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(a: &Ast) -> String {
        match &a.kind {
            AstKind::Lit(Lit::Int(v)) => v.to_string(),
            AstKind::Lit(Lit::Float(v)) => format!("{v:?}"),
            AstKind::Lit(Lit::Bool(v)) => v.to_string(),
            AstKind::Lit(Lit::Str(s)) => format!("'{s}'"),
            AstKind::Name(n) => n.clone(),
            AstKind::Unary(op, _, x) => format!("({op:?} {})", shape(x)),
            AstKind::Binary(op, _, l, r) => format!("({op:?} {} {})", shape(l), shape(r)),
            AstKind::Compare(xs, ops) => {
                let mut s = format!("(cmp {}", shape(&xs[0]));
                for (i, (op, _)) in ops.iter().enumerate() {
                    s += &format!(" {op:?} {}", shape(&xs[i + 1]));
                }
                s + ")"
            }
            AstKind::Ternary(c, t, e) => format!("(? {} {} {})", shape(c), shape(t), shape(e)),
            AstKind::Assign(op, _, l, r) => format!("({op:?} {} {})", shape(l), shape(r)),
        }
    }

    fn one(src: &str) -> String {
        let v = parse(src).unwrap_or_else(|e| panic!("{src}: {e:?}"));
        v.iter().map(shape).collect::<Vec<_>>().join("; ")
    }

    #[test]
    fn precedence_matches_bt_cpp() {
        assert_eq!(one("5 - 2 + 1"), "(Add (Sub 5 2) 1)");
        assert_eq!(one("12 / 3 * 2"), "(Mul (Div 12 3) 2)");
        assert_eq!(one("2 + 3 * 4 - 1"), "(Sub (Add 2 (Mul 3 4)) 1)");
        assert_eq!(one("6 | 3 & 5"), "(BitOr 6 (BitAnd 3 5))");
        assert_eq!(one("false || true && true"), "(Or false (And true true))");
        assert_eq!(one("-x * 2"), "(Mul (Neg x) 2)");
        assert_eq!(one("!a == b"), "(cmp (Not a) Eq b)");
        assert_eq!(one("1 < 2 < 3"), "(cmp 1 Lt 2 Lt 3)");
        assert_eq!(one("a == b && c"), "(And (cmp a Eq b) c)");
        assert_eq!(one("A != -1"), "(cmp A Ne (Neg 1))");
        assert_eq!(one("a ? b : c ? d : e"), "(? a b (? c d e))");
        assert_eq!(
            one("x := y > 1 ? 'a' : 'b'"),
            "(Create x (? (cmp y Gt 1) 'a' 'b'))"
        );
        assert_eq!(one("a:=1;;; b:=2;;"), "(Create a 1); (Create b 2)");
        assert_eq!(one("a:=1 b:=2"), "(Create a 1); (Create b 2)");
        assert_eq!(one("A .. ' ' .. B"), "(Concat (Concat A ' ') B)");
        assert_eq!(one("'65'..'66'"), "(Concat '65' '66')");
        assert_eq!(one("65..66"), "(Concat 65 66)");
        assert_eq!(one("x += 2 * 3"), "(Add x (Mul 2 3))");
        assert_eq!(one("0x100 + 0X10"), "(Add 256 16)");
        assert_eq!(one("3.14e-2"), "0.0314");
        assert_eq!(one("3e2"), "300.0");
        assert_eq!(one("@root := 1"), "(Create @root 1)");
    }

    #[test]
    fn malformed_scripts_are_refused_with_a_position() {
        for (src, at) in [
            ("0X100g", 0),
            ("0X100.", 0),
            ("3foo", 0),
            ("65.", 0),
            ("65.43foo", 0),
            ("'hello", 0),
            ("0x", 0),
            ("0xG", 0),
            ("3e", 0),
            ("3e+", 0),
            ("", 0),
            ("   ", 3),
            ("\t\n\r", 3),
            ("a := (1 + 2", 11),
            ("a := 1 +", 8),
            ("x ? 1", 5),
            ("a := 1 # 2", 7),
        ] {
            let e = parse(src).expect_err(src);
            assert_eq!(e.span.start, at, "{src}: {e:?}");
        }
    }

    #[test]
    fn a_large_invalid_script_is_refused_not_a_crash() {
        // BT.CPP issue 923: garbage with control and non-ASCII bytes, ten times over.
        let mut src = String::new();
        for _ in 0..10 {
            src += "+6e66>6666.6+66\r6>6;6e62=6+6e66>66666'; en';o';o'; en'; ";
            src += "\u{7f}n\u{7f}r;6.6+66.H>6+6\u{80}6\u{1e};@e66";
        }
        let e = parse(&src).expect_err("invalid");
        assert!(e.span.end as usize <= src.len() && src.is_char_boundary(e.span.start as usize));
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let src = "(".repeat(10_000) + "1" + &")".repeat(10_000);
        assert!(parse(&src).is_err());
        let src = "-".repeat(10_000) + "1";
        assert!(parse(&src).is_err());
        let src = vec!["a"; 100_000].join(" + ");
        assert!(parse(&src).is_err());
        let src = vec!["a"; 100].join(" + ");
        assert!(parse(&src).is_ok());
    }
}
