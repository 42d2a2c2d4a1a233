//! A small strict JSON reader (RFC 8259) that keeps what the egg loader needs and
//! `serde_json::Value` throws away.
//!
//! Why not `serde_json`: its `Value` keeps neither duplicate keys nor where a
//! value was in the text, and serde_json reports a line and column only for its
//! own syntax errors. The egg loader's errors are mostly found after parsing (a
//! wrong type, a missing or duplicate key, an index out of range, a bad mesh),
//! and each of them names the line and column of the offending value; with
//! serde_json those messages would lose their position. (Float precision is not
//! the reason: the workspace enables serde_json's `float_roundtrip`, so it would
//! read shortest-representation doubles exactly too.) This reader stores numbers
//! as their raw text (converted with the correctly rounded
//! [`str::parse::<f64>`]), keeps object members in file order including
//! duplicates, and records the byte offset of every value so that those later
//! errors can cite a line and column. Writing JSON is left to serde_json, whose
//! shortest round-trip float output this reader reads back exactly.

use std::borrow::Cow;
use std::fmt;

/// Deepest array/object nesting accepted; deeper input is rejected instead of
/// overflowing the stack (the same limit serde_json uses).
pub const MAX_DEPTH: usize = 128;

/// A parsed JSON value, borrowing numbers and escape-free strings from the input.
#[derive(Debug, Clone, PartialEq)]
pub enum Value<'a> {
    /// `null`.
    Null,
    /// `true` or `false`.
    Bool(bool),
    /// A number, as its raw text (already checked against the JSON grammar).
    Number(&'a str),
    /// A string with escapes resolved.
    String(Cow<'a, str>),
    /// An array.
    Array(Vec<Spanned<'a>>),
    /// An object's members in file order; duplicate keys are kept.
    Object(Vec<Member<'a>>),
}

/// A value together with the byte offset where it starts in the input.
#[derive(Debug, Clone, PartialEq)]
pub struct Spanned<'a> {
    /// The value.
    pub value: Value<'a>,
    /// Byte offset of the value's first character.
    pub offset: usize,
}

/// One `"key": value` member of an object.
#[derive(Debug, Clone, PartialEq)]
pub struct Member<'a> {
    /// The key with escapes resolved.
    pub key: Cow<'a, str>,
    /// Byte offset of the key's opening quote.
    pub key_offset: usize,
    /// The member's value.
    pub value: Spanned<'a>,
}

impl Value<'_> {
    /// A short human description for "expected ..., found ..." messages.
    pub fn describe(&self) -> String {
        match self {
            Value::Null => "null".to_string(),
            Value::Bool(b) => format!("the boolean {b}"),
            Value::Number(n) => format!("the number {}", clip(n)),
            Value::String(s) => format!("the string {:?}", clip(s)),
            Value::Array(a) => match a.len() {
                0 => "an empty array".to_string(),
                1 => "an array of 1 element".to_string(),
                n => format!("an array of {n} elements"),
            },
            Value::Object(_) => "an object".to_string(),
        }
    }
}

/// Shortens long text quoted in error messages.
fn clip(s: &str) -> Cow<'_, str> {
    const MAX: usize = 40;
    match s.char_indices().nth(MAX) {
        Some((i, _)) => Cow::Owned(format!("{}...", &s[..i])),
        None => Cow::Borrowed(s),
    }
}

/// A JSON syntax error with its position.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JsonError {
    /// What is wrong.
    pub message: String,
    /// Byte offset of the problem.
    pub offset: usize,
    /// 1-based line of the problem.
    pub line: usize,
    /// 1-based column (in characters) of the problem.
    pub column: usize,
    /// True when the input ended in the middle of a value (a truncated file).
    pub truncated: bool,
}

impl fmt::Display for JsonError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "line {}, column {}: {}",
            self.line, self.column, self.message
        )
    }
}

impl std::error::Error for JsonError {}

/// 1-based (line, column) of byte `offset` in `text`; columns count characters.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

