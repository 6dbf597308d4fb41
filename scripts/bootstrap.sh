#!/usr/bin/env bash
# Set up the project in a virtual environment inside the checkout (.venv). Idempotent.
#   bash scripts/bootstrap.sh          # the app and the library
#   bash scripts/bootstrap.sh --dev    # + test and lint tools, and Chromium for the browser tests
set -euo pipefail
cd "$(dirname "$0")/.."

dev=0
for arg in "$@"; do
  case "$arg" in
    --dev) dev=1 ;;
    *) echo "unknown option: $arg (use --dev)" >&2; exit 2 ;;
  esac
done

if [ ! -x .venv/bin/python ]; then
  python3.11 -m venv .venv 2>/dev/null || python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# torch first, pinned, so that nothing pulls a CUDA build (DESIGN.md).
.venv/bin/python -m pip install -q "torch==2.13.0"
if [ "$dev" = 1 ]; then
  .venv/bin/python -m pip install -q -e ".[dev]"
  if ! command -v chromium >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
      apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null
    else
      echo "note: install Chromium (Debian package 'chromium') to run the browser tests" >&2
    fi
  fi
else
  .venv/bin/python -m pip install -q -e .
fi
echo "ready: .venv/bin/assistive-teleop --help"
