//! The subset of YAML that map_server files use: one flat mapping of `key: value` lines, where a
//! value is a plain or quoted scalar or a one-line flow list such as `[-10.0, 0.0, 0.0]`.
//!
//! Comments (`#` at the start of a line or after a space, outside quotes), blank lines and the
//! `---` / `...` document markers are accepted. Anything else (indented lines, block lists,
//! nested mappings, repeated keys) is a syntax error naming the line: silently misreading a map
//! is worse than refusing it.

use super::error::MapError;
use std::path::Path;

/// A value as written in the file.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A scalar, quotes removed and escapes resolved.
    Scalar(String),
    /// A flow list of scalars.
    List(Vec<String>),
}

/// One `key: value` line.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The key.
    pub key: String,
    /// The value.
    pub value: Value,
    /// 1-based line number.
    pub line: usize,
}

/// Parses a flat YAML document. `path` only names the file in errors.
pub fn parse(path: &Path, text: &str) -> Result<Vec<Entry>, MapError> {
    let syntax = |line: usize, message: String| MapError::Syntax { path: path.to_path_buf(), line, message };
    let mut entries: Vec<Entry> = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let content = strip_comment(raw).trim_end();
        if content.trim().is_empty() || (content == "---" && entries.is_empty()) {
            continue;
        }
        if content == "..." {
            break;
        }
        if content.starts_with([' ', '\t']) {
            return Err(syntax(line, "indented line: only flat `key: value` lines are supported".into()));
        }
        let Some((key, rest)) = split_key(content) else {
            return Err(syntax(line, format!("expected `key: value`, found `{content}`")));
        };
        if let Some(first) = entries.iter().find(|e| e.key == key) {
            return Err(syntax(line, format!("`{key}` is repeated (first on line {})", first.line)));
        }
        let rest = rest.trim();
        if rest.is_empty() {
            return Err(syntax(
                line,
                format!("`{key}` has no value (block lists and nested mappings are not supported)"),
            ));
        }
        let value = parse_value(rest).map_err(|m| syntax(line, format!("`{key}`: {m}")))?;
        entries.push(Entry { key: key.to_string(), value, line });
    }
    Ok(entries)
}

/// The line without its comment. A `#` starts a comment at the start of the line or after
/// whitespace, and never inside quotes (YAML 1.2, "comments").
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    let mut previous = ' ';
    for (at, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && previous.is_whitespace() => return &line[..at],
            None => {}
        }
        previous = c;
    }
    line
}

/// Splits `key: rest` at the first `:` followed by a space or the end of the line (a colon
/// inside a plain scalar, as in `C:\maps`, does not end the key).
fn split_key(content: &str) -> Option<(&str, &str)> {
    let bytes = content.as_bytes();
    let at = (0..bytes.len()).find(|&i| bytes[i] == b':' && bytes.get(i + 1).is_none_or(|b| *b == b' '))?;
    let key = &content[..at];
    let valid = !key.is_empty() && key.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    valid.then(|| (key, &content[at + 1..]))
}

fn parse_value(text: &str) -> Result<Value, String> {
    if let Some(inner) = text.strip_prefix('[') {
        let inner = inner.strip_suffix(']').ok_or("a list must close with `]` on the same line")?;
        if inner.trim().is_empty() {
            return Ok(Value::List(Vec::new()));
        }
        let items = split_list(inner)?;
        return items.iter().map(|item| scalar(item.trim())).collect::<Result<_, _>>().map(Value::List);
    }
    if text.starts_with('{') {
        return Err("flow mappings are not supported".into());
    }
    scalar(text).map(Value::Scalar)
}

/// Splits a flow list's inside at the commas that are outside quotes.
fn split_list(inner: &str) -> Result<Vec<&str>, String> {
    let mut items = Vec::new();
    let mut quote: Option<char> = None;
    let mut start = 0;
    for (at, c) in inner.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == ',' => {
                items.push(&inner[start..at]);
                start = at + 1;
            }
            None if c == '[' || c == '{' => return Err("nested collections are not supported".into()),
            None => {}
        }
    }
    items.push(&inner[start..]);
    if items.iter().any(|item| item.trim().is_empty()) {
        return Err("empty list item".into());
    }
    Ok(items)
}