/// Parses one JSON document (a single value, optionally preceded by a UTF-8 BOM
/// and surrounded by whitespace).
pub fn parse(text: &str) -> Result<Spanned<'_>, JsonError> {
    let mut p = Parser {
        text,
        bytes: text.as_bytes(),
        pos: 0,
    };
    // Editors on Windows like to prepend a BOM; it carries no meaning here.
    if text.starts_with('\u{feff}') {
        p.pos = 3;
    }
    p.skip_ws();
    let value = p.value(0)?;
    p.skip_ws();
    if p.pos < p.bytes.len() {
        return Err(p.error("unexpected content after the top-level value"));
    }
    Ok(value)
}

struct Parser<'a> {
    text: &'a str,
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Parser<'a> {
    fn error_at(&self, offset: usize, message: impl Into<String>) -> JsonError {
        let (line, column) = line_col(self.text, offset);
        JsonError {
            message: message.into(),
            offset,
            line,
            column,
            truncated: false,
        }
    }

    fn error(&self, message: impl Into<String>) -> JsonError {
        self.error_at(self.pos, message)
    }

    fn eof(&self, context: &str) -> JsonError {
        let mut e = self.error(format!(
            "unexpected end of input {context}: the file looks truncated"
        ));
        e.truncated = true;
        e
    }

    /// Describes the character at the cursor for "found ..." messages.
    fn found(&self) -> String {
        match self.text[self.pos..].chars().next() {
            Some(c) if c.is_control() => format!("the control character {c:?}"),
            Some(c) => format!("`{c}`"),
            None => "the end of input".to_string(),
        }
    }

    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    fn skip_ws(&mut self) {
        while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.peek() {
            self.pos += 1;
        }
    }

    fn value(&mut self, depth: usize) -> Result<Spanned<'a>, JsonError> {
        let offset = self.pos;
        let value = match self.peek() {
            None => return Err(self.eof("where a value was expected")),
            Some(b'{') => self.object(depth)?,
            Some(b'[') => self.array(depth)?,
            Some(b'"') => Value::String(self.string()?),
            Some(b'-' | b'0'..=b'9') => Value::Number(self.number()?),
            Some(b'a'..=b'z' | b'A'..=b'Z' | b'_') => self.literal()?,
            Some(_) => return Err(self.error(format!("expected a value, found {}", self.found()))),
        };
        Ok(Spanned { value, offset })
    }

    fn enter(&self, depth: usize) -> Result<usize, JsonError> {
        if depth >= MAX_DEPTH {
            return Err(self.error(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        Ok(depth + 1)
    }

    fn object(&mut self, depth: usize) -> Result<Value<'a>, JsonError> {
        let depth = self.enter(depth)?;
        self.pos += 1; // '{'
        let mut members = Vec::new();
        self.skip_ws();
        if self.peek() == Some(b'}') {
            self.pos += 1;
            return Ok(Value::Object(members));
        }
        loop {
            self.skip_ws();
            let key_offset = self.pos;
            match self.peek() {
                Some(b'"') => {}
                None => return Err(self.eof("inside an object")),
                Some(_) => {
                    return Err(self.error(format!("expected a quoted key, found {}", self.found())))
                }
            }
            let key = self.string()?;
            self.skip_ws();
            match self.peek() {
                Some(b':') => self.pos += 1,
                None => return Err(self.eof("inside an object")),
                Some(_) => {
                    return Err(
                        self.error(format!("expected `:` after a key, found {}", self.found()))
                    )
                }
            }
            self.skip_ws();
            let value = self.value(depth)?;
            members.push(Member {
                key,
                key_offset,
                value,
            });
            self.skip_ws();
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b'}') => {
                    self.pos += 1;
                    return Ok(Value::Object(members));
                }
                None => return Err(self.eof("inside an object")),
                Some(_) => {
                    return Err(self.error(format!(
                        "expected `,` or `}}` after an object member, found {}",
                        self.found()
                    )))
                }
            }
        }
    }

    fn array(&mut self, depth: usize) -> Result<Value<'a>, JsonError> {
        let depth = self.enter(depth)?;
        self.pos += 1; // '['
        let mut items = Vec::new();
        self.skip_ws();
        if self.peek() == Some(b']') {
            self.pos += 1;
            return Ok(Value::Array(items));
        }
        loop {
            self.skip_ws();
            items.push(self.value(depth)?);
            self.skip_ws();
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b']') => {
                    self.pos += 1;
                    return Ok(Value::Array(items));
                }
                None => return Err(self.eof("inside an array")),
                Some(_) => {
                    return Err(self.error(format!(
                        "expected `,` or `]` after an array element, found {}",
                        self.found()
                    )))
                }
            }
        }
    }

    /// Reads a bare word: `true`, `false`, `null`, or a helpful error for the
    /// non-JSON spellings other writers use for non-finite numbers.
    fn literal(&mut self) -> Result<Value<'a>, JsonError> {
        let start = self.pos;
        while let Some(b'a'..=b'z' | b'A'..=b'Z' | b'0'..=b'9' | b'_') = self.peek() {
            self.pos += 1;
        }
        let word = &self.text[start..self.pos];
        match word {
            "true" => Ok(Value::Bool(true)),
            "false" => Ok(Value::Bool(false)),
            "null" => Ok(Value::Null),
            _ if is_non_finite_word(word) => Err(self.error_at(
                start,
                format!("`{word}` is not valid JSON: JSON has no NaN or infinity, and non-finite numbers are not allowed"),
            )),
            _ => Err(self.error_at(start, format!("unknown literal `{}`", clip(word)))),
        }
    }

    /// Checks the JSON number grammar `-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`
    /// and returns the raw text.
    fn number(&mut self) -> Result<&'a str, JsonError> {
        let start = self.pos;
        if self.peek() == Some(b'-') {
            self.pos += 1;
            if let Some(b'a'..=b'z' | b'A'..=b'Z') = self.peek() {
                let word_start = self.pos;
                while let Some(b'a'..=b'z' | b'A'..=b'Z') = self.peek() {
                    self.pos += 1;
                }
                if is_non_finite_word(&self.text[word_start..self.pos]) {
                    return Err(self.error_at(
                        start,
                        format!("`{}` is not valid JSON: JSON has no NaN or infinity, and non-finite numbers are not allowed", &self.text[start..self.pos]),
                    ));
                }
                self.pos = word_start;
            }
        }
        match self.peek() {
            Some(b'0') => {
                self.pos += 1;
                if let Some(b'0'..=b'9') = self.peek() {
                    return Err(self.error("numbers must not have leading zeros"));
                }
            }
            Some(b'1'..=b'9') => self.digits(),
            None => return Err(self.eof("in a number")),
            Some(_) => return Err(self.error(format!("expected a digit, found {}", self.found()))),
        }
        if self.peek() == Some(b'.') {
            self.pos += 1;
            self.require_digit("after the decimal point")?;
        }
        if let Some(b'e' | b'E') = self.peek() {
            self.pos += 1;
            if let Some(b'+' | b'-') = self.peek() {
                self.pos += 1;
            }
            self.require_digit("in the exponent")?;
        }
        Ok(&self.text[start..self.pos])
    }

    fn digits(&mut self) {
        while let Some(b'0'..=b'9') = self.peek() {
            self.pos += 1;
        }
    }

    fn require_digit(&mut self, context: &str) -> Result<(), JsonError> {
        match self.peek() {
            Some(b'0'..=b'9') => {
                self.digits();
                Ok(())
            }
            None => Err(self.eof("in a number")),
            Some(_) => Err(self.error(format!(
                "expected a digit {context}, found {}",
                self.found()
            ))),
        }
    }

    fn string(&mut self) -> Result<Cow<'a, str>, JsonError> {
        let open = self.pos;
        self.pos += 1; // '"'
        let start = self.pos;
        // Fast path: no escapes, borrow straight from the input.
        loop {
            match self.peek() {
                None => return Err(self.eof("inside a string")),
                Some(b'"') => {
                    let s = &self.text[start..self.pos];
                    self.pos += 1;
                    return Ok(Cow::Borrowed(s));
                }
                Some(b'\\') => break,
                Some(b) if b < 0x20 => {
                    return Err(self.error(format!(
                        "unescaped {} inside the string that starts at line {}",
                        self.found(),
                        line_col(self.text, open).0
                    )))
                }
                Some(_) => self.pos += 1,
            }
        }
        let mut out = String::from(&self.text[start..self.pos]);
        loop {
            match self.peek() {
                None => return Err(self.eof("inside a string")),
                Some(b'"') => {
                    self.pos += 1;
                    return Ok(Cow::Owned(out));
                }
                Some(b'\\') => {
                    self.pos += 1;
                    let c = match self.peek() {
                        None => return Err(self.eof("inside a string")),
                        Some(b'"') => '"',
                        Some(b'\\') => '\\',
                        Some(b'/') => '/',
                        Some(b'b') => '\u{8}',
                        Some(b'f') => '\u{c}',
                        Some(b'n') => '\n',
                        Some(b'r') => '\r',
                        Some(b't') => '\t',
                        Some(b'u') => {
                            self.pos += 1;
                            out.push(self.unicode_escape()?);
                            continue;
                        }
                        Some(_) => {
                            return Err(self.error(format!(
                                "invalid escape `\\{}` in a string",
                                self.found().trim_matches('`')
                            )))
                        }
                    };
                    self.pos += 1;
                    out.push(c);
                }
                Some(b) if b < 0x20 => {
                    return Err(self.error(format!(
                        "unescaped {} inside the string that starts at line {}",
                        self.found(),
                        line_col(self.text, open).0
                    )))
                }
                Some(_) => {
                    // Copy one whole UTF-8 character; the input is a &str so it is valid.
                    let c = self.text[self.pos..].chars().next().unwrap_or('\u{fffd}');
                    out.push(c);
                    self.pos += c.len_utf8();
                }
            }
        }
    }

    /// Reads the XXXX of `\uXXXX` (cursor just past the `u`), combining surrogate pairs.
    fn unicode_escape(&mut self) -> Result<char, JsonError> {
        let start = self.pos - 2;
        let high = self.hex4()?;
        let code = if (0xD800..0xDC00).contains(&high) {
            if self.bytes.get(self.pos..self.pos + 2) != Some(b"\\u") {
                return Err(self.error_at(start, "unpaired surrogate in a \\u escape"));
            }
            self.pos += 2;
            let low = self.hex4()?;
            if !(0xDC00..0xE000).contains(&low) {
                return Err(self.error_at(start, "unpaired surrogate in a \\u escape"));
            }
            0x10000 + ((high - 0xD800) << 10) + (low - 0xDC00)
        } else {
            high
        };
        char::from_u32(code)
            .ok_or_else(|| self.error_at(start, "unpaired surrogate in a \\u escape"))
    }

    fn hex4(&mut self) -> Result<u32, JsonError> {
        let mut v = 0;
        for _ in 0..4 {
            let d = match self.peek() {
                None => return Err(self.eof("inside a string")),
                Some(b) => (b as char).to_digit(16).ok_or_else(|| {
                    self.error(format!(
                        "expected a hex digit in a \\u escape, found {}",
                        self.found()
                    ))
                })?,
            };
            v = v * 16 + d;
            self.pos += 1;
        }
        Ok(v)
    }
}

