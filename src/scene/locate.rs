//! Where in a scene file something is: byte spans as file:line:column errors, and the
//! dotted field names (`objects[2].mesh.rings`) that errors start with, found from the
//! table headers and keys around a span (serde over toml gives spans, not names).

use super::*;

/// Turns a byte span into a located [`Error::Scene`].
pub(super) struct Locator<'a> {
    pub(super) file: &'a Path,
    pub(super) text: &'a str,
}

impl Locator<'_> {
    pub(super) fn error(&self, span: Range<usize>, message: impl Into<String>) -> Error {
        let offset = span.start.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        Error::Scene {
            file: self.file.to_path_buf(),
            line,
            column,
            message: message.into(),
        }
    }
}

/// Names Rust types in serde's messages the way a scene author knows them.
pub(super) fn plain_types(message: &str) -> String {
    message
        .replace("expected f32", "expected a number")
        .replace("expected u32", "expected a whole number in 0..=4294967295")
        .replace("expected u16", "expected a whole number in 0..=65535")
        .replace("expected a boolean", "expected true or false")
        .replace("expected a sequence", "expected an array")
}

/// The dotted name of the field whose key or value starts at byte `offset`
/// (`camera.fov_y`, `objects[2].mesh.rings`), found from the table headers above it and the
/// keys on its line; an offset on a header line names that header's table.
pub(super) fn field_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let mut table: Option<String> = None;
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    // The index of the last table of each array of tables, by its name.
    let mut last_index: std::collections::HashMap<String, usize> = Default::default();
    let mut line_start = 0;
    for line in text.split_inclusive('\n') {
        let start = line_start;
        line_start += line.len();
        let holds_offset = offset < line_start || line_start == text.len();
        let t = line.trim();
        if let Some(name) = t
            .strip_prefix("[[")
            .and_then(|r| r.split_once("]]"))
            .map(|(n, _)| n.trim())
        {
            // `[[particles.emitters]]` belongs to the last `[[particles]]`: named
            // `particles[2].emitters[0]`, counted afresh under each parent.
            let name = within_parent(name, &last_index);
            let n = counts.entry(name.clone()).or_insert(0);
            table = Some(format!("{name}[{n}]"));
            last_index.insert(name, *n);
            *n += 1;
        } else if let Some(name) = t
            .strip_prefix('[')
            .and_then(|r| r.split_once(']'))
            .map(|(n, _)| n.trim())
        {
            table = Some(within_parent(name, &last_index));
        } else if holds_offset {
            // The line holding `offset`: the keys open before it (`key = `, inline tables
            // on the way) and, when the offset is at a key itself, that key.
            let upto = &text[start..offset];
            let rest = &text[offset..start + line.len()];
            let at_key = rest.split_once('=').map(|(k, _)| k.trim()).filter(|k| {
                !k.is_empty()
                    && k.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            });
            let key = match (open_keys(upto), at_key) {
                (Some(open), Some(k)) => Some(format!("{open}.{k}")),
                (None, Some(k)) => Some(k.to_string()),
                (open, None) => open,
            };
            return match (table, key) {
                (Some(t), Some(k)) => Some(format!("{t}.{k}")),
                (t, k) => t.or(k),
            };
        }
        if holds_offset {
            return table;
        }
    }
    table
}

/// The `key = value` pairs of one line starting at byte `at` of the text, as spans of the
/// key and of the value (trimmed): the line's own pair and, when its value is an inline
/// table `{ a = 1, b = [2, 3] }`, each pair inside it (commas inside brackets kept).
pub(super) fn key_values(line: &str, at: usize) -> Vec<(Range<usize>, Range<usize>)> {
    let trimmed = |from: usize, to: usize| {
        let piece = &line[from..to];
        let lead = piece.len() - piece.trim_start().len();
        at + from + lead..at + from + lead + piece.trim().len()
    };
    let Some(eq) = line.find('=') else {
        return Vec::new();
    };
    let mut pairs = vec![(trimmed(0, eq), trimmed(eq + 1, line.len()))];
    let value = &line[eq + 1..];
    if let (Some(open), Some(close)) = (value.find('{'), value.rfind('}')) {
        let (inner_from, inner_to) = (eq + 1 + open + 1, eq + 1 + close);
        let mut depth = 0i32;
        let mut piece_from = inner_from;
        for (k, c) in line[inner_from..inner_to].char_indices() {
            let k = inner_from + k;
            match c {
                '[' | '{' => depth += 1,
                ']' | '}' => depth -= 1,
                ',' if depth == 0 => {
                    if let Some(e) = line[piece_from..k].find('=') {
                        pairs.push((
                            trimmed(piece_from, piece_from + e),
                            trimmed(piece_from + e + 1, k),
                        ));
                    }
                    piece_from = k + 1;
                }
                _ => {}
            }
        }
        if let Some(e) = line[piece_from..inner_to].find('=') {
            pairs.push((
                trimmed(piece_from, piece_from + e),
                trimmed(piece_from + e + 1, inner_to),
            ));
        }
    }
    pairs
}

/// The line [`narrow_to_field`] looks for.
pub(super) enum Wanted {
    /// `key = ...`.
    Key(String),
    /// `... = value`, the value as written.
    Value(String),
    /// `... = [a, b, ...]` of this many elements.
    ArrayOf(usize),
}

