//! The gallery's formulas as MathML (browsers render it natively, offline).
//!
//! The scene files write formulas as plain text (`r = 2(n·v)n − v; t_i`, `x^{3/2}`); this
//! turns that text into presentation MathML: letters become identifiers, digits numbers,
//! everything else operators, `_` and `^` subscripts and superscripts of the item before
//! them (one token, or a `{…}` group), and each `;`-separated statement is its own block.

/// One piece of presentation MathML.
#[derive(Debug, Clone, PartialEq)]
enum Node {
    Ident(String),
    Number(String),
    Op(String),
    Row(Vec<Node>),
    Sub(Box<Node>, Box<Node>),
    Sup(Box<Node>, Box<Node>),
    /// A word space (between two words written apart: "camera at the origin").
    Space,
}

/// Escapes text for HTML.
pub fn html_escape(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '&' => "&amp;".to_string(),
            '<' => "&lt;".to_string(),
            '>' => "&gt;".to_string(),
            '"' => "&quot;".to_string(),
            '\'' => "&#39;".to_string(),
            c => c.to_string(),
        })
        .collect()
}

fn escape(s: &str) -> String {
    html_escape(s)
}

impl Node {
    fn write(&self, out: &mut String) {
        match self {
            Node::Ident(s) => out.push_str(&format!("<mi>{}</mi>", escape(s))),
            Node::Number(s) => out.push_str(&format!("<mn>{}</mn>", escape(s))),
            Node::Op(s) => out.push_str(&format!("<mo>{}</mo>", escape(s))),
            Node::Row(nodes) => {
                out.push_str("<mrow>");
                for n in nodes {
                    n.write(out);
                }
                out.push_str("</mrow>");
            }
            Node::Sub(base, sub) | Node::Sup(base, sub) => {
                let tag = if matches!(self, Node::Sub(..)) {
                    "msub"
                } else {
                    "msup"
                };
                out.push_str(&format!("<{tag}>"));
                base.write(out);
                sub.write(out);
                out.push_str(&format!("</{tag}>"));
            }
            Node::Space => out.push_str("<mspace width=\"0.3em\"></mspace>"),
        }
    }
}

struct Parser<'a> {
    chars: std::iter::Peekable<std::str::Chars<'a>>,
}

fn is_letter(c: char) -> bool {
    c.is_alphabetic() && !matches!(c, 'Σ' | '∑' | '√' | '∂' | '∇')
}

impl Parser<'_> {
    /// Items up to `close` (consumed) or the end.
    fn sequence(&mut self, close: Option<char>) -> Vec<Node> {
        let mut nodes: Vec<Node> = Vec::new();
        while let Some(&c) = self.chars.peek() {
            if Some(c) == close {
                self.chars.next();
                break;
            }
            match c {
                '_' | '^' => {
                    self.chars.next();
                    let script = self.script();
                    let base = nodes.pop().unwrap_or(Node::Row(Vec::new()));
                    nodes.push(if c == '_' {
                        Node::Sub(Box::new(base), Box::new(script))
                    } else {
                        Node::Sup(Box::new(base), Box::new(script))
                    });
                }
                _ => {
                    let spaced = c.is_whitespace();
                    if let Some(n) = self.token() {
                        let word = |n: &Node| matches!(n, Node::Ident(_) | Node::Number(_));
                        if spaced && word(&n) && nodes.last().is_some_and(word) {
                            nodes.push(Node::Space);
                        }
                        nodes.push(n);
                    }
                }
            }
        }
        nodes
    }

    /// The script after `_` or `^`: a `{…}` group or one token.
    fn script(&mut self) -> Node {
        if self.chars.peek() == Some(&'{') {
            self.chars.next();
            return Node::Row(self.sequence(Some('}')));
        }
        self.token().unwrap_or(Node::Row(Vec::new()))
    }

    /// One identifier, number or operator (whitespace skipped: MathML spaces operators).
    fn token(&mut self) -> Option<Node> {
        while self.chars.peek().is_some_and(|c| c.is_whitespace()) {
            self.chars.next();
        }
        let c = *self.chars.peek()?;
        if is_letter(c) {
            let mut word = String::new();
            while let Some(&c) = self.chars.peek() {
                if !is_letter(c) {
                    break;
                }
                word.push(c);
                self.chars.next();
            }
            return Some(Node::Ident(word));
        }
        if c.is_ascii_digit() || c == '.' {
            let mut number = String::new();
            while let Some(&c) = self.chars.peek() {
                if !(c.is_ascii_digit() || c == '.') {
                    break;
                }
                number.push(c);
                self.chars.next();
            }
            return Some(Node::Number(number));
        }
        self.chars.next();
        Some(match c {
            '\'' => Node::Op("′".into()),
            '-' => Node::Op("−".into()),
            '*' => Node::Op("·".into()),
            '{' => Node::Row(self.sequence(Some('}'))),
            '²' | '³' | '¹' => Node::Sup(
                Box::new(Node::Row(Vec::new())),
                Box::new(Node::Number(
                    match c {
                        '²' => "2",
                        '³' => "3",
                        _ => "1",
                    }
                    .into(),
                )),
            ),
            other => Node::Op(other.to_string()),
        })
    }
}

