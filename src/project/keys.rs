//! Turning a TOML deserialisation error into a message that names the key (`piv.window`) and
//! the file, because serde's own message names only the type it expected.

use std::path::Path;

/// `path:line: key `a.b`: message`, the key found from the error's position in `text`.
pub fn describe(path: &Path, text: &str, err: &toml::de::Error) -> String {
    let message = err.message().trim();
    let Some(span) = err.span() else {
        return format!("{}: {message}", path.display());
    };
    let start = span.start.min(text.len());
    let line_no = line_of(text, start);
    let key = key_at(text, start, message);
    match key {
        Some(key) => format!("{}:{line_no}: key `{key}`: {message}", path.display()),
        None => format!("{}:{line_no}: {message}", path.display()),
    }
}

/// The line (from 1) of byte `pos` of `text`.
pub fn line_of(text: &str, pos: usize) -> usize {
    text[..pos.min(text.len())].matches('\n').count() + 1
}

/// The dotted key at byte `pos`: the table header above it, then the key(s) on its line.
fn key_at(text: &str, pos: usize, message: &str) -> Option<String> {
    let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[pos..].find('\n').map_or(text.len(), |i| pos + i);
    let line = &text[line_start..line_end];
    let col = pos - line_start;
    let mut parts: Vec<String> = Vec::new();
    let header_here = table_header(line);
    if let Some(h) = header_here.clone() {
        // The error concerns a whole table (a missing or unexpected field of it).
        parts.push(h);
    } else {
        if let Some(table) = text[..line_start].lines().rev().find_map(table_header) {
            parts.push(table);
        }
        parts.extend(line_keys(&line[..col], &line[col..]));
    }
    // serde names the field when it is missing or unknown; the position is its table's.
    for prefix in ["missing field `", "unknown field `"] {
        if let Some(rest) = message.strip_prefix(prefix) {
            let name = rest.split('`').next().unwrap_or_default();
            if parts.last().map(String::as_str) != Some(name) {
                parts.push(name.to_string());
            }
        }
    }
    (!parts.is_empty()).then(|| parts.join("."))
}

/// `[name]` or `[[name]]` → `name`.
fn table_header(line: &str) -> Option<String> {
    let t = line.split('#').next().unwrap_or_default().trim();
    let inner = t.strip_prefix('[')?.strip_suffix(']')?;
    let inner = inner
        .strip_prefix('[')
        .and_then(|s| s.strip_suffix(']'))
        .unwrap_or(inner);
    Some(inner.trim().to_string())
}

/// Keys of `before` (the line up to the error) that precede an `=`: the line's key and, in an
/// inline table, the inner key. When the error sits on a key itself, that key is added.
fn line_keys(before: &str, after: &str) -> Vec<String> {
    let mut keys: Vec<String> = Vec::new();
    let mut rest = before;
    while let Some(eq) = rest.find('=') {
        let k = last_ident(&rest[..eq]);
        if !k.is_empty() {
            keys.push(k.to_string());
        }
        rest = &rest[eq + 1..];
    }
    // The position is on a key (`windw = 3`), not on a value.
    let tail = after.split('=').next().unwrap_or_default();
    let on_key = after.contains('=') && !tail.contains(['"', '[', '{', ',']);
    if on_key {
        let joined = format!("{}{}", last_ident(rest), tail.trim_end());
        let k = last_ident(&joined);
        if !k.is_empty() {
            keys.push(k.to_string());
        }
    }
    if keys.len() > 2 {
        let last = keys.pop().expect("non-empty");
        keys.truncate(1);
        keys.push(last);
    }
    keys
}

fn last_ident(s: &str) -> &str {
    let s = s.trim_end();
    let start = s
        .rfind(|c: char| !(c.is_alphanumeric() || c == '_' || c == '-' || c == '.'))
        .map_or(0, |i| i + c_len(s, i));
    &s[start..]
}

fn c_len(s: &str, i: usize) -> usize {
    s[i..].chars().next().map_or(1, char::len_utf8)
}
