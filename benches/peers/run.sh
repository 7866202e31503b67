#!/usr/bin/env bash
# Peer benchmark: creates benches/peers/.venv with the pinned peers, builds flowgrasp in
# release, and prints the ratio table (benches/peers/README.md). Arguments go to peers.py.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
python="${PYTHON:-python3.11}"
command -v "$python" >/dev/null 2>&1 || python=python3
if ! [ -x "$venv/bin/python" ] || ! cmp -s "$here/requirements.txt" "$venv/.requirements"; then
    "$python" -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
    cp "$here/requirements.txt" "$venv/.requirements"
fi
(cd "$root" && cargo build --release --quiet)
exec "$venv/bin/python" "$here/peers.py" --flowgrasp "$root/target/release/flowgrasp" "$@"
