//! The C++ flippy's egg JSON layout (`make_egg_data` + `json_dump`), on plain data.
//!
//! An egg is one JSON object keyed by node id as a decimal string, `"0"` to
//! `"N-1"`. Each value is an object with `pos` [x, y, z], `nn_ids` (neighbour ids
//! in oriented cyclic order), the geometric fields `area`, `volume`,
//! `unit_bending_energy`, `curvature_vec` (3 numbers), and `verlet_list`. This module owns
//! reading and writing that layout: [`parse_egg`] checks everything a file can get
//! wrong on its own (syntax, ids, field types, neighbour consistency) and names the
//! node, field, line and column; [`egg_to_json`] writes the same layout with keys
//! in the order the C++ writes them and every double in its shortest form that
//! reads back bit-identically. Only `pos` and `nn_ids` are required on read, so
//! hand-written eggs work; the mesh layer recomputes geometry anyway.

use std::fmt;
use std::path::Path;

use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

use super::json::{self, Member, Spanned, Value};

/// The field names a node may have, required ones first.
pub const FIELDS: [&str; 7] = [
    "pos",
    "nn_ids",
    "area",
    "volume",
    "unit_bending_energy",
    "curvature_vec",
    "verlet_list",
];

/// One node of an egg.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EggNode {
    /// Position.
    pub pos: [f64; 3],
    /// Neighbour ids in oriented cyclic order.
    pub nn_ids: Vec<u32>,
    /// Voronoi area of the node, if stored.
    pub area: Option<f64>,
    /// Volume of the cone from the origin to the node's area, if stored.
    pub volume: Option<f64>,
    /// Bending energy per unit bending rigidity, if stored.
    pub unit_bending_energy: Option<f64>,
    /// Curvature vector (the C++ flippy's sign: inward on a sphere), if stored.
    pub curvature_vec: Option<[f64; 3]>,
    /// Ids within the Verlet radius when the list was built (empty if not stored).
    pub verlet_list: Vec<u32>,
}

/// A whole egg: `nodes[i]` is the node with id `i`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Egg {
    /// The nodes, indexed by id.
    pub nodes: Vec<EggNode>,
}

impl Egg {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when there are no nodes (never the case for a parsed egg).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// All positions, in id order.
    pub fn positions(&self) -> Vec<[f64; 3]> {
        self.nodes.iter().map(|n| n.pos).collect()
    }

    /// The egg as compact JSON (see [`egg_to_json`]).
    pub fn to_json(&self) -> String {
        egg_to_json(&self.nodes)
    }
}

/// What kind of problem an [`EggError`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EggErrorKind {
    /// The file could not be read.
    Io,
    /// The text is not valid JSON.
    Syntax,
    /// The text ends in the middle of a value.
    Truncated,
    /// Valid JSON, but not keyed by node ids `0..N-1`.
    Layout,
    /// A node's field is missing, unknown, of the wrong type or not finite.
    Field,
    /// Neighbour or Verlet ids are inconsistent (out of range, repeated, asymmetric).
    Topology,
}

/// Why an egg could not be read, with as much location as is known.
#[derive(Debug, Clone, PartialEq)]
pub struct EggError {
    /// The category of problem.
    pub kind: EggErrorKind,
    /// The node the problem is in, if it is about one node.
    pub node: Option<usize>,
    /// The node field the problem is in, if it is about one field.
    pub field: Option<String>,
    /// 1-based line in the text, if known.
    pub line: Option<usize>,
    /// 1-based column (in characters) in the text, if known.
    pub column: Option<usize>,
    /// What is wrong, without the location prefix.
    pub message: String,
}

