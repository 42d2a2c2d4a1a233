//! What an ensemble is made of: `--grid NAME=…` axes, replicates, and the
//! members they span, each with its canonical `--set` values, directory and
//! seed (see [`member_seed`] for the hash).

use crate::script::overrides;
use std::collections::BTreeMap;

/// One `--grid NAME=values` axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The script constant it sets.
    pub name: String,
    /// Its values, as given (ranges expanded), in order.
    pub values: Vec<String>,
}

/// Parse `NAME=v1,v2,…` or `NAME=a:b:n` (n values from a to b inclusive,
/// evenly spaced; each printed with at most 12 significant digits so that
/// 0.1 steps do not come out as 0.30000000000000004).
pub fn parse_grid(spec: &str) -> Result<Grid, String> {
    let (name, rest) = spec
        .split_once('=')
        .ok_or_else(|| format!("--grid {spec}: expected NAME=v1,v2,… or NAME=a:b:n"))?;
    let name = name.trim().to_string();
    if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
        return Err(format!("--grid {spec}: `{name}` is not a constant name"));
    }
    let rest = rest.trim();
    let values: Vec<String> = if rest.contains(':') && !rest.contains(',') {
        let parts: Vec<&str> = rest.split(':').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(format!(
                "--grid {spec}: a range is a:b:n (start, end, count)"
            ));
        }
        let num = |s: &str, what: &str| -> Result<f64, String> {
            s.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("--grid {spec}: the range's {what} `{s}` is not a number"))
        };
        let (a, b) = (num(parts[0], "start")?, num(parts[1], "end")?);
        let n: usize = parts[2].parse().ok().filter(|&n| n >= 1).ok_or_else(|| {
            format!(
                "--grid {spec}: the range's count `{}` is not a positive integer",
                parts[2]
            )
        })?;
        if n == 1 && a != b {
            return Err(format!(
                "--grid {spec}: a count of 1 needs start = end (got {a} and {b})"
            ));
        }
        (0..n)
            .map(|k| {
                let x = if n == 1 {
                    a
                } else {
                    a + (b - a) * k as f64 / (n - 1) as f64
                };
                format_value(x)
            })
            .collect()
    } else {
        rest.split(',').map(|v| v.trim().to_string()).collect()
    };
    if values.iter().any(|v| v.is_empty()) {
        return Err(format!("--grid {spec}: an empty value"));
    }
    for (k, v) in values.iter().enumerate() {
        if values[..k].contains(v) {
            return Err(format!("--grid {spec}: the value {v} appears twice"));
        }
    }
    Ok(Grid { name, values })
}

/// A range value: integers as integers, otherwise 12 significant digits.
fn format_value(x: f64) -> String {
    let r: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    if r.fract() == 0.0 && r.abs() < 1e15 {
        format!("{}", r as i64)
    } else {
        format!("{r:?}")
    }
}

/// One member of an ensemble.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Member {
    /// Position in this command's enumeration (grids in the order given,
    /// the last fastest, then replicates); not part of the identity.
    pub index: usize,
    /// Every `--set` of the member (fixed sets and grid values), canonical,
    /// sorted by name.
    pub sets: BTreeMap<String, String>,
    /// The grid values only (they name the directory).
    pub grid_values: BTreeMap<String, String>,
    /// Replicate number, 0 ≤ r < --seeds.
    pub replicate: u64,
    /// The seed its updaters get (`--seed`).
    pub seed: u64,
    /// Its directory under --out.
    pub dir: String,
}

impl Member {
    /// The canonical identity: directory name (grid values and replicate).
    pub fn id(&self) -> &str {
        &self.dir
    }
}

