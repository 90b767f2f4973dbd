#!/usr/bin/env bash
# The model's speed-up carried through: the demo, the genetic algorithm of `bench optimizers`
# and samples/section5.toml, this checkout against COMMIT (default 3fbbdca), side by side on
# this machine, on the paper's model (the one an older commit has), interleaved.
#   bash tests/benchmarks/carry_through.sh [COMMIT]
# Prints each run's wall-clock seconds, its stages (evolve, finish, render) and the load.
set -euo pipefail
commit=${1:-3fbbdca}
here=$(cd "$(dirname "$0")/../.." && pwd)
py=${PYTHON:-$here/.venv/bin/python}
work=$(mktemp -d)
trap 'git -C "$here" worktree remove --force "$work/theirs" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
if ! git -C "$here" worktree add --detach "$work/theirs" "$commit" >/dev/null 2>&1; then
  echo "carry_through.sh: $commit: not a commit of this repository" >&2
  exit 2
fi
sed 's/^\[batch\]/[batch]\nmodel = "paper"/' "$here/samples/section5.toml" > "$work/section5_paper.toml"
cli() {  # cli CHECKOUT ARGS...: that checkout's runner-usd (its package first on the path)
  local tree=$1; shift
  (cd "$work" && PYTHONPATH=$tree "$py" -c \
    'import sys; sys.path.insert(0, sys.argv[1]); from runner_usd.cli import main; sys.exit(main(sys.argv[2:]))' \
    "$tree" "$@")
}
stages() { "$py" -c 'import json, sys; print(json.load(open(sys.argv[1]))["seconds"])' "$1"; }
clock() { local t0; t0=$(date +%s.%N); "$@"; "$py" -c "import sys, time; print(f'{time.time() - float(sys.argv[1]):.1f}')" "$t0"; }
for round in 1 2; do
  for who in ours theirs; do
    if [ $who = ours ]; then tree=$here; args=(demo --model paper); else tree=$work/theirs; args=(demo); fi
    s=$(clock cli "$tree" "${args[@]}" --out "$work/demo_$who" --force -q --json | tail -1)
    echo "demo $who (round $round): $s s, stages $(stages "$work/demo_$who/run.json"), load $(cut -d' ' -f1 /proc/loadavg)"
  done
done
for who in ours theirs; do
  if [ $who = ours ]; then tree=$here; args=(bench --model paper optimizers); else tree=$work/theirs; args=(bench optimizers); fi
  line=$(cli "$tree" "${args[@]}" --methods ours --population 128 --generations 50 2>/dev/null | grep -E '^ours +[0-9.]+ +[0-9.]+$')
  echo "optimizers $who (best eval, median wall s): ${line#ours }, load $(cut -d' ' -f1 /proc/loadavg)"
done
for who in ours theirs; do
  if [ $who = ours ]; then tree=$here; spec=$work/section5_paper.toml; else tree=$work/theirs; spec=$here/samples/section5.toml; fi
  s=$(clock cli "$tree" batch "$spec" --out "$work/s5_$who" -q | tail -1)
  echo "section5 $who: $s s, load $(cut -d' ' -f1 /proc/loadavg)"
done
