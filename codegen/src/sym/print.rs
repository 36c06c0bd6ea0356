//! Readable text and LaTeX printing of expressions.
//!
//! Both printers write the expression tree (a subexpression shared in the graph is printed at
//! each use) with the fewest parentheses that keep the reading unambiguous under the usual
//! precedences (sum < product < power < atom):
//!
//! - a sum prints its terms in canonical (id) order with the numeric constant last; when that
//!   order starts with a negative term, the first positive term is moved to the front
//!   (`y - x`, not `-x + y`); a negative term prints as a subtraction;
//! - a product prints its coefficient first, then the factors; factors with a negative numeric
//!   exponent go to one denominator (`a*b/(c*d)`, LaTeX `\frac{a b}{c d}`), and a coefficient
//!   whose reciprocal is a small integer goes there too (`m*v^2/2`);
//! - `x^0.5` prints as `sqrt(x)`, `x^-1` alone as `1/x`;
//! - numbers print as integers when integral, else in Rust's shortest round-trip form (`0.1`,
//!   `1.5e-7`; LaTeX `1.5 \cdot 10^{-7}`).
//!
//! Output depends only on the arena's contents and the expression: it is deterministic.

use super::{Arena, ExprId, Func, Node, VarId};

const SUM: u8 = 1;
const PROD: u8 = 2;
const POW: u8 = 3;
const ATOM: u8 = 4;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Style {
    Text,
    Latex,
}

struct Printer<'a> {
    arena: &'a Arena,
    style: Style,
    name: &'a dyn Fn(VarId) -> String,
}

/// One printed subexpression and the precedence of its outermost operator.
struct Piece {
    text: String,
    prec: u8,
}

impl Arena {
    /// Readable text: `2*x*y - sin(psi)/r0 + 3`, `x^2`, `sqrt(a + b)`.
    pub fn display(&self, e: ExprId) -> String {
        let name = |v: VarId| self.var_name(v).to_string();
        Printer { arena: self, style: Style::Text, name: &name }.expr(e).text
    }

    /// LaTeX, with the symbol of each variable given by `name` (for example
    /// `|v| latex_symbol(arena.var_name(v))`).
    pub fn latex(&self, e: ExprId, name: impl Fn(VarId) -> String) -> String {
        Printer { arena: self, style: Style::Latex, name: &name }.expr(e).text
    }

    /// LaTeX with the default symbols of [`latex_symbol`].
    pub fn latex_default(&self, e: ExprId) -> String {
        self.latex(e, |v| latex_symbol(self.var_name(v)))
    }
}