/// The members spanned by `grids` × `replicates`, with canonical values
/// checked against the script's constants (`source`: the unmodified script).
pub fn members(
    source: &str,
    fixed: &[(String, String)],
    grids: &[Grid],
    replicates: u64,
    base_seed: u64,
) -> Result<Vec<Member>, String> {
    if replicates == 0 {
        return Err("--seeds must be at least 1".into());
    }
    let mut fixed_c = BTreeMap::new();
    for (k, v) in fixed {
        let c = overrides::canonical_value(source, k, v).map_err(|e| format!("--set {e}"))?;
        if fixed_c.insert(k.clone(), c).is_some() {
            return Err(format!("--set {k} is given twice"));
        }
    }
    let mut canon: Vec<(String, Vec<String>)> = Vec::new();
    for g in grids {
        if canon.iter().any(|(n, _)| *n == g.name) {
            return Err(format!("--grid {} is given twice", g.name));
        }
        if fixed_c.contains_key(&g.name) {
            return Err(format!("{} is both a --set and a --grid", g.name));
        }
        let mut vals = Vec::new();
        for v in &g.values {
            let c = overrides::canonical_value(source, &g.name, v)
                .map_err(|e| format!("--grid {e}"))?;
            if vals.contains(&c) {
                return Err(format!(
                    "--grid {}: {v} is the value {c} given twice",
                    g.name
                ));
            }
            vals.push(c);
        }
        canon.push((g.name.clone(), vals));
    }
    let combos: usize = canon.iter().map(|(_, v)| v.len()).product();
    let mut out = Vec::new();
    for c in 0..combos {
        // Mixed-radix digits, the last grid fastest.
        let mut rem = c;
        let mut grid_values = BTreeMap::new();
        for (name, vals) in canon.iter().rev() {
            grid_values.insert(name.clone(), vals[rem % vals.len()].clone());
            rem /= vals.len();
        }
        let mut sets = fixed_c.clone();
        sets.extend(grid_values.clone());
        for r in 0..replicates {
            out.push(Member {
                index: out.len(),
                seed: member_seed(base_seed, &sets, r),
                dir: member_dir(&grid_values, r),
                sets: sets.clone(),
                grid_values: grid_values.clone(),
                replicate: r,
            });
        }
    }
    Ok(out)
}

/// Directory name: `NAME=value_…_r<replicate>`, names sorted; characters
/// outside `[A-Za-z0-9.+-]` in a value become `_` with the value's hash
/// appended, so two values never share a directory.
pub fn member_dir(grid_values: &BTreeMap<String, String>, replicate: u64) -> String {
    let mut parts = Vec::new();
    for (k, v) in grid_values {
        let safe: String = v
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || ".+-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if safe == *v {
            parts.push(format!("{k}={v}"));
        } else {
            parts.push(format!("{k}={safe}~{:08x}", fnv1a64(v.as_bytes()) as u32));
        }
    }
    parts.push(format!("r{replicate}"));
    parts.join("_")
}

