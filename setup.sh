#!/usr/bin/env bash
# Set up evolver_wrap on a fresh Debian/Ubuntu machine:
#   1. Surface Evolver (Debian package evolver-nox) unless an Evolver is already there
#      (evolver-nox-d on PATH, or $EVOLVER pointing at a binary);
#   2. a virtual environment .venv with the package (editable), its test tools and the
#      documentation tools (mkdocs).
# Safe to run again: it skips what is already done.
set -euo pipefail
cd "$(dirname "$0")"

if [ -z "${EVOLVER:-}" ] && ! command -v evolver-nox-d >/dev/null 2>&1; then
  echo "setup: installing Surface Evolver (apt-get install evolver-nox)" >&2
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq evolver-nox >/dev/null
fi

PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
.venv/bin/python -m pip install -q -e '.[test,docs]'
echo "setup: ready ($(.venv/bin/evolver-wrap --version), $(evolver-nox-d -V 2>/dev/null | head -1 || echo "EVOLVER=${EVOLVER:-}"))" >&2