/// A scalar: single-quoted (`''` is a quote), double-quoted (backslash escapes) or plain.
fn scalar(text: &str) -> Result<String, String> {
    if let Some(body) = text.strip_prefix('\'') {
        let mut out = String::new();
        let mut chars = body.chars();
        while let Some(c) = chars.next() {
            if c == '\'' {
                match chars.clone().next() {
                    Some('\'') => {
                        chars.next();
                        out.push('\'');
                    }
                    None => return Ok(out),
                    Some(_) => return Err(format!("text after the closing quote in {text}")),
                }
            } else {
                out.push(c);
            }
        }
        return Err(format!("unterminated quote in {text}"));
    }
    if let Some(body) = text.strip_prefix('"') {
        let mut out = String::new();
        let mut chars = body.chars();
        while let Some(c) = chars.next() {
            match c {
                '"' if chars.as_str().is_empty() => return Ok(out),
                '"' => return Err(format!("text after the closing quote in {text}")),
                '\\' => out.push(match chars.next() {
                    Some('n') => '\n',
                    Some('t') => '\t',
                    Some(e @ ('"' | '\\' | '/')) => e,
                    other => return Err(format!("unsupported escape \\{} in {text}", other.unwrap_or(' '))),
                }),
                c => out.push(c),
            }
        }
        return Err(format!("unterminated quote in {text}"));
    }
    Ok(text.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_ok(text: &str) -> Vec<Entry> {
        parse(Path::new("t.yaml"), text).unwrap()
    }

    fn syntax_line(text: &str) -> usize {
        match parse(Path::new("t.yaml"), text) {
            Err(MapError::Syntax { line, .. }) => line,
            other => panic!("expected a syntax error, got {other:?}"),
        }
    }

    #[test]
    fn scalars_lists_comments_and_quotes() {
        let entries = parse_ok(
            "---\n# a map\nimage: \"my map.pgm\"  # quoted, with a space\n\nresolution: 0.05\n\
             origin: [-10.0, 0, '1e-3'] \nname: a#b\nsingle: 'it''s'\nwin: C:\\maps\n...\nignored: x y z\n",
        );
        let values: Vec<(&str, &Value, usize)> =
            entries.iter().map(|e| (e.key.as_str(), &e.value, e.line)).collect();
        assert_eq!(
            values,
            [
                ("image", &Value::Scalar("my map.pgm".into()), 3),
                ("resolution", &Value::Scalar("0.05".into()), 5),
                ("origin", &Value::List(vec!["-10.0".into(), "0".into(), "1e-3".into()]), 6),
                ("name", &Value::Scalar("a#b".into()), 7),
                ("single", &Value::Scalar("it's".into()), 8),
                ("win", &Value::Scalar("C:\\maps".into()), 9),
            ]
        );
    }

    #[test]
    fn a_hash_inside_quotes_is_not_a_comment() {
        assert_eq!(parse_ok("image: \"a #1.pgm\"")[0].value, Value::Scalar("a #1.pgm".into()));
        assert_eq!(parse_ok("image: \"a\\\"b\"")[0].value, Value::Scalar("a\"b".into()));
    }

    #[test]
    fn malformed_lines_name_their_line() {
        assert_eq!(syntax_line("a: 1\nno colon here\n"), 2);
        assert_eq!(syntax_line("a: 1\n  b: 2\n"), 2);
        assert_eq!(syntax_line("a: 1\norigin:\n  - 0\n"), 2);
        assert_eq!(syntax_line("a: 1\n\na: 2\n"), 3);
        assert_eq!(syntax_line("o: [1, 2\n"), 1);
        assert_eq!(syntax_line("o: [1, , 2]\n"), 1);
        assert_eq!(syntax_line("o: [1, [2]]\n"), 1);
        assert_eq!(syntax_line("o: {a: 1}\n"), 1);
        assert_eq!(syntax_line("x: 1\ni: \"open\n"), 2);
        assert_eq!(syntax_line("i: 'a' b\n"), 1);
        assert_eq!(syntax_line("bad key: 1\n"), 1);
    }
}
