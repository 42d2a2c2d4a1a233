//! `--set NAME=VALUE`: overriding a script's top-level `const` declarations
//! from the command line, with an error for names the script does not declare.
//!
//! The declarations are found with Rhai's own tokenizer (its `internals`
//! feature, hence the exact version pin in Cargo.toml), so comments, strings
//! containing `;`, several constants on one line and values spanning lines
//! are all read the way Rhai reads them; only the initializer expression's
//! text is replaced, everything else in the file is left byte for byte.

use rhai::{Engine, Token};

/// The kind of value a constant's initializer declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstKind {
    /// An integer literal (possibly negative).
    Integer,
    /// A floating-point literal (possibly negative).
    Float,
    /// A string literal.
    Str,
    /// `true` or `false`.
    Bool,
    /// Any other expression (`2 * PI()`, `[1, 2]`…).
    Expression,
}

/// One top-level `const NAME = expr;` of a script.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConstDecl {
    /// The constant's name.
    pub name: String,
    /// The initializer's text, exactly as written.
    pub value: String,
    /// Byte range of the initializer in the source.
    pub span: std::ops::Range<usize>,
    /// 1-based line of the declaration.
    pub line: usize,
    /// The literal kind of the initializer.
    pub kind: ConstKind,
}

/// Byte offset of a tokenizer position (1-based line, 1-based char column).
struct Lines<'a> {
    src: &'a str,
    starts: Vec<usize>,
}

