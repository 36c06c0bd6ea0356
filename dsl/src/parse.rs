//! Text -> [`ast::File`]: the pest grammar (`grammar.pest`) and one walker per rule.
//!
//! After this stage holds: the text matched the grammar, every AST node has its span, numbers
//! are finite `f64`, unit exponents fit an `i32`, and no expression nests deeper than
//! [`MAX_EXPR_DEPTH`] (so later recursive passes cannot exhaust the stack). A syntax error is
//! one [`Diagnostic`] at the furthest position the grammar reached, saying what was expected
//! in words (see [`rule_name`]).

use pest::Parser;
use pest::error::{ErrorVariant, InputLocation};
use pest::iterators::Pair;
use pest_derive::Parser;

use crate::ast::*;
use crate::diag::{Diagnostic, Span};

#[derive(Parser)]
#[grammar = "grammar.pest"]
struct RailParser;

/// Deepest expression tree accepted (each operator or call is one level).
pub const MAX_EXPR_DEPTH: usize = 200;
/// Deepest parenthesis nesting accepted (checked on the raw text before pest runs, so a
/// pathological input cannot exhaust the parser's stack).
pub const MAX_PAREN_DEPTH: usize = 48;

/// The human name of a grammar rule, for "expected ..." messages. No wildcard arm: a new rule
/// cannot be added to the grammar without a name.
pub fn rule_name(rule: Rule) -> &'static str {
    match rule {
        Rule::WHITESPACE => "whitespace",
        Rule::COMMENT => "a comment",
        Rule::ident_char => "a letter, digit or `_`",
        Rule::keyword => "a keyword",
        Rule::ident => "a name",
        Rule::word => "a name",
        Rule::number => "a number",
        Rule::int => "an integer",
        Rule::string => "a string in double quotes",
        Rule::string_inner => "the text of a string",
        Rule::unit => "a unit",
        Rule::unit_op => "`*` or `/`",
        Rule::unit_factor => "a unit name",
        Rule::unit_more => "a unit name",
        Rule::known_unit => "a unit name",
        Rule::expr => "an expression",
        Rule::add_op => "`+` or `-`",
        Rule::product => "an expression",
        Rule::mul_op => "`*` or `/`",
        Rule::unary => "an expression",
        Rule::neg => "`-`",
        Rule::power => "an expression",
        Rule::atom => "a value",
        Rule::quantity => "a number",
        Rule::call_arg => "a function argument `(...)`",
        Rule::name => "a name",
        Rule::paren => "`(`",
        Rule::arg => "an argument",
        Rule::named_arg => "an argument `NAME = value`",
        Rule::args => "an argument list `(...)`",
        Rule::vector => "a vector `(x, y, z)`",
        Rule::bounds => "bounds `in LO .. HI`",
        Rule::file => "a `model` block",
        Rule::model => "a `model` block",
        Rule::item => "an item (param, coord, body, spring, ...)",
        Rule::include => "`include`",
        Rule::param => "`param`",
        Rule::speed => "`speed`",
        Rule::let_item => "`let`",
        Rule::coord => "`coord`",
        Rule::cyclic => "`cyclic`",
        Rule::forward => "`forward`",
        Rule::gravity => "`gravity`",
        Rule::body => "`body`",
        Rule::body_entry => "a body entry (mass, inertia, position, rotation)",
        Rule::mass => "`mass`",
        Rule::inertia => "`inertia`",
        Rule::position => "`position`",
        Rule::rotation => "`rotation`",
        Rule::rot => "a rotation (rotx, roty, rotz, roll, pitch, yaw, spin)",
        Rule::rot_axis => "a rotation (rotx, roty, rotz, roll, pitch, yaw, spin)",
        Rule::element => "`spring` or `damper`",
        Rule::element_kind => "`spring` or `damper`",
        Rule::point => "a point `BODY(x, y, z)` or `track(x, y, z)`",
        Rule::frame_ref => "a body name or `track`",
        Rule::track => "`track`",
        Rule::body_frame => "a body name",
        Rule::along => "`along AXIS`",
        Rule::axis => "an axis `x`, `y` or `z`",
        Rule::law => "`stiffness`, `coefficient` or `force`",
        Rule::coefficient_law => "`stiffness` or `coefficient`",
        Rule::law_keyword => "`stiffness` or `coefficient`",
        Rule::force_law => "`force`",
        Rule::deadband => "`deadband(...)`",
        Rule::table => "`table(...)`",
        Rule::table_row => "a table row `u : F`",
        Rule::wheelset => "`wheelset`",
        Rule::wheelset_entry => {
            "a wheelset entry (half_gauge, radius, profile, load, creep, spin_creep, gravitational_stiffness)"
        }
        Rule::half_gauge => "`half_gauge`",
        Rule::radius => "`radius`",
        Rule::profile => "`profile`",
        Rule::profile_cone => "`cone(...)`",
        Rule::profile_table => "`table(\"file.csv\")`",
        Rule::load => "`load`",
        Rule::creep => "`creep`",
        Rule::spin_creep => "`spin_creep`",
        Rule::gravitational_stiffness => "`gravitational_stiffness`",
        Rule::switch => "`on` or `off`",
        Rule::input => "`input`",
        Rule::signal => "`sine(...)` or `samples(\"file.csv\")`",
        Rule::signal_sine => "`sine(...)`",
        Rule::signal_samples => "`samples(\"file.csv\")`",
        Rule::mirror => "`mirror`",
        Rule::mirror_pair => "a pair `A <-> B`",
        Rule::EOI => "end of file",
    }
}

