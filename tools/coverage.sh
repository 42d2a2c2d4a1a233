#!/bin/sh
# Line coverage of the workspace's sources (src/ and crates/*/src/) with cargo-tarpaulin's LLVM engine (source-based: counts
# inlined code and the `flippy` child processes the CLI tests start), in release
# mode. Prints tarpaulin's per-file table, then the total for all sources, the
# total outside the CLI glue (src/cli/*, src/main.rs) and the ten lowest files.
# Usage: tools/coverage.sh [TARGET_DIR]   (≈ 20 min on an idle 2-core machine)
set -eu
cd "$(dirname "$0")/.."
target="${1:-${CARGO_TARGET_DIR:-target}/coverage}"
log="$target/coverage.log"
mkdir -p "$target"
RUSTC_WRAPPER="$PWD/tools/coverage-rustc.sh" cargo tarpaulin --engine llvm --release \
    --skip-clean --target-dir "$target" --timeout 3600 --out Json --out Stdout \
    --output-dir "$target" >"$log" 2>&1 || { tail -40 "$log"; exit 1; }
sed -n '/Tested\/Total Lines/,$p' "$log"
grep -E '^\|\| (src|crates/[^/]+/src)/.*: [0-9]+/[0-9]+( .*)?$' "$log" | sed 's/^|| //; s/: / /' |
    awk '{ split($2, a, "/"); c = a[1]; n = a[2]; all_c += c; all_n += n
           if ($1 !~ /^src\/cli\// && $1 != "src/main.rs") { lib_c += c; lib_n += n }
           printf "%6.1f%% %5d/%-5d %s\n", n ? 100 * c / n : 100, c, n, $1 > "/dev/stderr" }
         END { printf "all sources:            %.1f%% (%d / %d lines)\n", 100 * all_c / all_n, all_c, all_n
               printf "outside the CLI glue:   %.1f%% (%d / %d lines)\n", 100 * lib_c / lib_n, lib_c, lib_n }' \
    2>"$target/per-file.txt"
echo "lowest files:"
sort -n "$target/per-file.txt" | head -10