impl<'a> Lines<'a> {
    fn new(src: &'a str) -> Lines<'a> {
        let mut starts = vec![0];
        starts.extend(src.match_indices('\n').map(|(i, _)| i + 1));
        Lines { src, starts }
    }

    fn offset(&self, pos: rhai::Position) -> usize {
        let (Some(line), Some(col)) = (pos.line(), pos.position()) else {
            return self.src.len();
        };
        let Some(&start) = self.starts.get(line - 1) else {
            return self.src.len();
        };
        let rest = &self.src[start..];
        rest.char_indices()
            .nth(col.saturating_sub(1))
            .map_or(self.src.len(), |(i, _)| start + i)
    }
}

/// A token of interest with its byte offset.
struct Tok {
    token: Token,
    at: usize,
}

/// The script's tokens (comments included), or the first lexical error.
fn tokens(source: &str) -> Result<Vec<Tok>, String> {
    let engine = Engine::new_raw();
    let inputs = [source];
    let (mut it, control) = engine.lex(&inputs);
    it.state.include_comments = true;
    let lines = Lines::new(source);
    let mut out = Vec::new();
    // Brace depths at which an interpolated string's `${ … }` closes: the
    // tokenizer must then be told to read text again (what Rhai's parser does).
    let mut interp: Vec<usize> = Vec::new();
    let mut depth = 0usize;
    let mut open_interp = false;
    let mut last = None;
    for (token, pos) in it {
        // Every token starts after the one before. At the end of a text that
        // ends inside a block comment, the tokenizer (with comments on)
        // returns the same empty comment again and again: stop there.
        if last == Some(pos) {
            return Err("the script ends inside a comment".into());
        }
        last = Some(pos);
        match &token {
            Token::EOF => break,
            Token::LexError(e) => {
                return Err(format!(
                    "line {}: {e}",
                    pos.line().map_or("?".to_string(), |l| l.to_string())
                ))
            }
            Token::InterpolatedString(_) => open_interp = true,
            Token::LeftBrace | Token::MapStart => {
                if open_interp && matches!(token, Token::LeftBrace) {
                    interp.push(depth);
                    open_interp = false;
                }
                depth += 1;
            }
            Token::RightBrace => {
                depth = depth.saturating_sub(1);
                if interp.last() == Some(&depth) {
                    interp.pop();
                    control.borrow_mut().is_within_text = true;
                }
            }
            _ => {}
        }
        out.push(Tok {
            token,
            at: lines.offset(pos),
        });
    }
    Ok(out)
}

fn kind_of(expr: &[&Tok]) -> ConstKind {
    let t: Vec<&Token> = expr.iter().map(|t| &t.token).collect();
    match t.as_slice() {
        [Token::IntegerConstant(_)]
        | [Token::UnaryMinus | Token::Minus, Token::IntegerConstant(_)] => ConstKind::Integer,
        [Token::FloatConstant(_)] | [Token::UnaryMinus | Token::Minus, Token::FloatConstant(_)] => {
            ConstKind::Float
        }
        [Token::StringConstant(_)] => ConstKind::Str,
        [Token::True] | [Token::False] => ConstKind::Bool,
        _ => ConstKind::Expression,
    }
}

/// The script's top-level `const` declarations, in order.
pub fn declared_constants(source: &str) -> Result<Vec<ConstDecl>, String> {
    let toks = tokens(source)?;
    let mut out = Vec::new();
    let mut depth = 0i64;
    let mut k = 0;
    let is_comment = |t: &Tok| matches!(t.token, Token::Comment(_));
    while k < toks.len() {
        match &toks[k].token {
            Token::LeftBrace | Token::MapStart | Token::LeftParen | Token::LeftBracket => {
                depth += 1
            }
            Token::RightBrace | Token::RightParen | Token::RightBracket => depth -= 1,
            Token::Const if depth == 0 => {
                // `const NAME = expr ;` with comments allowed between tokens.
                let code: Vec<usize> = (k + 1..toks.len())
                    .filter(|&j| !is_comment(&toks[j]))
                    .take(2)
                    .collect();
                if let [n, e] = code.as_slice() {
                    if let (Token::Identifier(name), Token::Equals) =
                        (&toks[*n].token, &toks[*e].token)
                    {
                        let mut d = 0i64;
                        let mut j = e + 1;
                        let mut expr: Vec<usize> = Vec::new();
                        while j < toks.len() {
                            match &toks[j].token {
                                Token::SemiColon if d == 0 => break,
                                Token::LeftBrace
                                | Token::MapStart
                                | Token::LeftParen
                                | Token::LeftBracket => d += 1,
                                Token::RightBrace | Token::RightParen | Token::RightBracket => {
                                    d -= 1
                                }
                                _ => {}
                            }
                            if d < 0 {
                                break;
                            }
                            if !is_comment(&toks[j]) {
                                expr.push(j);
                            }
                            j += 1;
                        }
                        if let (Some(&first), Some(&last)) = (expr.first(), expr.last()) {
                            let start = toks[first].at;
                            // The expression ends where the next token (a
                            // comment or the `;`) starts, less whitespace.
                            let next = toks.get(last + 1).map_or(source.len(), |t| t.at);
                            let end = start + source[start..next].trim_end().len();
                            let line = source[..toks[k].at].matches('\n').count() + 1;
                            let refs: Vec<&Tok> = expr.iter().map(|&i| &toks[i]).collect();
                            out.push(ConstDecl {
                                name: name.to_string(),
                                value: source[start..end].to_string(),
                                span: start..end,
                                line,
                                kind: kind_of(&refs),
                            });
                        }
                        k = j;
                        continue;
                    }
                }
            }
            _ => {}
        }
        k += 1;
    }
    Ok(out)
}

/// Top-level `const` declarations as (0-based line index, (name, value
/// text)); an unreadable script has none.
pub fn declared_consts(source: &str) -> Vec<(usize, (String, String))> {
    declared_constants(source)
        .unwrap_or_default()
        .into_iter()
        .map(|d| (d.line - 1, (d.name, d.value)))
        .collect()
}

/// A Rhai string literal for `s`.
fn quote(s: &str) -> String {
    let mut q = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            '\n' => q.push_str("\\n"),
            '\t' => q.push_str("\\t"),
            '\r' => q.push_str("\\r"),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                q.push_str(&format!("\\x{:02x}", c as u32))
            }
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

/// A float literal Rhai reads back as the same `f64`.
fn float_literal(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains('.') {
        s
    } else if let Some(e) = s.find('e') {
        format!("{}.0{}", &s[..e], &s[e..])
    } else {
        format!("{s}.0")
    }
}

/// The literal to write for `value` in place of `decl`'s initializer: the
/// declared kind wins (an integer given for a float constant becomes a
/// float; a non-integer for an integer constant is an error).
pub fn literal_for(decl: &ConstDecl, value: &str) -> Result<String, String> {
    let name = &decl.name;
    let declared = format!("`const {name} = {};` (line {})", decl.value, decl.line);
    let number = value.trim().replace('_', "");
    match decl.kind {
        ConstKind::Str => Ok(quote(value)),
        ConstKind::Bool => match value.trim() {
            "true" | "false" => Ok(value.trim().to_string()),
            _ => Err(format!(
                "{name} is a bool constant ({declared}): expected true or false, got `{value}`"
            )),
        },
        ConstKind::Float => match number.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(float_literal(x)),
            Ok(_) => Err(format!(
                "{name} is a float constant ({declared}): expected a finite number, got `{value}`"
            )),
            Err(_) => Err(format!(
                "{name} is a float constant ({declared}): expected a number, got `{value}`"
            )),
        },
        ConstKind::Integer => match number.parse::<i64>() {
            Ok(i) => Ok(i.to_string()),
            // `4.0` or `1e4` name an integer exactly; `4.5` does not.
            Err(_) => match number.parse::<f64>() {
                Ok(x) if x.is_finite() && x.fract() == 0.0 && x.abs() < 9e15 => {
                    Ok((x as i64).to_string())
                }
                _ => Err(format!(
                    "{name} is an integer constant ({declared}): expected an integer, got `{value}`"
                )),
            },
        },
        // No declared kind: the value's own form.
        ConstKind::Expression => {
            if let Ok(i) = number.parse::<i64>() {
                Ok(i.to_string())
            } else if let Some(x) = number.parse::<f64>().ok().filter(|x| x.is_finite()) {
                Ok(float_literal(x))
            } else if matches!(value.trim(), "true" | "false") {
                Ok(value.trim().to_string())
            } else {
                Ok(quote(value))
            }
        }
    }
}