/// Parses one file. `file` is the index of `text` in the source map (it goes into every span).
pub fn parse(file: u32, text: &str) -> Result<File, Vec<Diagnostic>> {
    if let Some(d) = check_nesting(file, text) {
        return Err(vec![d]);
    }
    // Tracking every attempt for the "expected ..." list costs time, so a file is parsed without
    // it first and again with it only when it has a syntax error. The switch is process-global;
    // concurrent parses may see it on, which costs time but not correctness.
    pest::set_error_detail(false);
    let mut pairs = match RailParser::parse(Rule::file, text) {
        Ok(p) => p,
        Err(_) => {
            pest::set_error_detail(true);
            let err = RailParser::parse(Rule::file, text).err();
            pest::set_error_detail(false);
            return Err(vec![match err {
                Some(e) => syntax_error(file, text, &e),
                None => Diagnostic::error(Span::new(file, 0, 0), "syntax error"),
            }]);
        }
    };
    let mut w = Walker { file, text, errors: Vec::new() };
    let parsed = match pairs.next() {
        Some(p) => w.file(p),
        None => {
            return Err(vec![Diagnostic::error(Span::new(file, 0, 0), "empty parse")]);
        }
    };
    if w.errors.is_empty() {
        Ok(parsed)
    } else {
        w.errors.sort_by_key(|d| d.span);
        Err(w.errors)
    }
}

