#!/usr/bin/env bash
# Re-resolve requirements.lock (every transitive dependency, exact versions) from the ranges
# in pyproject.toml, for Python 3.11 on Linux. The README's commands install with
# `pip install -c requirements.lock`, so a fresh machine gets exactly this set.
# After refreshing: run the test suite, `unsnap demo --headless --seed N` for N = 0..4,
# `unsnap experiment --methods proposed --trials 20 --perturb`, and regenerate
# docs/reproduction.md (see its header) before committing the new lock.
set -euo pipefail
cd "$(dirname "$0")/.."
tools="$(mktemp -d)"
trap 'rm -rf "$tools"' EXIT
python3 -m venv "$tools/venv"
"$tools/venv/bin/pip" install -q "uv>=0.13,<0.14"
"$tools/venv/bin/uv" pip compile pyproject.toml \
  --extra test --extra dev --extra zenoh --extra robotiq --extra dataset \
  --python-version 3.11 --python-platform linux \
  --no-header --output-file requirements.lock.new "$@"
{
  echo "# The tested set: every transitive dependency of unsnap[test,dev,zenoh,robotiq,dataset]"
  echo "# for Python 3.11 on Linux. Used as pip constraints by the README's commands."
  echo "# Refresh with scripts/refresh-lock.sh (it says what to re-run after)."
  cat requirements.lock.new
} > requirements.lock
rm requirements.lock.new
sha256sum requirements.lock
