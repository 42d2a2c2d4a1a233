//! Fuzzing of everything that parses a user's file, in the ordinary test
//! suite (proptest, stable toolchain): arbitrary bytes, truncations and
//! single-byte mutations (flip, replace, delete, insert) of valid egg, PLY,
//! OBJ and checkpoint files, through the script functions a user calls
//! (`load_egg`, `load_ply`, `load_obj`, `resume` then a sweep), and arbitrary
//! text through the parsers below them (egg, PLY, OBJ, the JSON reader).
//! Every case must end in `Ok` or an error message, never a panic.
//!
//! Work per case is bounded by the input's size (arbitrary inputs are at most
//! 4 KiB; mutated files are a 42-node mesh's, 3–15 KiB), not by a clock; each
//! target prints its case count and its slowest case, for docs/testing.md.

use crate::common;

use flippy::energy::Energy;
use flippy::geometry::Membrane;
use flippy::io::checkpoint::membrane_to_egg;
use flippy::io::egg::{egg_to_json, parse_egg};
use flippy::io::{json, obj, ply};
use flippy::mc::McParams;
use flippy::mesh::{icosphere, icosphere_radius_for_bond};
use flippy::script::{RunOptions, ScriptHost};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use std::time::{Duration, Instant};

/// Largest arbitrary input.
const MAX_BYTES: usize = 4096;

fn membrane() -> Membrane {
    Membrane::new(icosphere(1, icosphere_radius_for_bond(1, 1.1)).unwrap())
}

fn valid_egg() -> Vec<u8> {
    egg_to_json(&membrane_to_egg(&membrane())).into_bytes()
}

fn plain_mesh() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let m = membrane();
    let pos = m
        .mesh()
        .positions()
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect();
    (pos, m.mesh().triangles())
}

fn valid_ply() -> Vec<u8> {
    let (p, t) = plain_mesh();
    ply::ply_string(&p, &t).unwrap().into_bytes()
}

fn valid_obj() -> Vec<u8> {
    let (p, t) = plain_mesh();
    obj::obj_string(&p, &t).unwrap().into_bytes()
}

/// The checkpoint of 4 sweeps of [`RESUME`]'s scene.
fn valid_checkpoint() -> Vec<u8> {
    let mut m = membrane();
    let energy = Energy {
        kappa: Some(1.0),
        ..Energy::default()
    };
    let params = McParams {
        l_min: 1.0,
        l_max: 1.6,
        step: 1.0 / 8.0,
        seed: 3,
        ..McParams::default()
    };
    serde_json::to_vec(&common::checkpoint_after(&mut m, &energy, params, 4)).unwrap()
}