impl Printer<'_> {
    fn latex(&self) -> bool {
        self.style == Style::Latex
    }

    /// `e` as a piece to be placed where precedence `min` is needed: parenthesised if lower.
    fn wrapped(&self, e: ExprId, min: u8) -> String {
        let p = self.expr(e);
        self.paren(p, min)
    }

    fn paren(&self, p: Piece, min: u8) -> String {
        if p.prec >= min {
            p.text
        } else if self.latex() {
            format!("\\left({}\\right)", p.text)
        } else {
            format!("({})", p.text)
        }
    }

    fn expr(&self, e: ExprId) -> Piece {
        let a = self.arena;
        match a.node(e) {
            Node::Num(b) => {
                let c = f64::from_bits(*b);
                let text = self.number(c);
                let prec = if c < 0.0 {
                    SUM
                } else if text.contains(' ') {
                    PROD
                } else {
                    ATOM
                };
                Piece { text, prec }
            }
            Node::Var(v) => Piece { text: (self.name)(*v), prec: ATOM },
            Node::Add(ts) => self.sum(ts),
            Node::Mul(fs) => {
                let (c, rest) = match a.as_num(fs[0]) {
                    Some(c) => (c, &fs[1..]),
                    None => (1.0, &fs[..]),
                };
                if c < 0.0 {
                    Piece { text: format!("-{}", self.product(-c, rest).text), prec: SUM }
                } else {
                    self.product(c, rest)
                }
            }
            Node::Pow(_, x) if a.as_num(*x).is_some_and(|k| k < 0.0) => self.product(1.0, &[e]),
            Node::Pow(b, x) => self.power(*b, *x),
            Node::Func(f, x) => self.func(*f, *x),
            Node::Table(t, x) => {
                let name = &a.table(*t).name;
                let arg = self.expr(*x).text;
                let text = if self.latex() {
                    format!("\\operatorname{{{}}}\\left({arg}\\right)", name.replace('_', "\\_"))
                } else {
                    format!("{name}({arg})")
                };
                Piece { text, prec: ATOM }
            }
        }
    }

    /// Splits a term into (is negative, printed absolute value).
    fn signed_term(&self, t: ExprId) -> (bool, String) {
        let a = self.arena;
        match a.node(t) {
            Node::Num(b) if f64::from_bits(*b) < 0.0 => (true, self.number(-f64::from_bits(*b))),
            Node::Mul(fs) if a.as_num(fs[0]).is_some_and(|c| c < 0.0) => {
                let c = a.as_num(fs[0]).unwrap_or(1.0);
                (true, self.product(-c, &fs[1..]).text)
            }
            _ => (false, self.wrapped(t, PROD)),
        }
    }

    fn sum(&self, ts: &[ExprId]) -> Piece {
        let a = self.arena;
        let mut order: Vec<ExprId> = ts.iter().copied().filter(|&t| a.as_num(t).is_none()).collect();
        order.extend(ts.iter().copied().filter(|&t| a.as_num(t).is_some()));
        let terms: Vec<(bool, String)> = order.iter().map(|&t| self.signed_term(t)).collect();
        let mut idx: Vec<usize> = (0..terms.len()).collect();
        if terms[0].0
            && let Some(p) = terms.iter().position(|t| !t.0)
        {
            idx.remove(p);
            idx.insert(0, p);
        }
        let mut text = String::new();
        for (n, &i) in idx.iter().enumerate() {
            let (neg, body) = &terms[i];
            match (n, neg) {
                (0, true) => text.push('-'),
                (0, false) => {}
                (_, true) => text.push_str(" - "),
                (_, false) => text.push_str(" + "),
            }
            text.push_str(body);
        }
        Piece { text, prec: SUM }
    }

    /// `c * factors` with `c >= 0`, negative powers in a denominator.
    fn product(&self, c: f64, factors: &[ExprId]) -> Piece {
        let a = self.arena;
        let mut num: Vec<Piece> = Vec::new();
        let mut den: Vec<Piece> = Vec::new();
        // A coefficient 1/n (n a small integer) is written as a denominator n.
        let r = 1.0 / c;
        let c_in_den = c != 0.0 && c.fract() != 0.0 && r.fract() == 0.0 && r <= 1e6 && 1.0 / r == c;
        if c_in_den {
            den.push(Piece { text: self.number(r), prec: ATOM });
        } else if c != 1.0 {
            let text = self.number(c);
            let prec = if text.contains(' ') { PROD } else { ATOM };
            num.push(Piece { text, prec });
        }
        for &f in factors {
            match a.node(f) {
                Node::Pow(b, x) if a.as_num(*x).is_some_and(|k| k < 0.0) => {
                    let k = -a.as_num(*x).unwrap_or(-1.0);
                    den.push(self.power_k(*b, k));
                }
                _ => num.push(self.expr(f)),
            }
        }
        let sep = if self.latex() { " " } else { "*" };
        let join = |ps: Vec<Piece>| -> String {
            let strs: Vec<String> = ps.into_iter().map(|p| self.paren(p, PROD + 1)).collect();
            strs.join(sep)
        };
        // A lone factor needs no parentheses at product level (`(a + b)/c` still gets them).
        let join_top = |mut ps: Vec<Piece>, latex_frac: bool| -> String {
            if latex_frac && ps.len() == 1 { ps.pop().map(|p| p.text).unwrap_or_default() } else { join(ps) }
        };
        if den.is_empty() {
            if num.is_empty() {
                return Piece { text: "1".into(), prec: ATOM };
            }
            if num.len() == 1 {
                return num.pop().unwrap_or(Piece { text: String::new(), prec: ATOM });
            }
            return Piece { text: join(num), prec: PROD };
        }
        if self.latex() {
            let n = if num.is_empty() { "1".to_string() } else { join_top(num, true) };
            let d = join_top(den, true);
            return Piece { text: format!("\\frac{{{n}}}{{{d}}}"), prec: ATOM };
        }
        let n = if num.is_empty() { "1".to_string() } else { join(num) };
        let d = if den.len() == 1 && den[0].prec >= POW {
            den.pop().map(|p| p.text).unwrap_or_default()
        } else {
            format!("({})", join(den))
        };
        Piece { text: format!("{n}/{d}"), prec: PROD }
    }

    /// `b^k` for a positive number `k` (a denominator entry).
    fn power_k(&self, b: ExprId, k: f64) -> Piece {
        if k == 1.0 {
            return self.expr(b);
        }
        if k == 0.5 {
            return self.sqrt(b);
        }
        let base = self.base(b, k);
        let text =
            if self.latex() { format!("{base}^{{{}}}", self.number(k)) } else { format!("{base}^{}", self.number(k)) };
        Piece { text, prec: POW }
    }

    fn sqrt(&self, b: ExprId) -> Piece {
        let inner = self.expr(b).text;
        let text = if self.latex() { format!("\\sqrt{{{inner}}}") } else { format!("sqrt({inner})") };
        Piece { text, prec: ATOM }
    }

    /// The base of a power; in LaTeX `\sin^{2}` style is handled by the caller.
    fn base(&self, b: ExprId, _k: f64) -> String {
        let p = self.expr(b);
        // A number with an exponent part is a product in LaTeX, and `x^y^z` reads ambiguously.
        self.paren(p, ATOM)
    }

    fn power(&self, b: ExprId, x: ExprId) -> Piece {
        let a = self.arena;
        if let Some(k) = a.as_num(x) {
            if k == 0.5 {
                return self.sqrt(b);
            }
            // LaTeX writes integer powers of named functions as \sin^{2}\left(x\right).
            if self.latex()
                && k > 0.0
                && k.fract() == 0.0
                && let Node::Func(f, arg) = a.node(b)
                && let Some(cmd) = latex_func_command(*f)
            {
                let arg = self.expr(*arg).text;
                let text = format!("{cmd}^{{{}}}\\left({arg}\\right)", self.number(k));
                return Piece { text, prec: ATOM };
            }
            return self.power_k(b, k);
        }
        let base = self.base(b, f64::NAN);
        let text = if self.latex() {
            format!("{base}^{{{}}}", self.expr(x).text)
        } else {
            format!("{base}^{}", self.wrapped(x, ATOM))
        };
        Piece { text, prec: POW }
    }

    fn func(&self, f: Func, x: ExprId) -> Piece {
        let arg = self.expr(x).text;
        if !self.latex() {
            return Piece { text: format!("{}({arg})", f.name()), prec: ATOM };
        }
        let text = match f {
            Func::Exp => return Piece { text: format!("e^{{{arg}}}"), prec: POW },
            Func::Abs => format!("\\left|{arg}\\right|"),
            _ => match latex_func_command(f) {
                Some(cmd) => format!("{cmd}\\left({arg}\\right)"),
                None => {
                    let name = match f {
                        Func::Heaviside => "H",
                        other => other.name(),
                    };
                    format!("\\operatorname{{{name}}}\\left({arg}\\right)")
                }
            },
        };
        Piece { text, prec: ATOM }
    }

    fn number(&self, c: f64) -> String {
        if c.is_nan() {
            return if self.latex() { "\\mathrm{NaN}".into() } else { "NaN".into() };
        }
        if c.is_infinite() {
            let s = if c > 0.0 { "" } else { "-" };
            return if self.latex() { format!("{s}\\infty") } else { format!("{s}inf") };
        }
        if c.fract() == 0.0 && c.abs() < 1e15 {
            return format!("{}", c as i64);
        }
        let s = format!("{c:?}");
        if self.latex()
            && let Some((m, e)) = s.split_once('e')
        {
            return format!("{m} \\cdot 10^{{{e}}}");
        }
        s
    }
}

