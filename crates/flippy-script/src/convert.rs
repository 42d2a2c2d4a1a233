//! Reading script values: object-map parameters with checked keys, numbers
//! that must be finite (and positive where a negative value is impossible).

use super::handles::{EnergySpec, McHandle, MeshHandle, MeshView, NodeView};
use rhai::{Dynamic, EvalAltResult, Map};

/// Script-facing result type.
pub type SResult<T> = Result<T, Box<EvalAltResult>>;

/// A runtime error with a plain message (Rhai attaches the call position).
pub fn err<T>(msg: impl Into<String>) -> SResult<T> {
    Err(Box::new(EvalAltResult::ErrorRuntime(
        Dynamic::from(msg.into()),
        rhai::Position::NONE,
    )))
}

/// The name a script knows a value's type by: flippy's handles by their
/// registered names (`Mesh`, `Updater`, ...), not their Rust paths.
pub fn type_name(v: &Dynamic) -> &'static str {
    if v.is::<MeshHandle>() {
        "Mesh"
    } else if v.is::<McHandle>() {
        "Updater"
    } else if v.is::<EnergySpec>() {
        "Energy"
    } else if v.is::<NodeView>() {
        "Node"
    } else if v.is::<MeshView>() {
        "MeshView"
    } else {
        v.type_name()
    }
}

/// Turn an engine error (a message or a typed error of a library crate) into
/// a script error with the same text.
pub fn lift<T, E: std::fmt::Display>(r: Result<T, E>) -> SResult<T> {
    r.or_else(|e| err(e.to_string()))
}

/// Named parameters of one script function call, with every key checked.
pub struct Params<'a> {
    func: &'a str,
    map: Map,
}

impl<'a> Params<'a> {
    /// Check that every key of `map` is one of `valid`; the error lists the
    /// valid keys (a typo must not pass silently).
    pub fn new(func: &'a str, map: Map, valid: &[&str]) -> SResult<Params<'a>> {
        let mut keys: Vec<&str> = map.keys().map(|k| k.as_str()).collect();
        keys.sort_unstable();
        for k in keys {
            if !valid.contains(&k) {
                let hint = valid
                    .iter()
                    .find(|v| similar(k, v))
                    .map(|v| format!(" (did you mean `{v}`?)"))
                    .unwrap_or_default();
                return err(format!(
                    "{func}: unknown parameter `{k}`{hint}; valid keys: {}",
                    valid.join(", ")
                ));
            }
        }
        Ok(Params { func, map })
    }

    /// A finite number (integers are accepted), if present.
    pub fn opt_f64(&self, key: &str) -> SResult<Option<f64>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => Ok(Some(number(v, &format!("{}: `{key}`", self.func))?)),
        }
    }

    /// A required finite number.
    pub fn f64(&self, key: &str) -> SResult<f64> {
        match self.opt_f64(key)? {
            Some(x) => Ok(x),
            None => err(format!("{}: missing required parameter `{key}`", self.func)),
        }
    }

    /// A finite number with a default.
    pub fn f64_or(&self, key: &str, default: f64) -> SResult<f64> {
        Ok(self.opt_f64(key)?.unwrap_or(default))
    }

    /// A number that must be > 0.
    pub fn positive(&self, key: &str, default: Option<f64>) -> SResult<f64> {
        let x = match (self.opt_f64(key)?, default) {
            (Some(x), _) => x,
            (None, Some(d)) => d,
            (None, None) => {
                return err(format!("{}: missing required parameter `{key}`", self.func))
            }
        };
        if x <= 0.0 {
            return err(format!("{}: `{key}` must be > 0, got {x}", self.func));
        }
        Ok(x)
    }

    /// A number that must be ≥ 0.
    pub fn non_negative(&self, key: &str, default: Option<f64>) -> SResult<f64> {
        let x = match (self.opt_f64(key)?, default) {
            (Some(x), _) => x,
            (None, Some(d)) => d,
            (None, None) => {
                return err(format!("{}: missing required parameter `{key}`", self.func))
            }
        };
        if x < 0.0 {
            return err(format!("{}: `{key}` must be ≥ 0, got {x}", self.func));
        }
        Ok(x)
    }

    /// A non-negative integer, if present.
    pub fn opt_uint(&self, key: &str) -> SResult<Option<u64>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => match v.as_int() {
                Ok(i) if i >= 0 => Ok(Some(i as u64)),
                Ok(i) => err(format!("{}: `{key}` must be ≥ 0, got {i}", self.func)),
                Err(_) => err(format!(
                    "{}: `{key}` must be an integer, got {}",
                    self.func,
                    type_name(v)
                )),
            },
        }
    }

    /// A boolean with a default.
    pub fn bool_or(&self, key: &str, default: bool) -> SResult<bool> {
        match self.map.get(key) {
            None => Ok(default),
            Some(v) => v.as_bool().or_else(|_| {
                err(format!(
                    "{}: `{key}` must be true or false, got {}",
                    self.func,
                    type_name(v)
                ))
            }),
        }
    }

    /// A string, if present.
    pub fn opt_str(&self, key: &str) -> SResult<Option<String>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => match v.clone().into_string() {
                Ok(s) => Ok(Some(s)),
                Err(_) => err(format!(
                    "{}: `{key}` must be a string, got {}",
                    self.func,
                    type_name(v)
                )),
            },
        }
    }

    /// The raw value, if present.
    pub fn get(&self, key: &str) -> Option<&Dynamic> {
        self.map.get(key)
    }
}