/// One change to a valid file.
#[derive(Debug, Clone)]
enum Mutation {
    Truncate(Index),
    FlipBit(Index, u8),
    Replace(Index, u8),
    Delete(Index),
    Insert(Index, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    // Replacement bytes favour JSON / PLY / OBJ syntax, where a change
    // reaches deeper than a random byte does.
    let byte = prop_oneof![
        any::<u8>(),
        prop::sample::select(b"{}[],:\"0123456789-+.eE \nnulltrue/fv#".to_vec()),
    ];
    prop_oneof![
        any::<Index>().prop_map(Mutation::Truncate),
        (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::FlipBit(i, b)),
        (any::<Index>(), byte.clone()).prop_map(|(i, b)| Mutation::Replace(i, b)),
        any::<Index>().prop_map(Mutation::Delete),
        (any::<Index>(), byte).prop_map(|(i, b)| Mutation::Insert(i, b)),
    ]
}

fn apply(valid: &[u8], m: &Mutation) -> Vec<u8> {
    let mut v = valid.to_vec();
    match *m {
        Mutation::Truncate(i) => v.truncate(i.index(valid.len())),
        Mutation::FlipBit(i, b) => v[i.index(valid.len())] ^= 1 << b,
        Mutation::Replace(i, b) => v[i.index(valid.len())] = b,
        Mutation::Delete(i) => {
            v.remove(i.index(valid.len()));
        }
        Mutation::Insert(i, b) => v.insert(i.index(valid.len() + 1), b),
    }
    v
}

/// What a target's run gave: cases, how many were refused, the slowest.
struct Figures {
    cases: u32,
    refused: u32,
    slowest: Duration,
}

/// Run `cases` cases of `input` through `target` (which returns whether the
/// input was refused) from a fixed seed; a panic fails the test with the
/// shrunk input. Prints the figures.
fn fuzz<S: Strategy>(
    name: &str,
    cases: u32,
    input: S,
    target: impl FnMut(S::Value) -> bool,
) -> Figures
where
    S::Value: std::fmt::Debug,
{
    let mut runner = TestRunner::new(Config {
        cases,
        rng_seed: RngSeed::Fixed(0xf022_5eed),
        failure_persistence: None,
        ..Config::default()
    });
    let target = std::cell::RefCell::new(target);
    let f = std::cell::RefCell::new(Figures {
        cases: 0,
        refused: 0,
        slowest: Duration::ZERO,
    });
    let r = runner.run(&input, |v| {
        let t = Instant::now();
        let refused = (target.borrow_mut())(v);
        let mut f = f.borrow_mut();
        f.slowest = f.slowest.max(t.elapsed());
        f.cases += 1;
        f.refused += refused as u32;
        Ok(())
    });
    if let Err(e) = r {
        panic!("{name}: {e}");
    }
    let f = f.into_inner();
    println!(
        "fuzz {name}: {} cases, {} refused, 0 panics, slowest {:.1} ms",
        f.cases,
        f.refused,
        f.slowest.as_secs_f64() * 1e3
    );
    f
}

fn arbitrary_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(any::<u8>(), 0..MAX_BYTES)
}