fn is_non_finite_word(word: &str) -> bool {
    matches!(
        word.to_ascii_lowercase().as_str(),
        "nan" | "inf" | "infinity"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> JsonError {
        parse(text).expect_err(text)
    }

    #[test]
    fn parses_all_value_kinds() {
        let v = parse(
            " {\"a\": [1, -2.5e3, true, false, null], \"b\\n\\u00e9\\ud83d\\ude00\": \"x\"} ",
        )
        .unwrap();
        let Value::Object(members) = v.value else {
            panic!()
        };
        assert_eq!(members.len(), 2);
        assert_eq!(members[1].key, "b\né😀");
        let Value::Array(items) = &members[0].value.value else {
            panic!()
        };
        assert_eq!(items[1].value, Value::Number("-2.5e3"));
        assert_eq!(items[2].value, Value::Bool(true));
        assert_eq!(items[4].value, Value::Null);
    }

    #[test]
    fn keeps_duplicate_keys_and_offsets() {
        let text = "{\"k\": 1,\n \"k\": 2}";
        let Value::Object(m) = parse(text).unwrap().value else {
            panic!()
        };
        assert_eq!(m.len(), 2);
        assert_eq!(line_col(text, m[1].key_offset), (2, 2));
    }

    #[test]
    fn reports_positions_and_truncation() {
        let e = err("{\n  \"a\": [1, 2,\n");
        assert!(e.truncated);
        assert_eq!(e.line, 3);
        let e = err("{\"a\": 1 \"b\": 2}");
        assert!(!e.truncated);
        assert_eq!((e.line, e.column), (1, 9));
        assert!(e.message.contains("expected `,` or `}`"), "{e}");
    }

    #[test]
    fn rejects_invalid_numbers_and_literals() {
        for (text, fragment) in [
            ("[01]", "leading zeros"),
            ("[1.]", "after the decimal point"),
            ("[1e]", "in the exponent"),
            ("[-]", "expected a digit"),
            ("[+1]", "expected a value"),
            ("[NaN]", "JSON has no NaN"),
            ("[-Infinity]", "JSON has no NaN"),
            ("[nul]", "unknown literal"),
            ("[\"a\tb\"]", "unescaped"),
            ("[\"\\x\"]", "invalid escape"),
            ("[\"\\ud800\"]", "unpaired surrogate"),
            ("[1] 2", "after the top-level value"),
            ("", "truncated"),
        ] {
            let e = err(text);
            assert!(e.message.contains(fragment), "{text:?}: {e}");
        }
    }

    #[test]
    fn limits_nesting_depth() {
        let deep = "[".repeat(100_000);
        assert!(err(&deep).message.contains("nesting deeper"));
        let ok = format!("{}{}", "[".repeat(MAX_DEPTH), "]".repeat(MAX_DEPTH));
        assert!(parse(&ok).is_ok());
    }

    #[test]
    fn columns_count_characters() {
        assert_eq!(line_col("é\néé x", 7), (2, 3));
    }

    #[test]
    fn escapes_and_non_ascii_text_decode() {
        let v = parse("\u{feff}[\"q\\\"b\\\\s\\/f\\bx\\fy\\rz\\t é\"]").unwrap();
        let Value::Array(items) = v.value else {
            panic!()
        };
        assert_eq!(items[0].offset, 4, "offsets count the BOM's three bytes");
        assert_eq!(
            items[0].value,
            Value::String("q\"b\\s/f\u{8}x\u{c}y\rz\t é".into())
        );
    }

    #[test]
    fn string_errors_name_the_problem() {
        for (text, fragment, truncated) in [
            ("[\"abc", "inside a string", true),
            ("[\"a\\", "inside a string", true),
            ("[\"a\\nb", "inside a string", true),
            ("[\"a\\u12", "inside a string", true),
            (
                "[\"a\\u12x4\"]",
                "expected a hex digit in a \\u escape, found `x`",
                false,
            ),
            (
                "[\"a\\n\u{1}\"]",
                "unescaped the control character '\\u{1}' inside the string that starts at line 1",
                false,
            ),
            ("[\"\\ud800\\u0041\"]", "unpaired surrogate", false),
            ("[\"\\udc00\"]", "unpaired surrogate", false),
        ] {
            let e = err(text);
            assert!(e.message.contains(fragment), "{text:?}: {e}");
            assert_eq!(e.truncated, truncated, "{text:?}: {e}");
        }
    }

    #[test]
    fn describe_and_display_read_well() {
        let v = |t: &'static str| parse(t).unwrap().value.describe();
        assert_eq!(v("null"), "null");
        assert_eq!(v("[]"), "an empty array");
        assert_eq!(v("[1]"), "an array of 1 element");
        assert_eq!(v("[1, 2]"), "an array of 2 elements");
        assert_eq!(v("{}"), "an object");
        assert_eq!(v("false"), "the boolean false");
        let long = format!("\"{}\"", "é".repeat(50));
        let d = parse(&long).unwrap().value.describe();
        assert_eq!(d, format!("the string \"{}...\"", "é".repeat(40)));
        let e = err("[1,\n  }");
        assert_eq!(e.to_string(), format!("line 2, column 3: {}", e.message));
        assert!(e.message.contains("found `}`"), "{e}");
        // An offset inside a multi-byte character counts from its start.
        assert_eq!(line_col("aé", 2), (1, 2));
    }
}
