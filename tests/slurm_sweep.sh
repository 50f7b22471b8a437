#!/usr/bin/env bash
# A sweep through a real one-node Slurm cluster, checked against the same sweep run locally.
#
# Installs slurm-wlm and munge if they are missing (needs root), starts the cluster with
# scripts/slurm.sh, plans 8 short case-A runs (2 s each; half of them fail numerically on
# purpose, so failures travel through Slurm too), submits them with
# `esail sweep slurm DIR --submit --wait`, collects, and compares results.csv with that of
# `esail sweep run` of the same sweep: every column but wall_s must match byte for byte.
# Stops the daemons it started, by pid, however it ends. Run by .ci/run after `cargo test`.
#
#   tests/slurm_sweep.sh     uses target/debug/esail as `cargo test` builds it; ESAIL=... overrides
set -euo pipefail
cd "$(dirname "$0")/.."
started=$(date +%s)

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "slurm_sweep: installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q slurm-wlm munge >/dev/null ||
        { apt-get update -q >/dev/null && apt-get install -y -q slurm-wlm munge >/dev/null; }
fi

if [ -z "${ESAIL:-}" ]; then
    # The binary `cargo test` builds (a no-op after it: `cargo build` would unify the
    # dependencies' features differently and rebuild them).
    cargo test --locked --no-run --quiet
    ESAIL=$PWD/target/debug/esail
fi
export ESAIL

work=$(mktemp -d "${TMPDIR:-/tmp}/esail-slurm-sweep.XXXXXX")
cleanup() {
    scripts/slurm.sh down "$work/slurm" >/dev/null || true
    rm -rf "$work"
}
trap cleanup EXIT
scripts/slurm.sh up "$work/slurm"
export SLURM_CONF=$work/slurm/slurm.conf

cat > "$work/sweep.toml" <<'TOML'
base = "A"
[set]
"integrator.t_end_s" = 2.0
[grid]
"deployment.speed_mps" = [0.1, 0.2]
"integrator.max_iterations" = [20, 1]
"thrust.force_n" = [0.0, 0.01]
TOML
"$ESAIL" sweep plan "$work/sweep.toml" --out "$work/slurm-sweep"
"$ESAIL" sweep plan "$work/sweep.toml" --out "$work/local-sweep"

# Run 0 looks taken by an array task on another node that died (Slurm has no job 424242):
# the new array task must take it over.
cat > "$work/slurm-sweep/runs/0000/task.json" <<'JSON'
{"state": "running", "pid": 1, "host": "gone-node", "slurm": "424242_0", "exit_code": null, "message": ""}
JSON
submitted=$("$ESAIL" sweep slurm "$work/slurm-sweep" --submit --wait --time 00:05:00)
echo "slurm_sweep: $submitted ended"
# "job array 1, 8 tasks": the job id is the third word.
job=$(echo "$submitted" | awk '{print $3}' | tr -d ,)
[[ "$job" =~ ^[0-9]+$ ]] || { echo "slurm_sweep: FAILED: no job id in: $submitted" >&2; exit 1; }
"$ESAIL" sweep status "$work/slurm-sweep"
"$ESAIL" sweep collect "$work/slurm-sweep"
"$ESAIL" sweep run "$work/local-sweep" --jobs 2
"$ESAIL" sweep collect "$work/local-sweep"

fail() { echo "slurm_sweep: FAILED: $*" >&2; exit 1; }
# Every run went through Slurm: its task record names the array task.
for i in $(seq 0 7); do
    grep -q "\"slurm\": \"${job}_$i\"" "$work/slurm-sweep/runs/$(printf %04d "$i")/task.json" ||
        fail "run $i was not run by array task ${job}_$i"
done
rows=$(($(wc -l < "$work/slurm-sweep/results.csv") - 1))
[ "$rows" -eq 8 ] || fail "results.csv has $rows rows, expected 8"
[ "$(grep -c ',completed,0,' "$work/slurm-sweep/results.csv")" -eq 4 ] || fail "expected 4 completed runs"
[ "$(grep -c ',failed,1,' "$work/slurm-sweep/results.csv")" -eq 4 ] || fail "expected 4 failed runs"
# wall_s, the last column, is the one that cannot repeat.
strip() { sed 's/,[^,]*$//' "$1/results.csv"; }
if ! diff <(strip "$work/slurm-sweep") <(strip "$work/local-sweep"); then
    fail "results.csv differs between Slurm and esail sweep run"
fi
echo "slurm_sweep: ok, Slurm and local results identical (wall_s aside), $(($(date +%s) - started)) s"