/// What the readers promise about a mesh they return (the mesh builder
/// indexes positions by these): every corner names a vertex that exists,
/// and every coordinate is finite. Returns whether the input was refused.
fn kept_promise(r: Result<flippy::io::TriMesh, flippy::io::FormatError>) -> bool {
    match r {
        Ok((pos, tris)) => {
            let n = pos.len();
            assert!(
                tris.iter().flatten().all(|&i| (i as usize) < n),
                "a triangle names a vertex beyond the {n} read"
            );
            assert!(
                pos.iter().flatten().all(|x| x.is_finite()),
                "a coordinate is not finite"
            );
            false
        }
        Err(_) => true,
    }
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A script host whose scripts read `dir/in.*` and write under `dir/out`.
struct Host {
    host: ScriptHost,
    dir: common::Scratch,
}

impl Host {
    fn new(name: &str) -> Host {
        let dir = common::scratch_dir("fuzz", name);
        let host = ScriptHost::new(RunOptions {
            out_dir: dir.join("out"),
            quiet: true,
            ..RunOptions::default()
        });
        Host { host, dir }
    }

    /// Write `bytes` to `dir/file` and run `script` (with `{file}` replaced
    /// by that path); whether it failed (with a message).
    fn refuses(&self, file: &str, bytes: &[u8], script: &str) -> bool {
        let path = self.dir.join(file);
        std::fs::write(&path, bytes).unwrap();
        let src = script.replace("{file}", path.to_str().unwrap());
        let r = self
            .host
            .run_source("fuzz.rhai", &src, &mut rhai::Scope::new());
        match r {
            Ok(()) => false,
            Err(e) => {
                assert!(!e.trim().is_empty(), "an empty error message");
                true
            }
        }
    }
}

/// The resume a user does: the scene, then the checkpoint, then a sweep.
const RESUME: &str = "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
    let mc = resume(m, helfrich(#{ kappa: 1.0 }), \"{file}\");\nmc.sweep();\n";

fn load_and_use(f: &str) -> String {
    format!("let m = {f}(\"{{file}}\");\nlet a = m.area;\nm.validate();\n")
}

#[test]
fn egg_files_never_panic() {
    let h = Host::new("egg");
    let valid = valid_egg();
    let script = load_and_use("load_egg");
    assert!(
        !h.refuses("in.json", &valid, &script),
        "the valid egg loads"
    );
    let a = fuzz("load_egg, arbitrary bytes", 256, arbitrary_bytes(), |b| {
        h.refuses("in.json", &b, &script)
    });
    let m = fuzz("load_egg, mutations", 1024, mutation(), |m| {
        h.refuses("in.json", &apply(&valid, &m), &script)
    });
    assert_eq!(a.refused, a.cases, "no arbitrary bytes make an egg");
    // Most mutations break it; a changed digit may still be a valid egg.
    assert!(m.refused > m.cases / 2, "{} of {}", m.refused, m.cases);
    fuzz("parse_egg, arbitrary text", 2048, arbitrary_bytes(), |b| {
        parse_egg(&text(&b)).is_err()
    });
}

#[test]
fn ply_and_obj_files_never_panic() {
    let h = Host::new("ply-obj");
    type Parser = fn(&str) -> Result<flippy::io::TriMesh, flippy::io::FormatError>;
    let readers: [(&str, &str, Vec<u8>, Parser); 2] = [
        ("load_ply", "in.ply", valid_ply(), ply::parse_ply),
        ("load_obj", "in.obj", valid_obj(), obj::parse_obj),
    ];
    for (f, file, valid, parse) in readers {
        let script = load_and_use(f);
        assert!(!h.refuses(file, &valid, &script), "the valid {file} loads");
        fuzz(
            &format!("{f}, arbitrary bytes"),
            256,
            arbitrary_bytes(),
            |b| h.refuses(file, &b, &script),
        );
        let m = fuzz(&format!("{f}, mutations"), 1024, mutation(), |m| {
            let bytes = apply(&valid, &m);
            kept_promise(parse(&text(&bytes)));
            h.refuses(file, &bytes, &script)
        });
        assert!(m.refused > 0, "{f}: no mutation refused");
    }
    // A PLY header in front, so arbitrary bytes reach the body parser.
    let header = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
                  property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n";
    fuzz("parse_ply, arbitrary text", 2048, arbitrary_bytes(), |b| {
        kept_promise(ply::parse_ply(&text(&b)))
    });
    fuzz(
        "parse_ply, header + arbitrary body",
        2048,
        arbitrary_bytes(),
        |b| kept_promise(ply::parse_ply(&format!("{header}{}", text(&b)))),
    );
    fuzz("parse_obj, arbitrary text", 2048, arbitrary_bytes(), |b| {
        kept_promise(obj::parse_obj(&text(&b)))
    });
}

#[test]
fn checkpoints_never_panic() {
    let h = Host::new("checkpoint");
    let valid = valid_checkpoint();
    assert!(
        !h.refuses("ck.json", &valid, RESUME),
        "the valid checkpoint resumes"
    );
    let a = fuzz("resume, arbitrary bytes", 256, arbitrary_bytes(), |b| {
        h.refuses("ck.json", &b, RESUME)
    });
    assert_eq!(a.refused, a.cases);
    let m = fuzz("resume, mutations", 1024, mutation(), |m| {
        h.refuses("ck.json", &apply(&valid, &m), RESUME)
    });
    assert!(m.refused > m.cases / 2, "{} of {}", m.refused, m.cases);
}

/// JSON-like text from its own tokens (deep nesting, long numbers, escapes),
/// which random bytes rarely form.
fn json_like() -> impl Strategy<Value = String> {
    let token = prop::sample::select(vec![
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        "\"a\"",
        "\"\\u00e9\"",
        "\"\\ud800\"",
        "\"\\",
        "1",
        "-0",
        "1e999",
        "-1.5e-7",
        "12345678901234567890123",
        "true",
        "null",
        "nul",
        " ",
        "\n",
    ]);
    prop::collection::vec(token, 0..512).prop_map(|v| v.concat())
}

#[test]
fn the_json_reader_never_panics() {
    fuzz(
        "json::parse, arbitrary text",
        2048,
        arbitrary_bytes(),
        |b| json::parse(&text(&b)).is_err(),
    );
    fuzz("json::parse, JSON tokens", 2048, json_like(), |s| {
        json::parse(&s).is_err()
    });
    // Nesting far past the limit is refused without recursion to that depth.
    let deep = "[".repeat(200_000);
    assert!(json::parse(&deep).is_err());
}