/// The LaTeX command of a function that has one (`\sin`), which also takes `\sin^{2}`.
fn latex_func_command(f: Func) -> Option<&'static str> {
    match f {
        Func::Sin => Some("\\sin"),
        Func::Cos => Some("\\cos"),
        Func::Tan => Some("\\tan"),
        Func::Tanh => Some("\\tanh"),
        Func::Atan => Some("\\arctan"),
        Func::Ln => Some("\\ln"),
        _ => None,
    }
}

const GREEK: [&str; 35] = [
    "alpha",
    "beta",
    "gamma",
    "delta",
    "epsilon",
    "varepsilon",
    "zeta",
    "eta",
    "theta",
    "vartheta",
    "iota",
    "kappa",
    "lambda",
    "mu",
    "nu",
    "xi",
    "pi",
    "rho",
    "sigma",
    "tau",
    "upsilon",
    "phi",
    "varphi",
    "chi",
    "psi",
    "omega",
    "Gamma",
    "Delta",
    "Theta",
    "Lambda",
    "Xi",
    "Pi",
    "Sigma",
    "Phi",
    "Psi",
];

fn greek(s: &str) -> Option<String> {
    (GREEK.contains(&s) || s == "Omega").then(|| format!("\\{s}"))
}

/// A subscript's LaTeX: Greek names as letters, longer words upright.
fn latex_sub(s: &str) -> String {
    if let Some(g) = greek(s) {
        g
    } else if s.len() > 2 && s.chars().all(|c| c.is_ascii_alphabetic()) {
        format!("\\mathrm{{{s}}}")
    } else {
        s.to_string()
    }
}