impl Wanted {
    fn matches(&self, key: &str, value: &str) -> bool {
        match self {
            Wanted::Key(k) => key == k,
            Wanted::Value(v) => value == v || value.trim_matches('\'') == v.trim_matches('"'),
            Wanted::ArrayOf(n) => value
                .strip_prefix('[')
                .and_then(|v| v.strip_suffix(']'))
                .is_some_and(|items| {
                    items.split(',').filter(|i| !i.trim().is_empty()).count() == *n
                }),
        }
    }
}

/// A header's dotted `name` with each prefix that is an array of tables given the index of
/// its last table: `particles.emitters` after two `[[particles]]` is `particles[1].emitters`.
pub(super) fn within_parent(
    name: &str,
    last_index: &std::collections::HashMap<String, usize>,
) -> String {
    let mut resolved = String::new();
    let parts: Vec<&str> = name.split('.').map(str::trim).collect();
    for (k, part) in parts.iter().enumerate() {
        if k > 0 {
            resolved.push('.');
        }
        resolved.push_str(part);
        if k + 1 < parts.len()
            && let Some(i) = last_index.get(&resolved)
        {
            resolved = format!("{resolved}[{i}]");
        }
    }
    resolved
}

/// The dotted key whose value is open at the end of `line_start` (a line cut at an offset):
/// `a = 1` gives `a`; `mesh = { kind = "x", rings = ` gives `mesh.rings` (inline tables are
/// followed to any depth; commas inside arrays and strings do not end a pair).
pub(super) fn open_keys(line_start: &str) -> Option<String> {
    let mut keys: Vec<String> = Vec::new();
    let mut pending = String::new();
    let (mut brackets, mut in_string) = (0u32, false);
    for c in line_start.chars() {
        match c {
            '"' => in_string = !in_string,
            _ if in_string => {}
            '[' => brackets += 1,
            ']' => brackets = brackets.saturating_sub(1),
            _ if brackets > 0 => {}
            '=' => keys.push(std::mem::take(&mut pending).trim().to_string()),
            ',' | '}' => {
                keys.pop();
                pending.clear();
            }
            '{' => pending.clear(),
            c => pending.push(c),
        }
    }
    (!keys.is_empty() && keys.iter().all(|k| !k.is_empty())).then(|| keys.join("."))
}

/// Serde reports an error inside an internally tagged table (`[[lights]]`, meshes,
/// sources, emitters: their `kind` picks the variant) at the whole table, having buffered
/// it without positions (the span is the table's header, or the inline table). This finds
/// the offending line between the span's start and the next table header from the
/// message: the key of an unknown field (its key's span is returned), the one `key = value`
/// whose value is the one the message quotes, or the one array of the length it names (the
/// value's span); `span` itself when no single line matches.
pub(super) fn narrow_to_field(text: &str, span: Range<usize>, message: &str) -> Range<usize> {
    // Only a span that is a whole table (its header, or an inline table) is narrowed: serde
    // places errors in plain tables itself.
    let whole_table = text
        .get(span.clone())
        .is_some_and(|t| t.starts_with('[') || t.starts_with('{'));
    if !whole_table {
        return span;
    }
    // The table's lines: from the line of the reported span to the next table header.
    let start = text[..span.start.min(text.len())]
        .rfind('\n')
        .map_or(0, |k| k + 1);
    let body_end = text[span.end.min(text.len())..]
        .find("\n[")
        .map_or(text.len(), |k| span.end + k);
    let Some(inside) = text.get(start..body_end) else {
        return span;
    };
    let quoted = |m: &str| {
        let (_, rest) = m.split_once('`')?;
        rest.split_once('`').map(|(q, _)| q.to_string())
    };
    let wanted = if let Some(rest) = message.strip_prefix("unknown field ") {
        match quoted(rest) {
            Some(key) => Wanted::Key(key),
            None => return span,
        }
    } else if let Some(rest) = message.strip_prefix("invalid type: ") {
        // `string "x"`, ``integer `5` ``, ``floating point `1.5` ``, ``boolean `true` ``.
        match rest.strip_prefix("string ") {
            Some(s) => Wanted::Value(s.split(", expected").next().unwrap_or("").to_string()),
            None => match quoted(rest) {
                Some(v) => Wanted::Value(v),
                None => return span,
            },
        }
    } else if let Some(rest) = message.strip_prefix("invalid length ") {
        // `invalid length 4, expected an array of 3 numbers`: the array of 4 elements.
        match rest.split(',').next().and_then(|n| n.parse().ok()) {
            Some(n) => Wanted::ArrayOf(n),
            None => return span,
        }
    } else {
        return span;
    };
    let mut found = None;
    let mut at = start;
    for whole_line in inside.split_inclusive('\n') {
        let line = whole_line.split('#').next().unwrap_or("");
        for (key, value) in key_values(line, at) {
            if wanted.matches(&text[key.clone()], &text[value.clone()]) {
                if found.is_some() {
                    return span;
                }
                // An unknown field is shown at its key, a wrong value at the value.
                found = Some(if matches!(wanted, Wanted::Key(_)) {
                    key
                } else {
                    value
                });
            }
        }
        at += whole_line.len();
    }
    found.unwrap_or(span)
}
