//! `--set NAME=VALUE`: overriding a script's top-level `const` declarations
//! from the command line, with an error for names the script does not declare.

/// Rewrite the first top-level `const NAME = ...;` of each overridden name.
/// Values keep the declared literal's kind: an integer given for a float
/// constant becomes a float; strings are quoted.
pub fn apply_overrides(source: &str, sets: &[(String, String)]) -> Result<String, String> {
    let mut lines: Vec<String> = source.lines().map(|l| l.to_string()).collect();
    let declared = declared_consts(source);
    for (name, value) in sets {
        let Some((line, old)) = declared
            .iter()
            .find(|(_, n)| n.0 == *name)
            .map(|(l, n)| (*l, n.1.clone()))
        else {
            let names: Vec<&str> = declared.iter().map(|(_, n)| n.0.as_str()).collect();
            return Err(format!(
                "--set {name}: the script declares no top-level `const {name}`; its constants are: {}",
                if names.is_empty() { "(none)".to_string() } else { names.join(", ") }
            ));
        };
        let literal = literal_for(&old, value).map_err(|e| format!("--set {name}={value}: {e}"))?;
        let l = &lines[line];
        let eq = l.find('=').unwrap();
        let semi = l.rfind(';').unwrap();
        let new = format!("{}= {}{}", &l[..eq], literal, &l[semi..]);
        lines[line] = new;
    }
    let mut out = lines.join("\n");
    out.push('\n');
    Ok(out)
}

/// Top-level `const` declarations: (line index, (name, old value text)).
pub fn declared_consts(source: &str) -> Vec<(usize, (String, String))> {
    let mut out = Vec::new();
    let mut depth: i64 = 0;
    for (k, line) in source.lines().enumerate() {
        let t = line.trim_start();
        if depth == 0 {
            if let Some(rest) = t.strip_prefix("const ") {
                if let (Some(eq), Some(semi)) = (rest.find('='), rest.rfind(';')) {
                    if eq < semi {
                        let name = rest[..eq].trim().to_string();
                        let val = rest[eq + 1..semi].trim().to_string();
                        if name.chars().all(|c| c.is_alphanumeric() || c == '_') {
                            out.push((k, (name, val)));
                        }
                    }
                }
            }
        }
        let code = line.split("//").next().unwrap_or("");
        depth += code.matches('{').count() as i64 - code.matches('}').count() as i64;
    }
    out
}

/// The canonical text of `--set NAME=VALUE` for this script: the literal the
/// override writes (so `10` and `10.0` for a float constant are one value),
/// unquoted for string constants. Ensembles hash it into member seeds.
pub fn canonical_value(source: &str, name: &str, value: &str) -> Result<String, String> {
    let declared = declared_consts(source);
    let Some((_, (_, old))) = declared.iter().find(|(_, n)| n.0 == name) else {
        let names: Vec<&str> = declared.iter().map(|(_, n)| n.0.as_str()).collect();
        return Err(format!(
            "{name}: the script declares no top-level `const {name}`; its constants are: {}",
            if names.is_empty() {
                "(none)".to_string()
            } else {
                names.join(", ")
            }
        ));
    };
    if old.starts_with('"') {
        return Ok(value.to_string());
    }
    literal_for(old, value).map_err(|e| format!("{name}={value}: {e}"))
}

fn literal_for(old: &str, value: &str) -> Result<String, String> {
    let old_is_str = old.starts_with('"');
    let old_is_bool = old == "true" || old == "false";
    let old_is_float = old.contains('.') || old.contains('e') && !old_is_str;
    if old_is_str {
        return Ok(format!("{:?}", value));
    }
    if old_is_bool {
        return match value {
            "true" | "false" => Ok(value.to_string()),
            _ => Err("expected true or false".into()),
        };
    }
    let v = value.replace('_', "");
    if old_is_float {
        let x: f64 = v
            .parse()
            .map_err(|_| format!("expected a number, got `{value}`"))?;
        if !x.is_finite() {
            return Err(format!("expected a finite number, got `{value}`"));
        }
        Ok(format!("{x:?}"))
    } else {
        match v.parse::<i64>() {
            Ok(i) => Ok(i.to_string()),
            Err(_) => match v.parse::<f64>() {
                Ok(x) if x.is_finite() && x.fract() == 0.0 && x.abs() < 9e15 => {
                    Ok((x as i64).to_string())
                }
                _ => Err(format!(
                    "the constant is an integer; expected an integer, got `{value}`"
                )),
            },
        }
    }
}