/// The default LaTeX symbol of a variable name:
/// - a suffix `_d` is a time derivative, `_dd` a second one: `y_d -> \dot{y}`,
///   `psi_dd -> \ddot{\psi}`;
/// - Greek names become letters: `gamma -> \gamma`;
/// - the part after the first `_` is a subscript, as are trailing digits and, for names of two
///   or three letters, everything after the first letter: `k_y -> k_{y}`, `r0 -> r_{0}`,
///   `ky -> k_{y}`, `ky2 -> k_{y2}`, `beta1 -> \beta_{1}`, `m_car -> m_{\mathrm{car}}`;
/// - other longer names are upright: `mass -> \mathrm{mass}`.
pub fn latex_symbol(name: &str) -> String {
    let (base, accent) = if let Some(b) = name.strip_suffix("_dd") {
        (b, Some("\\ddot"))
    } else if let Some(b) = name.strip_suffix("_d") {
        (b, Some("\\dot"))
    } else {
        (name, None)
    };
    let (main, explicit_sub) = match base.split_once('_') {
        Some((m, s)) => (m, Some(s)),
        None => (base, None),
    };
    let (main, tail): (String, Option<String>) = if greek(main).is_some() || main.chars().count() <= 1 {
        (main.to_string(), None)
    } else {
        let digits_at = main.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        let (letters, digits) = main.split_at(digits_at);
        let short = (2..=3).contains(&letters.chars().count()) && letters.chars().all(|c| c.is_ascii_alphabetic());
        if short && greek(letters).is_none() {
            // ky2 -> k_{y2}
            let first = letters.chars().next().map_or(0, |c| c.len_utf8());
            (letters[..first].to_string(), Some(format!("{}{digits}", &letters[first..])))
        } else if !letters.is_empty() && !digits.is_empty() {
            // r0 -> r_{0}, beta1 -> \beta_{1}, mass2 -> \mathrm{mass}_{2}
            (letters.to_string(), Some(digits.to_string()))
        } else {
            (main.to_string(), None)
        }
    };
    let head = match greek(&main) {
        Some(g) => g,
        None if main.chars().count() <= 1 => main.clone(),
        None => format!("\\mathrm{{{}}}", main.replace('_', "\\_")),
    };
    let head = match accent {
        Some(a) => format!("{a}{{{head}}}"),
        None => head,
    };
    let subs: Vec<String> = tail.iter().map(|t| latex_sub(t)).chain(explicit_sub.map(latex_sub)).collect();
    if subs.is_empty() { head } else { format!("{head}_{{{}}}", subs.join(",")) }
}