/// The canonical text of `--set NAME=VALUE` for this script: the literal the
/// override writes (so `10` and `10.0` for a float constant are one value),
/// unquoted for string constants. Ensembles hash it into member seeds.
pub fn canonical_value(source: &str, name: &str, value: &str) -> Result<String, String> {
    let declared = declared_constants(source)?;
    let Some(decl) = declared.iter().find(|d| d.name == name) else {
        let names: Vec<&str> = declared.iter().map(|d| d.name.as_str()).collect();
        return Err(format!(
            "{name}: the script declares no top-level `const {name}`; its constants are: {}",
            if names.is_empty() {
                "(none)".to_string()
            } else {
                names.join(", ")
            }
        ));
    };
    if decl.kind == ConstKind::Str {
        return Ok(value.to_string());
    }
    literal_for(decl, value).map_err(|e| format!("{name}={value}: {e}"))
}

/// Replace the initializer of the first top-level `const NAME = ...;` of
/// each overridden name (the last `--set` of a name wins).
pub fn apply_overrides(source: &str, sets: &[(String, String)]) -> Result<String, String> {
    if sets.is_empty() {
        return Ok(source.to_string());
    }
    let declared =
        declared_constants(source).map_err(|e| format!("--set: cannot read the script: {e}"))?;
    let mut edits: Vec<(std::ops::Range<usize>, String)> = Vec::new();
    for (k, (name, value)) in sets.iter().enumerate() {
        if sets[k + 1..].iter().any(|(n, _)| n == name) {
            continue;
        }
        let Some(decl) = declared.iter().find(|d| d.name == *name) else {
            let mut names: Vec<&str> = declared.iter().map(|d| d.name.as_str()).collect();
            names.dedup();
            return Err(format!(
                "--set {name}: the script declares no top-level `const {name}`; its constants are: {}",
                if names.is_empty() {
                    "(none)".to_string()
                } else {
                    names.join(", ")
                }
            ));
        };
        let literal = literal_for(decl, value).map_err(|e| format!("--set {name}={value}: {e}"))?;
        edits.push((decl.span.clone(), literal));
    }
    edits.sort_by_key(|(r, _)| std::cmp::Reverse(r.start));
    let mut out = source.to_string();
    for (r, text) in edits {
        out.replace_range(r, &text);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(src: &str, name: &str, value: &str) -> Result<String, String> {
        apply_overrides(src, &[(name.to_string(), value.to_string())])
    }

    fn values(src: &str) -> Vec<(String, String)> {
        declared_constants(src)
            .unwrap()
            .into_iter()
            .map(|d| (d.name, d.value))
            .collect()
    }

    #[test]
    fn a_line_comment_with_a_semicolon_stays() {
        let s = "const SWEEPS = 100; // a;b\nlet x = SWEEPS;\n";
        assert_eq!(
            set(s, "SWEEPS", "200").unwrap(),
            "const SWEEPS = 200; // a;b\nlet x = SWEEPS;\n"
        );
    }

    #[test]
    fn a_block_comment_with_a_semicolon_stays() {
        let s = "const SWEEPS = 100; /* a;b */\n";
        assert_eq!(
            set(s, "SWEEPS", "200").unwrap(),
            "const SWEEPS = 200; /* a;b */\n"
        );
        let s = "const SWEEPS = /* x; */ 100 /* y; */;\n";
        assert_eq!(
            set(s, "SWEEPS", "7").unwrap(),
            "const SWEEPS = /* x; */ 7 /* y; */;\n"
        );
    }

    #[test]
    fn several_constants_on_one_line() {
        let s = "const SWEEPS = 100; const K = 2.0;\n";
        assert_eq!(
            set(s, "SWEEPS", "200").unwrap(),
            "const SWEEPS = 200; const K = 2.0;\n"
        );
        assert_eq!(
            set(s, "K", "3.0").unwrap(),
            "const SWEEPS = 100; const K = 3.0;\n"
        );
        assert_eq!(
            set(s, "K", "3").unwrap(),
            "const SWEEPS = 100; const K = 3.0;\n"
        );
    }

    #[test]
    fn a_value_over_several_lines() {
        let s = "const V =\n   [1, 2,\n    3];\nconst W = (1 +\n 2);\n";
        assert_eq!(
            set(s, "W", "5").unwrap(),
            "const V =\n   [1, 2,\n    3];\nconst W = 5;\n"
        );
        assert_eq!(values(s)[0].1, "[1, 2,\n    3]");
    }

    #[test]
    fn strings_with_semicolons_and_quotes() {
        let s = "const NAME = \"a;b\"; const N = 1;\n";
        assert_eq!(
            set(s, "NAME", "x\"y;z").unwrap(),
            "const NAME = \"x\\\"y;z\"; const N = 1;\n"
        );
        assert_eq!(values(&set(s, "N", "4").unwrap())[0].1, "\"a;b\"");
    }

    #[test]
    fn the_declared_type_wins() {
        let s = "const N = 10;\nconst X = 1.5;\nconst B = true;\nconst E = -3;\n";
        assert_eq!(values(&set(s, "X", "2").unwrap())[1].1, "2.0");
        assert_eq!(values(&set(s, "X", "1e-7").unwrap())[1].1, "1.0e-7");
        assert_eq!(values(&set(s, "N", "1_000").unwrap())[0].1, "1000");
        assert_eq!(values(&set(s, "E", "-8").unwrap())[3].1, "-8");
        let e = set(s, "N", "2.5").unwrap_err();
        assert!(
            e.contains("N is an integer constant (`const N = 10;` (line 1))")
                && e.contains("expected an integer, got `2.5`"),
            "{e}"
        );
        let e = set(s, "B", "yes").unwrap_err();
        assert!(e.contains("bool constant") && e.contains("`yes`"), "{e}");
        assert_eq!(values(&set(s, "B", "false").unwrap())[2].1, "false");
        let e = set(s, "X", "nan").unwrap_err();
        assert!(e.contains("expected a finite number"), "{e}");
    }

    #[test]
    fn unknown_names_list_the_constants() {
        let s = "const A = 1; const B = 2;\nfn f() { const C = 3; C }\n";
        let e = set(s, "Z", "1").unwrap_err();
        assert!(
            e.contains("no top-level `const Z`") && e.contains("A, B"),
            "{e}"
        );
        assert!(
            !e.contains('C'.to_string().as_str()) || !e.contains(", C"),
            "{e}"
        );
        // Inside a function body is not top level.
        assert!(set(s, "C", "4").is_err());
    }

    #[test]
    fn nested_blocks_maps_and_interpolations_are_not_top_level() {
        let s = "let m = #{ a: 1 };\nif true { const X = 1; }\nlet t = `x ${ 1 + 2 } y; const Z = 3;`;\nconst Y = 2;\n";
        let v = values(s);
        assert_eq!(v, vec![("Y".to_string(), "2".to_string())]);
        assert_eq!(
            set(s, "Y", "9").unwrap(),
            s.replace("const Y = 2;", "const Y = 9;")
        );
    }

    #[test]
    fn the_repository_scripts_keep_every_other_byte() {
        let s = include_str!("../../../scripts/biconcave.rhai");
        let out = set(s, "SWEEPS", "3000").unwrap();
        assert_eq!(
            out,
            s.replacen("const SWEEPS = 60000;", "const SWEEPS = 3000;", 1)
        );
        let out = set(s, "KAPPA", "20").unwrap();
        assert_eq!(
            out,
            s.replacen("const KAPPA = 10.0;", "const KAPPA = 20.0;", 1)
        );
    }

    use proptest::prelude::*;

    /// One generated constant: its declaration kind, initializer text, and
    /// the value to give it with the literal `--set` must write.
    fn constant() -> impl Strategy<Value = (String, String, String)> {
        prop_oneof![
            (-1000i64..1000, 0i64..100000).prop_map(|(a, b)| (
                a.to_string(),
                b.to_string(),
                b.to_string()
            )),
            (-1e3f64..1e3, 0i64..1000).prop_map(|(a, b)| (
                float_literal(a),
                b.to_string(),
                float_literal(b as f64)
            )),
            ("[a-z;\"/* ]{0,8}", "[a-z;/ ]{0,8}").prop_map(|(a, b)| (
                quote(&a),
                b.clone(),
                quote(&b)
            )),
            any::<(bool, bool)>().prop_map(|(a, b)| (a.to_string(), b.to_string(), b.to_string())),
            // Multi-line and compound initializers: no declared kind.
            (0i64..50, 0i64..50).prop_map(|(a, b)| (
                format!("[{a}, /* ; */\n    {a} + 1]"),
                b.to_string(),
                b.to_string()
            )),
            (0i64..50, 0i64..50).prop_map(|(a, b)| (
                format!("(1 +\n // x;y\n {a})"),
                b.to_string(),
                b.to_string()
            )),
        ]
    }

    /// What goes between declarations: spaces, newlines, comments with
    /// `;`, statements with strings and blocks holding their own `const`.
    fn filler() -> impl Strategy<Value = String> {
        prop_oneof![
            Just(" ".to_string()),
            Just("\n".to_string()),
            Just(" // a;b const Q = 1;\n".to_string()),
            Just(" /* c;d\n const R = 2; */ ".to_string()),
            Just("\nlet s = \"x;y const T = 3;\";\n".to_string()),
            Just("\nif true { const U = 4; }\n".to_string()),
            Just("\nlet t = `v ${ 1 + 2 } w; const W = 5;`;\n".to_string()),
            Just("\nlet m = #{ a: 1, b: \"};\" };\n".to_string()),
        ]
    }

    /// Assemble a script of constants C0.. with fillers between them; the
    /// initializer of constant `target` is `with` (or its original).
    fn assemble(
        consts: &[(String, String, String)],
        fill: &[String],
        target: usize,
        with: Option<&str>,
    ) -> String {
        let mut s = String::new();
        for (k, (init, _, _)) in consts.iter().enumerate() {
            let v = if k == target {
                with.unwrap_or(init)
            } else {
                init
            };
            s += &format!("const C{k} = {v};");
            s += &fill[k % fill.len()];
        }
        s
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// Only the named constant's initializer changes, to the literal
        /// of its declared kind; the result compiles like the input.
        #[test]
        fn only_the_named_value_changes(
            consts in prop::collection::vec(constant(), 1..6),
            fill in prop::collection::vec(filler(), 1..6),
            pick in any::<prop::sample::Index>(),
        ) {
            let target = pick.index(consts.len());
            let src = assemble(&consts, &fill, target, None);
            let (_, given, literal) = &consts[target];
            let out = apply_overrides(&src, &[(format!("C{target}"), given.clone())]).unwrap();
            prop_assert_eq!(&out, &assemble(&consts, &fill, target, Some(literal)));
            let before = declared_constants(&src).unwrap();
            let after = declared_constants(&out).unwrap();
            prop_assert_eq!(before.len(), consts.len());
            prop_assert_eq!(after.len(), consts.len());
            for (k, (b, a)) in before.iter().zip(&after).enumerate() {
                prop_assert_eq!(&b.name, &a.name);
                if k == target {
                    prop_assert_eq!(&a.value, literal);
                } else {
                    prop_assert_eq!(&a.value, &b.value);
                }
            }
            let engine = Engine::new_raw();
            prop_assert!(engine.compile(&src).is_ok(), "generated script does not compile: {src}");
            prop_assert!(engine.compile(&out).is_ok(), "rewritten script does not compile: {out}");
        }

        /// Arbitrary text, and text made of Rhai-ish fragments, never panics.
        #[test]
        fn arbitrary_text_never_panics(
            text in "\\PC{0,200}",
            parts in prop::collection::vec(prop_oneof![
                Just("const "), Just("A"), Just(" = "), Just(";"), Just("\""), Just("`"),
                Just("${"), Just("}"), Just("{"), Just("/*"), Just("*/"), Just("//"),
                Just("\n"), Just("#{"), Just("("), Just(")"), Just("1.5"), Just("'"), Just("\\"),
            ], 0..40),
            value in "\\PC{0,12}",
        ) {
            for src in [text, parts.concat()] {
                let _ = declared_constants(&src);
                let _ = apply_overrides(&src, &[("A".to_string(), value.clone())]);
            }
        }
    }
}