impl fmt::Display for EggError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut wrote = false;
        // Layout messages name their nodes themselves ("node 17 is missing").
        if let (Some(node), EggErrorKind::Field | EggErrorKind::Topology | EggErrorKind::Syntax) =
            (self.node, self.kind)
        {
            write!(f, "node {node}")?;
            wrote = true;
        }
        if let Some(field) = &self.field {
            write!(f, "{}field `{field}`", if wrote { ", " } else { "" })?;
            wrote = true;
        }
        if let (Some(line), Some(column)) = (self.line, self.column) {
            if wrote {
                write!(f, " (line {line}, column {column})")?;
            } else {
                write!(f, "line {line}, column {column}")?;
                wrote = true;
            }
        }
        if wrote {
            f.write_str(": ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for EggError {}

/// Parses an egg, checking ids, field types, finiteness and neighbour symmetry.
///
/// Required per node: `pos` and `nn_ids` (at least 2 distinct neighbours, none the
/// node itself, all in range, and `j` in `nn_ids` of `i` iff `i` in `nn_ids` of
/// `j`). Optional: the geometric fields and `verlet_list`. Unknown fields are
/// rejected so that a typo cannot silently drop data. The cyclic orientation of
/// `nn_ids` is not checked here; that is the mesh's `validate()`.
pub fn parse_egg(text: &str) -> Result<Egg, EggError> {
    let root = json::parse(text).map_err(|e| {
        // A syntax error inside a node (a `NaN` position, a stray comma)
        // names that node and field, found from the text before the error.
        let (node, field) = if e.truncated {
            (None, None)
        } else {
            enclosing_node_and_field(&text[..e.offset.min(text.len())])
        };
        EggError {
            kind: if e.truncated {
                EggErrorKind::Truncated
            } else {
                EggErrorKind::Syntax
            },
            node,
            field,
            line: Some(e.line),
            column: Some(e.column),
            message: if e.truncated {
                format!("truncated egg: {}", e.message)
            } else {
                format!("JSON syntax error: {}", e.message)
            },
        }
    })?;
    let cx = Cx { text };
    let members = match root.value {
        Value::Object(members) => members,
        other => {
            return Err(cx.layout(
                None,
                root.offset,
                format!(
                    "the top level must be a JSON object keyed by node id (\"0\", \"1\", ...), found {}",
                    other.describe()
                ),
            ))
        }
    };
    if members.is_empty() {
        return Err(cx.layout(None, root.offset, "the egg has no nodes".to_string()));
    }
    let n = members.len();
    let slots = cx.node_slots(&members)?;

    let mut nodes = Vec::with_capacity(n);
    let mut nn_offsets = Vec::with_capacity(n);
    for (id, &slot) in slots.iter().enumerate() {
        let (node, nn_offset) = cx.node(id, n, &members[slot].value)?;
        nodes.push(node);
        nn_offsets.push(nn_offset);
    }
    cx.check_neighbour_graph(&nodes, &nn_offsets)?;
    Ok(Egg { nodes })
}

/// Reads and parses an egg file; I/O errors name the path.
pub fn read_egg_file(path: &Path) -> Result<Egg, EggError> {
    let text = std::fs::read_to_string(path).map_err(|e| EggError {
        kind: EggErrorKind::Io,
        node: None,
        field: None,
        line: None,
        column: None,
        message: format!("cannot read egg {}: {e}", path.display()),
    })?;
    parse_egg(&text)
}

/// Writes nodes in the egg layout as compact JSON, like the C++ `json_dump`.
///
/// Keys come in the C++ order (node ids sorted as strings, fields alphabetically);
/// absent optional fields are left out; doubles use the shortest text that reads
/// back to the same bits. A non-finite value is written as `null`, as the C++
/// flippy does, and [`parse_egg`] will then refuse the file.
pub fn egg_to_json(nodes: &[EggNode]) -> String {
    serde_json::to_string(&EggOut(nodes)).expect("serializing an egg cannot fail")
}

/// Like [`egg_to_json`], indented for people reading or diffing the file.
pub fn egg_to_json_pretty(nodes: &[EggNode]) -> String {
    serde_json::to_string_pretty(&EggOut(nodes)).expect("serializing an egg cannot fail")
}

/// Writes nodes as a compact egg file atomically (see [`super::atomic::write_atomic`]).
pub fn write_egg_file(path: &Path, nodes: &[EggNode]) -> std::io::Result<()> {
    super::atomic::write_atomic(path, egg_to_json(nodes).as_bytes())
}

/// Serializes the top-level object with ids in the C++'s `std::map<std::string, _>`
/// order ("0", "1", "10", "100", ...), so our output diffs cleanly against theirs.
struct EggOut<'a>(&'a [EggNode]);

impl Serialize for EggOut<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut keys: Vec<(String, usize)> =
            (0..self.0.len()).map(|i| (i.to_string(), i)).collect();
        keys.sort_unstable();
        let mut map = serializer.serialize_map(Some(keys.len()))?;
        for (key, i) in &keys {
            let n = &self.0[*i];
            map.serialize_entry(
                key,
                &NodeOut {
                    area: n.area,
                    curvature_vec: n.curvature_vec,
                    nn_ids: &n.nn_ids,
                    pos: n.pos,
                    unit_bending_energy: n.unit_bending_energy,
                    verlet_list: &n.verlet_list,
                    volume: n.volume,
                },
            )?;
        }
        map.end()
    }
}

/// One node as written; fields in alphabetical order, as nlohmann::json emits them.
#[derive(Serialize)]
struct NodeOut<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    area: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    curvature_vec: Option<[f64; 3]>,
    nn_ids: &'a [u32],
    pos: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    unit_bending_energy: Option<f64>,
    verlet_list: &'a [u32],
    #[serde(skip_serializing_if = "Option::is_none")]
    volume: Option<f64>,
}

/// Parsing context: the text, for turning byte offsets into line and column.
struct Cx<'t> {
    text: &'t str,
}

