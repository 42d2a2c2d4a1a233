//! The API reference (`flippy api`, REPL `:help`) lists every function and
//! property the script engine registers.

use flippy::script::{api_docs, RunOptions, ScriptHost};

#[test]
fn every_registered_function_is_documented() {
    let host = ScriptHost::new(RunOptions::default());
    let documented = api_docs::names();
    let mut missing = Vec::new();
    let sigs = host.engine.gen_fn_signatures(false);
    assert!(
        sigs.iter().any(|s| s.starts_with("metropolis(")),
        "signatures are listed: {sigs:?}"
    );
    for sig in sigs {
        // Signatures look like `name(a: T, ...) -> R`; properties are `get$name` / `set$name`.
        let name = sig.split('(').next().unwrap_or("").trim();
        let name = name.trim_start_matches("get$").trim_start_matches("set$");
        if ["to_string", "to_debug"].contains(&name) || name.is_empty() {
            continue;
        }
        if !documented.contains(&name) && !missing.contains(&name.to_string()) {
            missing.push(name.to_string());
        }
    }
    assert!(
        missing.is_empty(),
        "registered but not in api_docs::API: {missing:?}"
    );
}

/// docs/api.md is the reference `flippy api` prints, kept current: regenerate
/// it with `cargo run --release -- api > docs/api.md`.
#[test]
fn docs_api_md_is_the_current_reference() {
    let on_disk =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/api.md")).unwrap();
    assert!(
        on_disk.contains(&api_docs::markdown()),
        "docs/api.md is out of date: run `cargo run --release -- api > docs/api.md`"
    );
}
