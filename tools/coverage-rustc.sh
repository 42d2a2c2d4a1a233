#!/bin/sh
# rustc wrapper for coverage runs (tools/coverage.sh): keeps `-Cinstrument-coverage`
# for flippy's own crates and drops it for dependencies. Instrumented nalgebra puts an
# atomic counter in every one of its small inline functions, which makes the hot path
# 10-30x slower and says nothing about flippy's coverage.
rustc="$1"
shift
if [ -n "$CARGO_PKG_NAME" ] && [ "$CARGO_PKG_NAME" != flippy ]; then
    for a in "$@"; do
        shift
        [ "$a" = "-Cinstrument-coverage" ] || set -- "$@" "$a"
    done
fi
exec "$rustc" "$@"