/// `text` as MathML: one `<math display="block">` element per `;`-separated statement (so
/// long formulas wrap on narrow screens), each with its text as `alttext`.
pub fn formula_to_mathml(text: &str) -> String {
    text.split(';')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(statement_to_mathml)
        .collect::<Vec<_>>()
        .join("\n")
}

/// One statement as a `<math display="block">` element.
fn statement_to_mathml(text: &str) -> String {
    let mut parser = Parser {
        chars: text.chars().peekable(),
    };
    let mut nodes = parser.sequence(None);
    // A superscript digit belongs to the item before it (|d|², x³).
    let mut merged: Vec<Node> = Vec::with_capacity(nodes.len());
    for n in nodes.drain(..) {
        match (n, merged.pop()) {
            (Node::Sup(base, exp), Some(prev)) if *base == Node::Row(Vec::new()) => {
                merged.push(Node::Sup(Box::new(prev), exp));
            }
            (n, prev) => {
                merged.extend(prev);
                merged.push(n);
            }
        }
    }
    let mut out = format!(
        "<math display=\"block\" alttext=\"{}\"><mrow>",
        escape(text)
    );
    for n in &merged {
        n.write(&mut out);
    }
    out.push_str("</mrow></math>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_numbers_and_operators_are_marked_up() {
        let m = formula_to_mathml("r = 2(n·v)n − v");
        assert!(m.starts_with("<math display=\"block\""));
        assert!(m.contains("<mi>r</mi><mo>=</mo><mn>2</mn><mo>(</mo><mi>n</mi><mo>·</mo>"));
        assert!(m.ends_with("</mrow></math>"));
    }

    #[test]
    fn subscripts_superscripts_and_groups_nest() {
        let m = formula_to_mathml("P_i = L + t_i; x^{3/2}");
        assert!(m.contains("<msub><mi>P</mi><mi>i</mi></msub>"));
        assert_eq!(
            m.matches("<math display=\"block\"").count(),
            2,
            "one per statement"
        );
        let words = formula_to_mathml("camera at origin");
        assert!(words.contains("<mi>camera</mi><mspace width=\"0.3em\"></mspace><mi>at</mi>"));
        assert!(m.contains("<msup><mi>x</mi><mrow><mn>3</mn><mo>/</mo><mn>2</mn></mrow></msup>"));
        let sq = formula_to_mathml("|d|²");
        assert!(sq.contains("<msup><mo>|</mo><mn>2</mn></msup>"), "{sq}");
    }

    #[test]
    fn text_is_escaped_and_kept_as_alttext() {
        let m = formula_to_mathml("a < b & c");
        assert!(m.contains("alttext=\"a &lt; b &amp; c\""));
        assert!(m.contains("<mo>&lt;</mo>") && m.contains("<mo>&amp;</mo>"));
        assert!(!m.contains("< b"));
    }
}