/// Rejects parenthesis nesting deeper than [`MAX_PAREN_DEPTH`] before the recursive parser
/// sees it.
fn check_nesting(file: u32, text: &str) -> Option<Diagnostic> {
    let mut depth = 0usize;
    for (i, c) in text.char_indices() {
        match c {
            '(' => {
                depth += 1;
                if depth > MAX_PAREN_DEPTH {
                    return Some(Diagnostic::error(
                        Span::new(file, i, i + 1),
                        format!("parentheses nested more than {MAX_PAREN_DEPTH} deep"),
                    ));
                }
            }
            ')' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    None
}

/// The pest error as a diagnostic: "expected A, B or C, found `x`", at the furthest position
/// the grammar reached.
fn syntax_error(file: u32, text: &str, e: &pest::error::Error<Rule>) -> Diagnostic {
    let mut pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((a, _)) => a,
    };
    let mut wanted: Vec<String> = Vec::new();
    fn push(wanted: &mut Vec<String>, s: String) {
        if !wanted.contains(&s) {
            wanted.push(s);
        }
    }
    let mut operators = false;
    if let Some(att) = e.parse_attempts() {
        pos = pos.max(att.max_position);
        // Literal tokens print as themselves; whitespace, comment openers, character ranges and
        // the pieces of numbers and names only add noise; operators are summarised.
        for t in att.expected_tokens() {
            let token = t.to_string();
            if ["+", "-", "*", "/", "^"].contains(&token.as_str()) {
                operators = true;
                continue;
            }
            let noise = token.trim_matches(|c: char| c.is_whitespace() || c == '\u{feff}').is_empty()
                || token == "BUILTIN_RULE"
                || token == "/*"
                || token == "//"
                || (token.contains("..") && token.len() > 2)
                || (token.len() == 1 && (token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')));
            if !noise {
                push(&mut wanted, format!("`{token}`"));
            }
        }
        for cs in att.call_stacks() {
            // A failed literal is listed above; its parent rule would only repeat it.
            if let Some(&r) = cs.deepest.get_rule()
                && !matches!(
                    r,
                    Rule::WHITESPACE
                        | Rule::COMMENT
                        | Rule::add_op
                        | Rule::mul_op
                        | Rule::unit_op
                        | Rule::neg
                        | Rule::EOI
                )
            {
                push(&mut wanted, rule_name(r).to_string());
            }
        }
    }
    if let ErrorVariant::ParsingError { positives, .. } = &e.variant
        && wanted.is_empty()
    {
        for r in positives {
            push(&mut wanted, rule_name(*r).to_string());
        }
    }
    // A literal already spelled out by a rule's name (`rotx` in "a rotation (rotx, ...)") is
    // said once.
    let names: Vec<String> = wanted.iter().filter(|w| !w.starts_with('`') || w.contains(' ')).cloned().collect();
    wanted.retain(|w| {
        let Some(tok) = w.strip_prefix('`').and_then(|t| t.strip_suffix('`')) else { return true };
        tok.contains(' ')
            || !names.iter().any(|n| n.split(|c: char| !(c.is_alphanumeric() || c == '_')).any(|word| word == tok))
    });
    if wanted.iter().any(|w| w.starts_with("an item")) {
        const ITEM_WORDS: [&str; 13] = [
            "`body`",
            "`coord`",
            "`cyclic`",
            "`damper`",
            "`gravity`",
            "`include`",
            "`input`",
            "`let`",
            "`mirror`",
            "`param`",
            "`speed`",
            "`spring`",
            "`wheelset`",
        ];
        wanted.retain(|w| !ITEM_WORDS.contains(&w.as_str()));
    }
    if operators {
        push(&mut wanted, "an operator".to_string());
    }
    // Attempts inside a negative lookahead (`!keyword` before a name) can reach past the real
    // error and stop on whitespace; then pest's own position is the better one.
    let pest_pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((a, _)) => a,
    };
    let mut pos = pos.min(text.len());
    if pest_pos < pos && text[crate::diag::floor_boundary(text, pos)..].starts_with(char::is_whitespace) {
        pos = pest_pos;
    }
    let found = found_token(text, pos);
    let span = Span::new(file, pos, pos + found.len());
    let message = match &e.variant {
        ErrorVariant::CustomError { message } => message.clone(),
        ErrorVariant::ParsingError { .. } => {
            let what = match wanted.len() {
                0 => "something else".to_string(),
                1 => wanted[0].clone(),
                n => format!("{} or {}", wanted[..n - 1].join(", "), wanted[n - 1]),
            };
            if found.is_empty() {
                format!("expected {what}, found end of file")
            } else {
                format!("expected {what}, found `{found}`")
            }
        }
    };
    Diagnostic::error(span, message)
}

/// The token at `pos` for "found ..." (a word, a number, or one character).
fn found_token(text: &str, pos: usize) -> &str {
    let pos = crate::diag::floor_boundary(text, pos);
    let rest = &text[pos..];
    let mut chars = rest.char_indices();
    let Some((_, c)) = chars.next() else {
        return "";
    };
    let end = if c.is_ascii_alphanumeric() || c == '_' {
        rest.find(|ch: char| !(ch.is_ascii_alphanumeric() || ch == '_' || ch == '.')).unwrap_or(rest.len())
    } else {
        c.len_utf8()
    };
    &rest[..end]
}

/// The walkers: one method per grammar rule that carries data.
struct Walker<'t> {
    file: u32,
    text: &'t str,
    errors: Vec<Diagnostic>,
}

impl<'t> Walker<'t> {
    /// The span of a pair, without the whitespace pest may leave at its end (a failed optional
    /// part after it still consumed the whitespace before it).
    fn span(&self, p: &Pair<'_, Rule>) -> Span {
        let s = p.as_span();
        let trimmed = self.text[s.start()..s.end()].trim_end();
        Span::new(self.file, s.start(), s.start() + trimmed.len())
    }

    fn ident(&self, p: Pair<'_, Rule>) -> Ident {
        match p.as_rule() {
            Rule::ident | Rule::word | Rule::axis | Rule::rot_axis | Rule::law_keyword | Rule::known_unit => {
                Ident { name: p.as_str().to_string(), span: self.span(&p) }
            }
            r => unreachable!("Walker::ident on {r:?}"),
        }
    }

    fn string(&self, p: Pair<'_, Rule>) -> StrLit {
        match p.as_rule() {
            Rule::string => {
                let span = self.span(&p);
                let value = p.into_inner().next().map_or(String::new(), |i| i.as_str().to_string());
                StrLit { value, span }
            }
            r => unreachable!("Walker::string on {r:?}"),
        }
    }

    /// The `///` lines directly above the item starting at `start`.
    fn doc(&self, start: usize) -> Option<String> {
        let before = &self.text[..start];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        if !before[line_start..].trim().is_empty() {
            return None;
        }
        let mut lines = Vec::new();
        for line in before[..line_start].lines().rev() {
            let t = line.trim();
            match t.strip_prefix("///") {
                Some(rest) => lines.push(rest.trim().to_string()),
                None => break,
            }
        }
        if lines.is_empty() {
            return None;
        }
        lines.reverse();
        Some(lines.join("\n"))
    }

    fn file(&mut self, p: Pair<'_, Rule>) -> File {
        match p.as_rule() {
            Rule::file => {
                let span = self.span(&p);
                let mut model = None;
                let mut items = Vec::new();
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::model => {
                            let (header, inner) = self.model(c);
                            model = Some(header);
                            items = inner;
                        }
                        Rule::item => {
                            let before = self.errors.len();
                            let span = self.span(&c);
                            match self.item(c) {
                                Some(item) => items.push(item),
                                None if self.errors.len() == before => {
                                    self.errors
                                        .push(Diagnostic::error(span, "internal error: could not read this item"));
                                }
                                None => {}
                            }
                        }
                        Rule::EOI => {}
                        r => unreachable!("Walker::file child {r:?}"),
                    }
                }
                File { model, items, span }
            }
            r => unreachable!("Walker::file on {r:?}"),
        }
    }

    fn model(&mut self, p: Pair<'_, Rule>) -> (ModelHeader, Vec<Item>) {
        match p.as_rule() {
            Rule::model => {
                let span = self.span(&p);
                let doc = self.doc(span.start as usize);
                let mut name = None;
                let mut title = None;
                let mut items = Vec::new();
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::ident => name = Some(self.ident(c)),
                        Rule::string => title = Some(self.string(c)),
                        Rule::item => {
                            let before = self.errors.len();
                            let span = self.span(&c);
                            match self.item(c) {
                                Some(item) => items.push(item),
                                None if self.errors.len() == before => {
                                    self.errors
                                        .push(Diagnostic::error(span, "internal error: could not read this item"));
                                }
                                None => {}
                            }
                        }
                        r => unreachable!("Walker::model child {r:?}"),
                    }
                }
                let name = name.unwrap_or_else(|| unreachable!("Walker::model without a name"));
                (ModelHeader { name, title, doc, span }, items)
            }
            r => unreachable!("Walker::model on {r:?}"),
        }
    }

    fn item(&mut self, p: Pair<'_, Rule>) -> Option<Item> {
        match p.as_rule() {
            Rule::item => {
                let c = p.into_inner().next().unwrap_or_else(|| unreachable!("Walker::item empty"));
                let span = self.span(&c);
                Some(match c.as_rule() {
                    Rule::include => {
                        let s = c.into_inner().next().unwrap_or_else(|| unreachable!("include without path"));
                        Item::Include(self.string(s), span)
                    }
                    Rule::param | Rule::speed => Item::Param(self.param(c)?),
                    Rule::let_item => Item::Let(self.let_item(c)?),
                    Rule::coord => Item::Coord(self.coord(c)?),
                    Rule::cyclic => Item::Cyclic(self.cyclic(c)?),
                    Rule::gravity => {
                        let value = match c.into_inner().next() {
                            Some(e) => Some(self.expr(e)?),
                            None => None,
                        };
                        Item::Gravity(value, span)
                    }
                    Rule::body => Item::Body(self.body(c)?),
                    Rule::element => Item::Element(self.element(c)?),
                    Rule::wheelset => Item::Wheelset(self.wheelset(c)?),
                    Rule::input => Item::Input(self.input(c)?),
                    Rule::mirror => {
                        let mut pairs = Vec::new();
                        for m in c.into_inner() {
                            pairs.push(self.mirror_pair(m));
                        }
                        Item::Mirror(pairs, span)
                    }
                    r => unreachable!("Walker::item child {r:?}"),
                })
            }
            r => unreachable!("Walker::item on {r:?}"),
        }
    }

    fn param(&mut self, p: Pair<'_, Rule>) -> Option<ParamDecl> {
        match p.as_rule() {
            Rule::param | Rule::speed => {
                let is_speed = p.as_rule() == Rule::speed;
                let span = self.span(&p);
                let doc = self.doc(span.start as usize);
                let mut it = p.into_inner();
                let name = self.ident(it.next()?);
                let value = self.expr(it.next()?)?;
                let bounds = match it.next() {
                    Some(b) => Some(self.bounds(b)?),
                    None => None,
                };
                Some(ParamDecl { is_speed, name, value, bounds, doc, span })
            }
            r => unreachable!("Walker::param on {r:?}"),
        }
    }

    fn bounds(&mut self, p: Pair<'_, Rule>) -> Option<(Expr, Expr)> {
        match p.as_rule() {
            Rule::bounds => {
                let mut it = p.into_inner();
                let lo = self.expr(it.next()?)?;
                let hi = self.expr(it.next()?)?;
                Some((lo, hi))
            }
            r => unreachable!("Walker::bounds on {r:?}"),
        }
    }

    fn let_item(&mut self, p: Pair<'_, Rule>) -> Option<LetDecl> {
        match p.as_rule() {
            Rule::let_item => {
                let span = self.span(&p);
                let doc = self.doc(span.start as usize);
                let mut it = p.into_inner();
                let name = self.ident(it.next()?);
                let value = self.expr(it.next()?)?;
                Some(LetDecl { name, value, doc, span })
            }
            r => unreachable!("Walker::let_item on {r:?}"),
        }
    }

    fn coord(&mut self, p: Pair<'_, Rule>) -> Option<CoordDecl> {
        match p.as_rule() {
            Rule::coord => {
                let span = self.span(&p);
                let doc = self.doc(span.start as usize);
                let mut it = p.into_inner();
                let name = self.ident(it.next()?);
                let unit = self.unit(it.next()?)?;
                Some(CoordDecl { name, unit, doc, span })
            }
            r => unreachable!("Walker::coord on {r:?}"),
        }
    }

    fn cyclic(&mut self, p: Pair<'_, Rule>) -> Option<CyclicDecl> {
        match p.as_rule() {
            Rule::cyclic => {
                let span = self.span(&p);
                let doc = self.doc(span.start as usize);
                let mut it = p.into_inner();
                let name = self.ident(it.next()?);
                let (mut unit, mut rate, mut forward) = (None, None, None);
                for c in it {
                    match c.as_rule() {
                        Rule::unit => unit = Some(self.unit(c)?),
                        Rule::expr => rate = Some(self.expr(c)?),
                        Rule::forward => forward = Some(self.span(&c)),
                        r => unreachable!("Walker::cyclic child {r:?}"),
                    }
                }
                Some(CyclicDecl { name, unit, rate, forward, doc, span })
            }
            r => unreachable!("Walker::cyclic on {r:?}"),
        }
    }

    fn body(&mut self, p: Pair<'_, Rule>) -> Option<BodyDecl> {
        match p.as_rule() {
            Rule::body => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let name = self.ident(it.next()?);
                let mut entries = Vec::new();
                for e in it {
                    if let Some(entry) = self.body_entry(e) {
                        entries.push(entry);
                    }
                }
                Some(BodyDecl { name, entries, span })
            }
            r => unreachable!("Walker::body on {r:?}"),
        }
    }

    fn body_entry(&mut self, p: Pair<'_, Rule>) -> Option<BodyEntry> {
        match p.as_rule() {
            Rule::body_entry => {
                let c = p.into_inner().next()?;
                let span = self.span(&c);
                match c.as_rule() {
                    Rule::mass => Some(BodyEntry::Mass(self.expr(c.into_inner().next()?)?, span)),
                    Rule::inertia => Some(BodyEntry::Inertia(self.args(c.into_inner().next()?)?, span)),
                    Rule::position => Some(BodyEntry::Position(self.vector(c.into_inner().next()?)?, span)),
                    Rule::rotation => {
                        let mut rots = Vec::new();
                        for r in c.into_inner() {
                            rots.push(self.rot(r)?);
                        }
                        Some(BodyEntry::Rotation(rots, span))
                    }
                    r => unreachable!("Walker::body_entry child {r:?}"),
                }
            }
            r => unreachable!("Walker::body_entry on {r:?}"),
        }
    }

    fn rot(&mut self, p: Pair<'_, Rule>) -> Option<Rot> {
        match p.as_rule() {
            Rule::rot => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let axis = self.ident(it.next()?);
                let angle = self.expr(it.next()?)?;
                let frame = it.next().map(|f| self.ident(f));
                Some(Rot { axis, angle, frame, span })
            }
            r => unreachable!("Walker::rot on {r:?}"),
        }
    }

    fn element(&mut self, p: Pair<'_, Rule>) -> Option<ElementDecl> {
        match p.as_rule() {
            Rule::element => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let kind = match it.next()?.as_str() {
                    "spring" => ElementKind::Spring,
                    _ => ElementKind::Damper,
                };
                let name = self.ident(it.next()?);
                let a = self.point(it.next()?)?;
                let b = self.point(it.next()?)?;
                let mut along = None;
                let mut law = None;
                for c in it {
                    match c.as_rule() {
                        Rule::along => along = Some(self.ident(c.into_inner().next()?)),
                        Rule::law => law = Some(self.law(c)?),
                        r => unreachable!("Walker::element child {r:?}"),
                    }
                }
                Some(ElementDecl { kind, name, a, b, along, law: law?, span })
            }
            r => unreachable!("Walker::element on {r:?}"),
        }
    }

    fn point(&mut self, p: Pair<'_, Rule>) -> Option<Point> {
        match p.as_rule() {
            Rule::point => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let fr = it.next()?.into_inner().next()?;
                let frame = match fr.as_rule() {
                    Rule::track => FrameRef::Track(self.span(&fr)),
                    Rule::body_frame => {
                        let mut names = fr.into_inner();
                        let body = self.ident(names.next()?);
                        let frame = names.next().map(|n| self.ident(n));
                        FrameRef::Body { body, frame }
                    }
                    r => unreachable!("Walker::point frame {r:?}"),
                };
                let offset = match it.next() {
                    Some(v) => Some(self.vector(v)?),
                    None => None,
                };
                Some(Point { frame, offset, span })
            }
            r => unreachable!("Walker::point on {r:?}"),
        }
    }

    fn law(&mut self, p: Pair<'_, Rule>) -> Option<Law> {
        match p.as_rule() {
            Rule::law => {
                let c = p.into_inner().next()?;
                match c.as_rule() {
                    Rule::coefficient_law => {
                        let mut it = c.into_inner();
                        let keyword = self.ident(it.next()?);
                        let v = it.next()?;
                        match v.as_rule() {
                            Rule::expr => Some(Law::Scalar { keyword, value: self.expr(v)? }),
                            Rule::args => {
                                let span = self.span(&v);
                                Some(Law::Components { keyword, args: self.args(v)?, span })
                            }
                            r => unreachable!("Walker::law coefficient {r:?}"),
                        }
                    }
                    Rule::force_law => {
                        let f = c.into_inner().next()?;
                        let span = self.span(&f);
                        match f.as_rule() {
                            Rule::deadband => Some(Law::DeadBand { args: self.args(f.into_inner().next()?)?, span }),
                            Rule::table => {
                                let mut rows = Vec::new();
                                for row in f.into_inner() {
                                    let mut it = row.into_inner();
                                    let u = self.expr(it.next()?)?;
                                    let force = self.expr(it.next()?)?;
                                    rows.push((u, force));
                                }
                                Some(Law::Table { rows, span })
                            }
                            r => unreachable!("Walker::law force {r:?}"),
                        }
                    }
                    r => unreachable!("Walker::law child {r:?}"),
                }
            }
            r => unreachable!("Walker::law on {r:?}"),
        }
    }

    fn wheelset(&mut self, p: Pair<'_, Rule>) -> Option<WheelsetDecl> {
        match p.as_rule() {
            Rule::wheelset => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let body = self.ident(it.next()?);
                let mut entries = Vec::new();
                for e in it {
                    if let Some(entry) = self.wheelset_entry(e) {
                        entries.push(entry);
                    }
                }
                Some(WheelsetDecl { body, entries, span })
            }
            r => unreachable!("Walker::wheelset on {r:?}"),
        }
    }

    fn wheelset_entry(&mut self, p: Pair<'_, Rule>) -> Option<WheelsetEntry> {
        match p.as_rule() {
            Rule::wheelset_entry => {
                let c = p.into_inner().next()?;
                let span = self.span(&c);
                let rule = c.as_rule();
                let mut it = c.into_inner();
                Some(match rule {
                    Rule::half_gauge => WheelsetEntry::HalfGauge(self.expr(it.next()?)?, span),
                    Rule::radius => WheelsetEntry::Radius(self.expr(it.next()?)?, span),
                    Rule::load => WheelsetEntry::Load(self.expr(it.next()?)?, span),
                    Rule::profile => {
                        let prof = it.next()?;
                        match prof.as_rule() {
                            Rule::profile_cone => {
                                WheelsetEntry::ProfileCone(self.expr(prof.into_inner().next()?)?, span)
                            }
                            Rule::profile_table => {
                                WheelsetEntry::ProfileTable(self.string(prof.into_inner().next()?), span)
                            }
                            r => unreachable!("Walker::wheelset_entry profile {r:?}"),
                        }
                    }
                    Rule::creep => {
                        let law = self.ident(it.next()?);
                        let args = self.args(it.next()?)?;
                        WheelsetEntry::Creep { law, args, span }
                    }
                    Rule::spin_creep => WheelsetEntry::SpinCreep(it.next()?.as_str() == "on", span),
                    Rule::gravitational_stiffness => {
                        WheelsetEntry::GravitationalStiffness(it.next()?.as_str() == "on", span)
                    }
                    r => unreachable!("Walker::wheelset_entry child {r:?}"),
                })
            }
            r => unreachable!("Walker::wheelset_entry on {r:?}"),
        }
    }

    fn input(&mut self, p: Pair<'_, Rule>) -> Option<InputDecl> {
        match p.as_rule() {
            Rule::input => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let name = self.ident(it.next()?);
                let kind = self.ident(it.next()?);
                let sig = it.next()?.into_inner().next()?;
                let sspan = self.span(&sig);
                let signal = match sig.as_rule() {
                    Rule::signal_sine => Signal::Sine(self.args(sig.into_inner().next()?)?, sspan),
                    Rule::signal_samples => Signal::Samples(self.string(sig.into_inner().next()?), sspan),
                    r => unreachable!("Walker::input signal {r:?}"),
                };
                Some(InputDecl { name, kind, signal, span })
            }
            r => unreachable!("Walker::input on {r:?}"),
        }
    }

    fn mirror_pair(&mut self, p: Pair<'_, Rule>) -> MirrorPair {
        match p.as_rule() {
            Rule::mirror_pair => {
                let span = self.span(&p);
                let mut a = None;
                let mut b = None;
                let mut negated = false;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::ident if a.is_none() => a = Some(self.ident(c)),
                        Rule::ident => b = Some(self.ident(c)),
                        Rule::neg => negated = true,
                        r => unreachable!("Walker::mirror_pair child {r:?}"),
                    }
                }
                let a = a.unwrap_or_else(|| unreachable!("mirror pair without names"));
                let b = b.unwrap_or_else(|| unreachable!("mirror pair without second name"));
                MirrorPair { a, b, negated, span }
            }
            r => unreachable!("Walker::mirror_pair on {r:?}"),
        }
    }

    fn args(&mut self, p: Pair<'_, Rule>) -> Option<Vec<Arg>> {
        match p.as_rule() {
            Rule::args => {
                let mut out = Vec::new();
                for a in p.into_inner() {
                    let span = self.span(&a);
                    let c = a.into_inner().next()?;
                    match c.as_rule() {
                        Rule::named_arg => {
                            let mut it = c.into_inner();
                            let name = self.ident(it.next()?);
                            let value = self.expr(it.next()?)?;
                            out.push(Arg { name: Some(name), value, span });
                        }
                        Rule::expr => out.push(Arg { name: None, value: self.expr(c)?, span }),
                        r => unreachable!("Walker::args child {r:?}"),
                    }
                }
                Some(out)
            }
            r => unreachable!("Walker::args on {r:?}"),
        }
    }

    fn vector(&mut self, p: Pair<'_, Rule>) -> Option<[Expr; 3]> {
        match p.as_rule() {
            Rule::vector => {
                let mut it = p.into_inner();
                let x = self.expr(it.next()?)?;
                let y = self.expr(it.next()?)?;
                let z = self.expr(it.next()?)?;
                Some([x, y, z])
            }
            r => unreachable!("Walker::vector on {r:?}"),
        }
    }

    fn unit(&mut self, p: Pair<'_, Rule>) -> Option<Unit> {
        match p.as_rule() {
            Rule::unit => {
                let span = self.span(&p);
                let mut factors = Vec::new();
                let mut divide = false;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::unit_op => divide = c.as_str() == "/",
                        Rule::unit_factor | Rule::unit_more => {
                            let fspan = self.span(&c);
                            let mut it = c.into_inner();
                            let name = self.ident(it.next()?);
                            let exponent = match it.next() {
                                Some(e) => match e.as_str().parse::<i32>() {
                                    Ok(k) if k.abs() <= 12 => k,
                                    _ => {
                                        let s = self.span(&e);
                                        self.errors
                                            .push(Diagnostic::error(s, "unit exponent out of range (at most 12)"));
                                        return None;
                                    }
                                },
                                None => 1,
                            };
                            factors.push(UnitFactor { divide, name, exponent, span: fspan });
                        }
                        r => unreachable!("Walker::unit child {r:?}"),
                    }
                }
                Some(Unit { factors, span })
            }
            r => unreachable!("Walker::unit on {r:?}"),
        }
    }

    /// Expression rules return the tree and its depth.
    fn expr(&mut self, p: Pair<'_, Rule>) -> Option<Expr> {
        let (e, _) = self.expr_d(p)?;
        Some(e)
    }

    fn binary(&mut self, op: BinOp, a: (Expr, usize), b: (Expr, usize)) -> Option<(Expr, usize)> {
        let depth = a.1.max(b.1) + 1;
        let span = Span { file: self.file, start: a.0.span.start, end: b.0.span.end };
        if depth > MAX_EXPR_DEPTH {
            self.errors.push(Diagnostic::error(span, format!("expression nested more than {MAX_EXPR_DEPTH} deep")));
            return None;
        }
        Some((Expr { kind: ExprKind::Binary(op, Box::new(a.0), Box::new(b.0)), span }, depth))
    }

    fn expr_d(&mut self, p: Pair<'_, Rule>) -> Option<(Expr, usize)> {
        match p.as_rule() {
            Rule::expr | Rule::product => {
                let mut it = p.into_inner();
                let mut acc = self.expr_d(it.next()?)?;
                while let Some(op) = it.next() {
                    let op = match op.as_str() {
                        "+" => BinOp::Add,
                        "-" => BinOp::Sub,
                        "*" => BinOp::Mul,
                        _ => BinOp::Div,
                    };
                    let rhs = self.expr_d(it.next()?)?;
                    acc = self.binary(op, acc, rhs)?;
                }
                Some(acc)
            }
            Rule::unary => {
                let span = self.span(&p);
                let mut negs = 0;
                let mut inner = None;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::neg => negs += 1,
                        Rule::power => inner = Some(self.expr_d(c)?),
                        r => unreachable!("Walker::expr_d unary child {r:?}"),
                    }
                }
                let (mut e, mut depth) = inner?;
                for _ in 0..negs {
                    depth += 1;
                    if depth > MAX_EXPR_DEPTH {
                        self.errors.push(Diagnostic::error(
                            span,
                            format!("expression nested more than {MAX_EXPR_DEPTH} deep"),
                        ));
                        return None;
                    }
                    e = Expr { kind: ExprKind::Neg(Box::new(e)), span };
                }
                Some((e, depth))
            }
            Rule::power => {
                // atom ("^" neg* atom)*, right-associative: collect operands, fold from the right.
                let mut operands: Vec<(usize, (Expr, usize))> = Vec::new();
                let mut negs = 0;
                let mut neg_start = None;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::neg => {
                            negs += 1;
                            neg_start.get_or_insert(c.as_span().start());
                        }
                        Rule::atom => {
                            let start = neg_start.take().unwrap_or(c.as_span().start());
                            let mut a = self.expr_d(c)?;
                            for _ in 0..negs {
                                a.1 += 1;
                                let span = Span { file: self.file, start: start as u32, end: a.0.span.end };
                                a.0 = Expr { kind: ExprKind::Neg(Box::new(a.0)), span };
                            }
                            negs = 0;
                            operands.push((start, a));
                        }
                        r => unreachable!("Walker::expr_d power child {r:?}"),
                    }
                }
                let (_, mut acc) = operands.pop()?;
                while let Some((_, base)) = operands.pop() {
                    acc = self.binary(BinOp::Pow, base, acc)?;
                }
                Some(acc)
            }
            Rule::atom => {
                let c = p.into_inner().next()?;
                self.expr_d(c)
            }
            Rule::paren => {
                let c = p.into_inner().next()?;
                // The parenthesised expression keeps the span without the parentheses.
                self.expr_d(c)
            }
            Rule::name => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let id = self.ident(it.next()?);
                match it.next() {
                    None => Some((Expr { kind: ExprKind::Name(id), span }, 1)),
                    Some(arg) => {
                        let (arg, depth) = self.expr_d(arg.into_inner().next()?)?;
                        if depth + 1 > MAX_EXPR_DEPTH {
                            self.errors.push(Diagnostic::error(
                                span,
                                format!("expression nested more than {MAX_EXPR_DEPTH} deep"),
                            ));
                            return None;
                        }
                        Some((Expr { kind: ExprKind::Call(id, Box::new(arg)), span }, depth + 1))
                    }
                }
            }
            Rule::quantity => {
                let span = self.span(&p);
                let mut it = p.into_inner();
                let num = it.next()?;
                let value = match num.as_str().parse::<f64>() {
                    Ok(v) if v.is_finite() => v,
                    _ => {
                        self.errors.push(Diagnostic::error(self.span(&num), "number out of range"));
                        return None;
                    }
                };
                let unit = match it.next() {
                    Some(u) => Some(self.unit(u)?),
                    None => None,
                };
                Some((Expr { kind: ExprKind::Number { value, unit }, span }, 1))
            }
            r => unreachable!("Walker::expr_d on {r:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grammar_known_units_match_the_unit_table() {
        for (name, _, _) in crate::units::UNITS {
            let parsed =
                RailParser::parse(Rule::known_unit, name).map(|mut p| p.next().map(|x| x.as_str().to_string()));
            assert_eq!(parsed.ok().flatten().as_deref(), Some(*name), "`{name}` is not a known_unit in the grammar");
        }
        // And nothing else: the grammar's list has as many entries as the table.
        let grammar = include_str!("grammar.pest");
        let start = grammar.find("known_unit  = @{").expect("known_unit rule");
        let body = &grammar[start..grammar[start..].find('}').map_or(grammar.len(), |e| start + e)];
        assert_eq!(body.matches('"').count() / 2, crate::units::UNITS.len());
    }
}