/// A finite number from a script value (INT or FLOAT).
pub fn number(v: &Dynamic, what: &str) -> SResult<f64> {
    let x = if let Ok(f) = v.as_float() {
        f
    } else if let Ok(i) = v.as_int() {
        i as f64
    } else {
        return err(format!("{what} must be a number, got {}", type_name(v)));
    };
    if !x.is_finite() {
        return err(format!("{what} must be a finite number, got {x}"));
    }
    Ok(x)
}

/// A list of node ids from a script array.
pub fn node_list(v: &Dynamic, what: &str, n_nodes: usize) -> SResult<Vec<u32>> {
    let arr = match v.clone().into_array() {
        Ok(a) => a,
        Err(_) => {
            return err(format!(
                "{what} must be an array of node ids, got {}",
                type_name(v)
            ))
        }
    };
    let mut out = Vec::with_capacity(arr.len());
    for x in &arr {
        match x.as_int() {
            Ok(i) if i >= 0 && (i as usize) < n_nodes => out.push(i as u32),
            Ok(i) => {
                return err(format!(
                    "{what}: node {i} does not exist (the mesh has {n_nodes} nodes)"
                ))
            }
            Err(_) => {
                return err(format!(
                    "{what} must contain integers, got {}",
                    type_name(x)
                ))
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// A 3-vector from a script array of three numbers.
pub fn vec3(v: &Dynamic, what: &str) -> SResult<[f64; 3]> {
    let arr = match v.clone().into_array() {
        Ok(a) if a.len() == 3 => a,
        _ => return err(format!("{what} must be an array of 3 numbers")),
    };
    Ok([
        number(&arr[0], what)?,
        number(&arr[1], what)?,
        number(&arr[2], what)?,
    ])
}

/// Two names are "similar" when one edit or a swap turns one into the other.
pub(crate) fn similar(a: &str, b: &str) -> bool {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let c = usize::from(a[i - 1] != b[j - 1]);
            d[i][j] = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + c);
        }
    }
    d[n][m] <= 2.min(n.max(m) / 3 + 1)
}

/// Convert a floating value array into a script array.
pub fn to_array(xs: &[f64]) -> rhai::Array {
    xs.iter().map(|&x| Dynamic::from_float(x)).collect()
}
