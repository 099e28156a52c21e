#!/usr/bin/env bash
# Fuzzes every reader of swerve for a fixed number of runs each, capped at a few seconds per
# target (about a minute in all on two cores, after the build), the corpus seeded from the
# repository's real files (src/seeds.rs).
# A crash stops the script with libFuzzer's report and the input in fuzz/artifacts/<target>/;
# keep such an input as a regression test in crates/swerve/tests/fuzz_regressions.rs.
#
# Usage: fuzz/run.sh [SCALE]   (SCALE multiplies every target's run count and time cap; default 1)
set -euo pipefail
cd "$(dirname "$0")"

# cargo-fuzz builds with nightly-only flags (sanitizers); the stable toolchain accepts them so.
export RUSTC_BOOTSTRAP=1
if ! command -v cargo-fuzz > /dev/null; then
  cargo install cargo-fuzz --version 0.13.1 --locked
fi

scale="${1:-1}"
corpus="$(mktemp -d)"
trap 'rm -rf "$corpus"' EXIT
cargo run --quiet --release --bin seeds -- "$corpus"

# Runs per target, chosen for a few seconds each: the slow readers (depth decoding, DMP
# learning from a demonstration) get fewer. On a loaded machine a target stops at its time
# cap (seconds, loading the seed corpus included) before its runs are done, so the whole run
# stays near 8 x 7 s whatever the load (libFuzzer runs every seed before it looks at the cap).
declare -A runs=(
  [pcd]=10000 [ply]=10000 [xyz]=10000 [depth_png]=1000
  [scene_json]=10000 [scene_toml]=4000 [demonstration_csv]=1500 [model]=1500
)
seconds=$(( 7 * scale ))
cargo fuzz build
for target in pcd ply xyz depth_png scene_json scene_toml demonstration_csv model; do
  n=$(( ${runs[$target]} * scale ))
  echo "fuzz $target: $n runs, at most $seconds s"
  log="$corpus/$target.log"
  if ! cargo fuzz run "$target" "$corpus/$target" -- \
      -runs="$n" -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=2048 -seed=1 > "$log" 2>&1; then
    tail -n 60 "$log" >&2
    echo "fuzz $target: failed; the input is in fuzz/artifacts/$target/" >&2
    exit 1
  fi
  grep -E '^Done' "$log" || true
done
echo "fuzz: every target ran without a crash"