impl Cx<'_> {
    fn error(
        &self,
        kind: EggErrorKind,
        node: Option<usize>,
        field: Option<&str>,
        offset: usize,
        message: String,
    ) -> EggError {
        let (line, column) = json::line_col(self.text, offset);
        EggError {
            kind,
            node,
            field: field.map(str::to_string),
            line: Some(line),
            column: Some(column),
            message,
        }
    }

    fn layout(&self, node: Option<usize>, offset: usize, message: String) -> EggError {
        self.error(EggErrorKind::Layout, node, None, offset, message)
    }

    fn line(&self, offset: usize) -> usize {
        json::line_col(self.text, offset).0
    }

    /// Maps each id `0..N-1` to the index of its member, checking keys are ids,
    /// unique, and cover the range exactly.
    fn node_slots(&self, members: &[Member<'_>]) -> Result<Vec<usize>, EggError> {
        let n = members.len();
        let mut slots: Vec<Option<usize>> = vec![None; n];
        let mut beyond: Option<(usize, usize)> = None;
        for (k, m) in members.iter().enumerate() {
            let Some(id) = parse_id_key(&m.key) else {
                return Err(self.layout(
                    None,
                    m.key_offset,
                    format!(
                        "key {:?} is not a node id: keys must be decimal integers \"0\" to \"N-1\" without sign, spaces or leading zeros",
                        m.key
                    ),
                ));
            };
            if id >= n {
                beyond = beyond.or(Some((id, m.key_offset)));
                continue;
            }
            if let Some(first) = slots[id] {
                return Err(self.layout(
                    Some(id),
                    m.key_offset,
                    format!(
                        "node {id} appears twice (lines {} and {})",
                        self.line(members[first].key_offset),
                        self.line(m.key_offset)
                    ),
                ));
            }
            slots[id] = Some(k);
        }
        if let Some(missing) = slots.iter().position(Option::is_none) {
            // With N unique in-range keys nothing is missing, so an id >= N exists;
            // point at it, since the missing node itself has no place in the text.
            let extra = beyond.map_or(String::new(), |(id, offset)| {
                let (line, column) = json::line_col(self.text, offset);
                format!(", but node {id} (line {line}, column {column}) is outside that range")
            });
            return Err(EggError {
                kind: EggErrorKind::Layout,
                node: Some(missing),
                field: None,
                line: None,
                column: None,
                message: format!("node {missing} is missing: ids must be 0..N-1 with N = {n} entries here{extra}"),
            });
        }
        Ok(slots.into_iter().flatten().collect())
    }

    /// Reads node `id`; returns it and the offset of its `nn_ids` (for later errors).
    fn node(&self, id: usize, n: usize, v: &Spanned<'_>) -> Result<(EggNode, usize), EggError> {
        let Value::Object(fields) = &v.value else {
            return Err(self.error(
                EggErrorKind::Field,
                Some(id),
                None,
                v.offset,
                format!(
                    "expected an object with fields {}, found {}",
                    FIELDS.join(", "),
                    v.value.describe()
                ),
            ));
        };
        let mut node = EggNode::default();
        let mut seen: [Option<usize>; FIELDS.len()] = [None; FIELDS.len()];
        for m in fields {
            let Some(f) = FIELDS.iter().position(|&name| name == m.key) else {
                let hint =
                    suggest(&m.key).map_or(String::new(), |s| format!("did you mean `{s}`? "));
                return Err(self.error(
                    EggErrorKind::Field,
                    Some(id),
                    Some(&m.key),
                    m.key_offset,
                    format!(
                        "unknown field; {hint}valid fields are {}",
                        FIELDS.join(", ")
                    ),
                ));
            };
            let name = FIELDS[f];
            if let Some(first) = seen[f] {
                return Err(self.error(
                    EggErrorKind::Field,
                    Some(id),
                    Some(name),
                    m.key_offset,
                    format!(
                        "field appears twice (lines {} and {})",
                        self.line(first),
                        self.line(m.key_offset)
                    ),
                ));
            }
            seen[f] = Some(m.key_offset);
            let val = &m.value;
            let fail = |b: Bad| self.error(b.kind, Some(id), Some(name), b.offset, b.message);
            match name {
                "pos" => node.pos = vec3(val).map_err(fail)?,
                "nn_ids" => node.nn_ids = id_list(val, id, n, "neighbour").map_err(fail)?,
                "area" => node.area = Some(number(val).map_err(fail)?),
                "volume" => node.volume = Some(number(val).map_err(fail)?),
                "unit_bending_energy" => {
                    node.unit_bending_energy = Some(number(val).map_err(fail)?)
                }
                "curvature_vec" => node.curvature_vec = Some(vec3(val).map_err(fail)?),
                "verlet_list" => {
                    node.verlet_list = id_list(val, id, n, "Verlet list entry").map_err(fail)?
                }
                _ => unreachable!("every name in FIELDS is handled"),
            }
        }
        for (f, name) in FIELDS.iter().enumerate().take(2) {
            if seen[f].is_none() {
                return Err(self.error(
                    EggErrorKind::Field,
                    Some(id),
                    Some(name),
                    v.offset,
                    "missing required field".to_string(),
                ));
            }
        }
        let nn_offset = fields
            .iter()
            .find(|m| m.key == "nn_ids")
            .map_or(v.offset, |m| m.value.offset);
        Ok((node, nn_offset))
    }

    /// Checks the whole-graph properties: enough neighbours, and symmetry.
    fn check_neighbour_graph(
        &self,
        nodes: &[EggNode],
        nn_offsets: &[usize],
    ) -> Result<(), EggError> {
        let topo = |i: usize, message: String| {
            self.error(
                EggErrorKind::Topology,
                Some(i),
                Some("nn_ids"),
                nn_offsets[i],
                message,
            )
        };
        for (i, node) in nodes.iter().enumerate() {
            // Two is the least: a corner of a framed planar patch has two.
            if node.nn_ids.len() < 2 {
                return Err(topo(
                    i,
                    format!(
                        "only {} neighbour{}: every node of a triangulated surface needs at least 2 (3 unless it is a patch corner)",
                        node.nn_ids.len(),
                        if node.nn_ids.len() == 1 { "" } else { "s" }
                    ),
                ));
            }
        }
        // Sorted copies make the symmetry test O(E log d) even for a huge hub.
        let sorted: Vec<Vec<u32>> = nodes
            .iter()
            .map(|node| {
                let mut s = node.nn_ids.clone();
                s.sort_unstable();
                s
            })
            .collect();
        for (i, node) in nodes.iter().enumerate() {
            if node.nn_ids.len() > flippy_core::mesh::MAX_VALENCE {
                return Err(topo(
                    i,
                    format!(
                        "{} neighbours; at most {} are supported",
                        node.nn_ids.len(),
                        flippy_core::mesh::MAX_VALENCE
                    ),
                ));
            }
        }
        for (i, node) in nodes.iter().enumerate() {
            for &j in &node.nn_ids {
                if sorted[j as usize].binary_search(&(i as u32)).is_err() {
                    let ring_j = &nodes[j as usize].nn_ids;
                    if ring_j.len() < 3 {
                        // The asymmetry is a symptom: node j lost neighbours.
                        return Err(topo(
                            j as usize,
                            format!(
                                "only {} neighbours ({}): a node needs at least 3 (2 only at a corner of a framed patch), and node {i} lists node {j} as a neighbour but node {j} does not list node {i}",
                                ring_j.len(),
                                ring_j.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
                            ),
                        ));
                    }
                    return Err(topo(
                        i,
                        format!("node {i} lists node {j} as a neighbour, but node {j} does not list node {i}"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The node id and field a position in an egg's text is inside, by the keys
/// of the enclosing top-level and node objects (strings and escapes skipped).
fn enclosing_node_and_field(before: &str) -> (Option<usize>, Option<String>) {
    // Per open container: whether it is an object, and its latest key.
    let mut stack: Vec<(bool, Option<String>)> = Vec::new();
    let mut last_string: Option<String> = None;
    let mut chars = before.chars();
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                let mut s = String::new();
                while let Some(d) = chars.next() {
                    match d {
                        '\\' => {
                            chars.next();
                        }
                        '"' => break,
                        _ => s.push(d),
                    }
                }
                last_string = Some(s);
            }
            ':' => {
                if let Some((true, key)) = stack.last_mut() {
                    *key = last_string.take();
                }
            }
            '{' => stack.push((true, None)),
            '[' => stack.push((false, None)),
            '}' | ']' => {
                stack.pop();
            }
            _ => {}
        }
    }
    let key = |level: usize| {
        stack
            .get(level)
            .and_then(|(obj, k)| obj.then(|| k.clone()).flatten())
    };
    // Only inside a field's value: elsewhere (between nodes or keys) the
    // line and column say enough.
    match (key(0).and_then(|k| parse_id_key(&k)), key(1)) {
        (Some(node), Some(field)) => (Some(node), Some(field)),
        _ => (None, None),
    }
}

/// Parses a top-level key as a node id: canonical decimal only, so "01" and "1"
/// cannot both name node 1.
fn parse_id_key(key: &str) -> Option<usize> {
    let canonical = !key.is_empty()
        && key.bytes().all(|b| b.is_ascii_digit())
        && (key == "0" || !key.starts_with('0'));
    if canonical {
        // Too many digits for usize is still an id, just one far out of range.
        Some(key.parse().unwrap_or(usize::MAX))
    } else {
        None
    }
}

/// A problem inside one field, before the node and field names are attached.
struct Bad {
    kind: EggErrorKind,
    offset: usize,
    message: String,
}

fn bad(offset: usize, message: String) -> Bad {
    Bad {
        kind: EggErrorKind::Field,
        offset,
        message,
    }
}

fn bad_id(offset: usize, message: String) -> Bad {
    Bad {
        kind: EggErrorKind::Topology,
        offset,
        message,
    }
}

fn number(v: &Spanned<'_>) -> Result<f64, Bad> {
    let message = match &v.value {
        Value::Number(raw) => {
            // std's parser is correctly rounded, so shortest-form output reads back exactly.
            return match raw.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(bad(v.offset, format!("{raw} is outside the range of a finite double"))),
            };
        }
        Value::Null => {
            "expected a number, found null (the C++ flippy writes NaN and infinities as null; non-finite values are not allowed)".to_string()
        }
        Value::String(s) if s.trim().parse::<f64>().is_ok() => format!(
            "expected a number, found {} (numbers must not be quoted, and non-finite values are not allowed)",
            v.value.describe()
        ),
        other => format!("expected a number, found {}", other.describe()),
    };
    Err(bad(v.offset, message))
}

fn vec3(v: &Spanned<'_>) -> Result<[f64; 3], Bad> {
    match &v.value {
        Value::Array(items) if items.len() == 3 => {
            let mut out = [0.0; 3];
            for (k, item) in items.iter().enumerate() {
                out[k] = number(item)
                    .map_err(|b| bad(b.offset, format!("element {k}: {}", b.message)))?;
            }
            Ok(out)
        }
        other => Err(bad(
            v.offset,
            format!("expected an array of 3 numbers, found {}", other.describe()),
        )),
    }
}

/// Reads a list of node ids belonging to node `me`, checking each is an integer in
/// `0..n`, not `me`, and not repeated. `what` names an entry in messages.
fn id_list(v: &Spanned<'_>, me: usize, n: usize, what: &str) -> Result<Vec<u32>, Bad> {
    let Value::Array(items) = &v.value else {
        return Err(bad(
            v.offset,
            format!(
                "expected an array of node ids, found {}",
                v.value.describe()
            ),
        ));
    };
    let mut ids = Vec::with_capacity(items.len());
    for (k, item) in items.iter().enumerate() {
        let id = match &item.value {
            Value::Number(raw) if raw.bytes().all(|b| b.is_ascii_digit()) => {
                match raw.parse::<u32>() {
                    Ok(id) => id,
                    Err(_) => {
                        return Err(bad_id(
                            item.offset,
                            format!("element {k}: {what} {raw} is out of range: {}", id_range(n)),
                        ))
                    }
                }
            }
            Value::Number(raw) if raw.starts_with('-') => {
                return Err(bad(
                    item.offset,
                    format!("element {k}: node ids are non-negative integers, found {raw}"),
                ))
            }
            other => {
                return Err(bad(
                    item.offset,
                    format!(
                        "element {k}: expected an integer node id, found {}",
                        other.describe()
                    ),
                ))
            }
        };
        if id as usize >= n {
            return Err(bad_id(
                item.offset,
                format!("element {k}: {what} {id} is out of range: {}", id_range(n)),
            ));
        }
        if id as usize == me {
            return Err(bad_id(
                item.offset,
                format!("element {k}: node {me} lists itself as a {what}"),
            ));
        }
        ids.push(id);
    }
    let mut sorted: Vec<(u32, usize)> = ids.iter().copied().zip(0..).collect();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0].0 == w[1].0) {
        let (id, k) = w[1];
        return Err(bad_id(
            items[k].offset,
            format!(
                "element {k}: {what} {id} is listed twice (also element {})",
                w[0].1
            ),
        ));
    }
    Ok(ids)
}

/// "the egg has 4 nodes (ids 0..3)", for out-of-range messages.
fn id_range(n: usize) -> String {
    match n {
        1 => "the egg has 1 node (id 0)".to_string(),
        _ => format!("the egg has {n} nodes (ids 0..{})", n - 1),
    }
}

/// The valid field name closest to a misspelt one, if it is plausibly a typo.
fn suggest(key: &str) -> Option<&'static str> {
    let key = key.to_ascii_lowercase();
    FIELDS
        .iter()
        .map(|&f| (edit_distance(&key, f), f))
        .filter(|&(d, f)| d <= 2.max(f.len() / 4))
        .min()
        .map(|(_, f)| f)
}

/// Levenshtein distance over bytes (field names are ASCII).
fn edit_distance(a: &str, b: &str) -> usize {
    let b = b.as_bytes();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.bytes().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    // The C++ eggs are the workspace's fixtures (shared with tests/library/cpp_eggs.rs).
    const N3: &str = "tests/fixtures/cpp/n3_squashed_sphere.json";
    const N7: &str = "tests/fixtures/cpp/n7_biconcave_2000_sweeps.json";

    /// A fixture, by its path from the workspace root (two levels above this crate).
    fn read(path: &str) -> String {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .ancestors()
            .nth(2)
            .unwrap();
        std::fs::read_to_string(root.join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    /// A closed tetrahedron with only the required fields, one node per line.
    const TETRA: &str = r#"{
"0": {"pos": [0, 0, 1], "nn_ids": [1, 2, 3]},
"1": {"pos": [1, 0, 0], "nn_ids": [0, 3, 2]},
"2": {"pos": [0, 1, 0], "nn_ids": [0, 1, 3]},
"3": {"pos": [0, 0, 0], "nn_ids": [0, 2, 1]}
}"#;

    /// A deterministic LCG step (no rand dependency needed for fuzzing).
    fn lcg(s: &mut u64) -> u64 {
        *s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        *s
    }

    /// TETRA plus a node 4 that claims neighbours 0, 1, 2 none of which list it.
    const ASYMMETRIC: &str = r#"{"0": {"pos": [0,0,1], "nn_ids": [1,2,3]},
"1": {"pos": [1,0,0], "nn_ids": [0,3,2]},
"2": {"pos": [0,1,0], "nn_ids": [0,1,3]},
"3": {"pos": [0,0,0], "nn_ids": [0,2,1]},
"4": {"pos": [9,9,9], "nn_ids": [0,1,2]}}"#;

    fn rel_close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs()
    }

    #[test]
    fn reads_cpp_reference_eggs() {
        // (file, nodes, Σ area, Σ volume, Σ unit_bending_energy) from the README.
        for (path, n, area, volume, energy) in [
            (N3, 162, 563.4915402, 1233.391555, 25.32518431),
            (N7, 642, 2630.846124, 7622.628397, 222.5037417),
        ] {
            let egg = parse_egg(&read(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
            assert_eq!(egg.len(), n);
            let sum = |f: fn(&EggNode) -> Option<f64>| {
                egg.nodes.iter().map(|x| f(x).unwrap()).sum::<f64>()
            };
            assert!(rel_close(sum(|x| x.area), area, 1e-6), "{path} area");
            assert!(rel_close(sum(|x| x.volume), volume, 1e-6), "{path} volume");
            assert!(
                rel_close(sum(|x| x.unit_bending_energy), energy, 1e-6),
                "{path} energy"
            );
            assert!(egg
                .nodes
                .iter()
                .all(|x| x.curvature_vec.is_some() && !x.verlet_list.is_empty()));
        }
    }

    /// The text with every number outside strings replaced by `#`.
    fn skeleton(text: &str) -> String {
        let mut out = String::new();
        let mut in_string = false;
        let mut chars = text.chars().peekable();
        while let Some(c) = chars.next() {
            if in_string {
                in_string = c != '"';
                out.push(c);
            } else if c == '-' || c.is_ascii_digit() {
                while chars
                    .peek()
                    .is_some_and(|d| d.is_ascii_digit() || "+-.eE".contains(*d))
                {
                    chars.next();
                }
                out.push('#');
            } else {
                in_string = c == '"';
                out.push(c);
            }
        }
        out
    }

    #[test]
    fn writes_the_cpp_layout_back() {
        // Same keys in the same order and the same structure; only the spelling of
        // some doubles differs, because nlohmann's Grisu2 is not always shortest
        // (0.21387983770356991 vs our 0.2138798377035699, the same double).
        for path in [N3, N7] {
            let text = read(path);
            let ours = parse_egg(&text).unwrap().to_json();
            assert!(
                skeleton(&ours) == skeleton(text.trim_end()),
                "{path}: layout differs"
            );
        }
    }

    #[test]
    fn round_trip_is_exact() {
        for path in [N3, N7] {
            let egg = parse_egg(&read(path)).unwrap();
            assert_eq!(parse_egg(&egg_to_json(&egg.nodes)).unwrap(), egg);
            assert_eq!(parse_egg(&egg_to_json_pretty(&egg.nodes)).unwrap(), egg);
        }
    }

    #[test]
    fn round_trip_keeps_every_bit_of_awkward_doubles() {
        // About one double in twelve comes back one ulp off through serde_json's
        // default parser; ours must be exact, including subnormals and extremes.
        let mut egg = parse_egg(TETRA).unwrap();
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        let finite = |s: &mut u64| loop {
            let v = f64::from_bits(lcg(s));
            if v.is_finite() {
                break v;
            }
        };
        let specials = [
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            -0.0,
            0.1,
            1e300,
            2.0f64.powi(60),
        ];
        for round in 0..500 {
            for (k, node) in egg.nodes.iter_mut().enumerate() {
                let uniform = (lcg(&mut s) >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0;
                node.pos = [finite(&mut s), finite(&mut s), uniform];
                node.area = Some(specials[(round + k) % specials.len()]);
                node.curvature_vec = Some([finite(&mut s), finite(&mut s), finite(&mut s)]);
            }
            let back = parse_egg(&egg.to_json()).unwrap();
            for (a, b) in egg.nodes.iter().zip(&back.nodes) {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a.pos), bits(&b.pos));
                assert_eq!(
                    bits(&a.curvature_vec.unwrap()),
                    bits(&b.curvature_vec.unwrap())
                );
                assert_eq!(a.area.unwrap().to_bits(), b.area.unwrap().to_bits());
            }
        }
    }

    #[test]
    fn minimal_hand_written_egg() {
        let egg = parse_egg(TETRA).unwrap();
        assert_eq!(egg.len(), 4);
        assert_eq!(egg.nodes[1].pos, [1.0, 0.0, 0.0]);
        assert_eq!(egg.nodes[1].nn_ids, vec![0, 3, 2]);
        assert_eq!(egg.nodes[1].area, None);
        assert!(egg.nodes[1].verlet_list.is_empty());
        let json = egg.to_json();
        assert!(
            !json.contains("area") && json.contains("\"verlet_list\":[]"),
            "{json}"
        );
        assert_eq!(parse_egg(&json).unwrap(), egg);
    }

    #[test]
    fn non_finite_values_are_written_as_null_and_refused() {
        let mut egg = parse_egg(TETRA).unwrap();
        egg.nodes[2].area = Some(f64::NAN);
        let json = egg.to_json();
        assert!(json.contains("\"area\":null"), "{json}");
        let e = parse_egg(&json).unwrap_err();
        assert_eq!((e.node, e.field.as_deref()), (Some(2), Some("area")));
    }

    #[test]
    fn huge_key_is_out_of_range_not_malformed() {
        let text = tetra_with("\"3\":", "\"99999999999999999999999\":");
        let e = parse_egg(&text).unwrap_err();
        assert!(e.message.starts_with("node 3 is missing"), "{e}");
    }

    #[test]
    fn nodes_may_come_in_any_order() {
        let lines: Vec<&str> = TETRA.lines().collect();
        let body: Vec<String> = lines[1..5]
            .iter()
            .rev()
            .map(|l| l.trim_end_matches(',').to_string())
            .collect();
        let reversed = format!("{{{}}}", body.join(",\n"));
        assert_eq!(parse_egg(&reversed).unwrap(), parse_egg(TETRA).unwrap());
    }

    #[test]
    fn file_helpers() {
        let dir = std::env::temp_dir().join(format!("flippy_egg_{}", std::process::id()));
        let path = dir.join("t.json");
        let egg = parse_egg(TETRA).unwrap();
        write_egg_file(&path, &egg.nodes).unwrap();
        assert_eq!(read_egg_file(&path).unwrap(), egg);
        std::fs::remove_dir_all(&dir).unwrap();
        let e = read_egg_file(&path).unwrap_err();
        assert_eq!(e.kind, EggErrorKind::Io);
        assert!(e.to_string().contains("t.json"), "{e}");
    }

    /// Replaces the first occurrence of `from` in TETRA.
    fn tetra_with(from: &str, to: &str) -> String {
        assert!(TETRA.contains(from), "{from}");
        TETRA.replacen(from, to, 1)
    }

    #[test]
    fn corrupt_inputs_are_named_precisely() {
        use EggErrorKind::*;
        let n3 = read(N3);
        // (input, kind, node, field, line, message fragment)
        type Case<'a> = (
            String,
            EggErrorKind,
            Option<usize>,
            Option<&'a str>,
            Option<usize>,
            &'a str,
        );
        let cases: Vec<Case> = vec![
            (n3[..n3.len() / 2].to_string(), Truncated, None, None, Some(1), "truncated"),
            (TETRA[..TETRA.len() - 3].to_string(), Truncated, None, None, Some(5), "truncated"),
            (tetra_with("[1, 2, 3]},", "[1, 2, 3]}"), Syntax, None, None, Some(3), "expected `,` or `}` after an object member, found `\"`"),
            (tetra_with("\"pos\": [0, 0, 1]", "\"pos\" [0, 0, 1]"), Syntax, None, None, Some(2), "expected `:` after a key"),
            ("[1, 2]".to_string(), Layout, None, None, Some(1), "top level must be a JSON object"),
            ("{}".to_string(), Layout, None, None, Some(1), "no nodes"),
            (tetra_with("\"1\":", "\"one\":"), Layout, None, None, Some(3), "key \"one\" is not a node id"),
            (tetra_with("\"1\":", "\"01\":"), Layout, None, None, Some(3), "leading zeros"),
            (tetra_with("\"2\":", "\"1\":"), Layout, Some(1), None, Some(4), "node 1 appears twice (lines 3 and 4)"),
            (tetra_with("\"3\":", "\"7\":"), Layout, Some(3), None, None, "node 3 is missing: ids must be 0..N-1 with N = 4 entries here, but node 7 (line 5, column 1) is outside that range"),
            (tetra_with("\"pos\": [1, 0, 0]", "\"pos\": \"1 0 0\""), Field, Some(1), Some("pos"), Some(3), "expected an array of 3 numbers, found the string \"1 0 0\""),
            (tetra_with("\"pos\": [1, 0, 0]", "\"pos\": [1, 0]"), Field, Some(1), Some("pos"), Some(3), "expected an array of 3 numbers, found an array of 2 elements"),
            (tetra_with("\"pos\": [1, 0, 0]", "\"pos\": [1, \"NaN\", 0]"), Field, Some(1), Some("pos"), Some(3), "element 1: expected a number, found the string \"NaN\" (numbers must not be quoted"),
            (tetra_with("\"pos\": [1, 0, 0]", "\"pos\": [1, null, 0]"), Field, Some(1), Some("pos"), Some(3), "writes NaN and infinities as null"),
            (tetra_with("\"pos\": [1, 0, 0]", "\"pos\": [1, NaN, 0]"), Syntax, Some(1), Some("pos"), Some(3), "JSON has no NaN"),
            (tetra_with("\"pos\": [1, 0, 0]", "\"pos\": [1, 1e999, 0]"), Field, Some(1), Some("pos"), Some(3), "1e999 is outside the range of a finite double"),
            (tetra_with("\"pos\": [1, 0, 0]", "\"pos\": [1, true, 0]"), Field, Some(1), Some("pos"), Some(3), "element 1: expected a number, found the boolean true"),
            (tetra_with("\"pos\": [1, 0, 0], ", ""), Field, Some(1), Some("pos"), Some(3), "missing required field"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"area\": 1"), Field, Some(1), Some("nn_ids"), Some(3), "missing required field"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 2], \"poss\": [0, 0, 0]"), Field, Some(1), Some("poss"), Some(3), "unknown field; did you mean `pos`? valid fields are pos, nn_ids, area"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 2], \"colour\": 1"), Field, Some(1), Some("colour"), Some(3), "unknown field; valid fields are"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 2], \"pos\": [0, 0, 0]"), Field, Some(1), Some("pos"), Some(3), "field appears twice"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 9, 2]"), Topology, Some(1), Some("nn_ids"), Some(3), "neighbour 9 is out of range: the egg has 4 nodes (ids 0..3)"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 4294967296, 2]"), Topology, Some(1), Some("nn_ids"), Some(3), "out of range"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 1, 2]"), Topology, Some(1), Some("nn_ids"), Some(3), "node 1 lists itself as a neighbour"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 0]"), Topology, Some(1), Some("nn_ids"), Some(3), "element 2: neighbour 0 is listed twice (also element 0)"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, -3, 2]"), Field, Some(1), Some("nn_ids"), Some(3), "non-negative"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3.0, 2]"), Field, Some(1), Some("nn_ids"), Some(3), "expected an integer node id, found the number 3.0"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": \"0 3 2\""), Field, Some(1), Some("nn_ids"), Some(3), "expected an array of node ids"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0]"), Topology, Some(1), Some("nn_ids"), Some(3), "only 1 neighbour"),
            (tetra_with("\"nn_ids\": [1, 2, 3]", "\"nn_ids\": [1]"), Topology, Some(0), Some("nn_ids"), Some(2), "only 1 neighbour"),
            (ASYMMETRIC.to_string(), Topology, Some(4), Some("nn_ids"), Some(5), "node 4 lists node 0 as a neighbour, but node 0 does not list node 4"),
            (tetra_with("{\"pos\": [0, 1, 0], \"nn_ids\": [0, 1, 3]}", "[0, 1, 0]"), Field, Some(2), None, Some(4), "expected an object with fields pos, nn_ids, area, volume, unit_bending_energy, curvature_vec, verlet_list, found an array of 3 elements"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 2], \"area\": \"big\""), Field, Some(1), Some("area"), Some(3), "expected a number, found the string \"big\""),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 2], \"curvature_vec\": [1, 2, 3, 4]"), Field, Some(1), Some("curvature_vec"), Some(3), "expected an array of 3 numbers, found an array of 4 elements"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 2], \"verlet_list\": [0, 5]"), Topology, Some(1), Some("verlet_list"), Some(3), "Verlet list entry 5 is out of range"),
            (tetra_with("\"nn_ids\": [0, 3, 2]", "\"nn_ids\": [0, 3, 2], \"verlet_list\": [1]"), Topology, Some(1), Some("verlet_list"), Some(3), "lists itself as a Verlet list entry"),
            ("{\"0\": 1} x".to_string(), Syntax, None, None, Some(1), "after the top-level value"),
        ];
        assert!(cases.len() >= 12);
        for (input, kind, node, field, line, fragment) in &cases {
            let e = match parse_egg(input) {
                Ok(_) => panic!("accepted corrupt input for {fragment:?}"),
                Err(e) => e,
            };
            let shown = e.to_string();
            assert!(shown.contains(fragment), "want {fragment:?}, got {shown:?}");
            assert_eq!(e.kind, *kind, "{shown}");
            if node.is_some() {
                assert_eq!(e.node, *node, "{shown}");
            }
            assert_eq!(e.field.as_deref(), *field, "{shown}");
            if line.is_some() {
                assert_eq!(e.line, *line, "{shown}");
            }
        }
    }

    #[test]
    fn display_formats_location() {
        let e = parse_egg(&tetra_with("[1, 0, 0]", "[1, 0]")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "node 1, field `pos` (line 3, column 14): expected an array of 3 numbers, found an array of 2 elements"
        );
        let e = parse_egg("{\"0\": [}").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("line 1, column 8: JSON syntax error"),
            "{e}"
        );
    }

    #[test]
    fn truncation_and_bit_flips_never_panic() {
        let text = read(N3);
        let bytes = text.as_bytes();
        // Every offset in the first and last few hundred bytes, then a stride through the rest.
        let offsets = (0..400)
            .chain((400..bytes.len()).step_by(97))
            .chain(bytes.len() - 400..bytes.len());
        for cut in offsets {
            let prefix = String::from_utf8_lossy(&bytes[..cut]);
            assert!(parse_egg(&prefix).is_err(), "truncation at {cut} accepted");
        }
        let mut s: u64 = 12345;
        let mut next = || (lcg(&mut s) >> 33) as usize;
        let mut rejected = 0;
        for _ in 0..3000 {
            let mut corrupt = bytes.to_vec();
            for _ in 0..1 + next() % 4 {
                let i = next() % corrupt.len();
                corrupt[i] = match next() % 3 {
                    0 => corrupt[i] ^ (1 << (next() % 8)),
                    1 => b"{}[],:\"0123456789-.eE nul"[next() % 25],
                    _ => (next() % 256) as u8,
                };
            }
            let text = String::from_utf8_lossy(&corrupt);
            if parse_egg(&text).is_err() {
                rejected += 1;
            }
        }
        // Most flips break something; digits changed inside a double legitimately parse.
        assert!(rejected > 1000, "{rejected}");
    }
}