/// 64-bit FNV-1a.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// SplitMix64's output function (a bijection that mixes every bit).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A member's seed: SplitMix64 of the FNV-1a hash of the bytes
///
/// `"flippy-ensemble-v1"`, base seed (8 bytes little-endian), then for each
/// `--set` sorted by name: name, `=`, canonical value, `0x00`; then the
/// replicate (8 bytes little-endian);
///
/// reduced to 63 bits (a non-negative Rhai integer). It depends on nothing
/// else — not on the other members, `--jobs`, or the order of the flags — so
/// adding grid values or seeds leaves every existing member's seed as it was.
pub fn member_seed(base_seed: u64, sets: &BTreeMap<String, String>, replicate: u64) -> u64 {
    let mut bytes = b"flippy-ensemble-v1".to_vec();
    bytes.extend_from_slice(&base_seed.to_le_bytes());
    for (k, v) in sets {
        bytes.extend_from_slice(k.as_bytes());
        bytes.push(b'=');
        bytes.extend_from_slice(v.as_bytes());
        bytes.push(0);
    }
    bytes.extend_from_slice(&replicate.to_le_bytes());
    splitmix64(fnv1a64(&bytes)) >> 1
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "const KAPPA = 10.0;\nconst N = 3;\nconst NAME = \"a\";\n";

    #[test]
    fn ranges_and_lists() {
        let g = parse_grid("KAPPA=0.5:0.95:10").unwrap();
        assert_eq!(g.values.len(), 10);
        assert_eq!(g.values[1], "0.55");
        assert_eq!(g.values[9], "0.95");
        assert_eq!(parse_grid("N=1:3:3").unwrap().values, ["1", "2", "3"]);
        assert_eq!(parse_grid("N=4, 5").unwrap().values, ["4", "5"]);
        assert!(parse_grid("N=1:3").is_err());
        assert!(parse_grid("N=1,1").is_err());
        assert!(parse_grid("=1").is_err());
    }

    #[test]
    fn seeds_do_not_depend_on_other_members_or_flag_order() {
        let g1 = parse_grid("KAPPA=10,20").unwrap();
        let g2 = parse_grid("N=3,4").unwrap();
        let a = members(SRC, &[], &[g1.clone(), g2.clone()], 2, 7).unwrap();
        // More values, another order of flags, more replicates.
        let g1b = parse_grid("KAPPA=5,10.0,20").unwrap();
        let b = members(SRC, &[], &[g2, g1b], 3, 7).unwrap();
        assert_eq!(a.len(), 8);
        assert_eq!(b.len(), 18);
        for m in &a {
            let same = b.iter().find(|x| x.dir == m.dir).expect("member kept");
            assert_eq!(same.seed, m.seed, "{}", m.dir);
            assert_eq!(same.sets, m.sets);
        }
        // Distinct members get distinct seeds, and the base seed matters.
        let mut seeds: Vec<u64> = b.iter().map(|m| m.seed).collect();
        seeds.sort_unstable();
        seeds.dedup();
        assert_eq!(seeds.len(), b.len());
        let c = members(SRC, &[], &[parse_grid("KAPPA=10").unwrap()], 1, 8).unwrap();
        assert_ne!(c[0].seed, a[0].seed);
        assert!(a.iter().all(|m| m.seed < 1 << 63));
    }

    #[test]
    fn canonical_values_and_directories() {
        let a = members(SRC, &[], &[parse_grid("KAPPA=10").unwrap()], 1, 1).unwrap();
        assert_eq!(a[0].sets["KAPPA"], "10.0");
        assert_eq!(a[0].dir, "KAPPA=10.0_r0");
        let s = members(SRC, &[], &[parse_grid("NAME=a b,a/b").unwrap()], 1, 1).unwrap();
        assert_ne!(s[0].dir, s[1].dir);
        assert!(s
            .iter()
            .all(|m| !m.dir.contains('/') && !m.dir.contains(' ')));
        assert!(members(SRC, &[], &[parse_grid("KAPPA=10,10.0").unwrap()], 1, 1).is_err());
        assert!(members(SRC, &[], &[parse_grid("N=1.5").unwrap()], 1, 1).is_err());
        let e = members(SRC, &[], &[parse_grid("NOPE=1").unwrap()], 1, 1).unwrap_err();
        assert!(e.contains("NOPE") && e.contains("KAPPA"), "{e}");
        assert_eq!(members(SRC, &[], &[], 2, 1).unwrap()[1].dir, "r1");
    }

    /// The documented formula, evaluated by hand for one input: FNV-1a over
    /// the bytes, then SplitMix64, then the top 63 bits.
    #[test]
    fn seed_formula_is_the_documented_one() {
        let mut sets = BTreeMap::new();
        sets.insert("KAPPA".to_string(), "10.0".to_string());
        let mut bytes = b"flippy-ensemble-v1".to_vec();
        bytes.extend_from_slice(&3u64.to_le_bytes());
        bytes.extend_from_slice(b"KAPPA=10.0\0");
        bytes.extend_from_slice(&1u64.to_le_bytes());
        let mut h: u64 = 14695981039346656037;
        for b in bytes {
            h = (h ^ b as u64).wrapping_mul(1099511628211);
        }
        let mut z = h.wrapping_add(0x9e3779b97f4a7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        assert_eq!(member_seed(3, &sets, 1), (z ^ (z >> 31)) >> 1);
    }
}
