#!/usr/bin/env bash
# Set up the project in a virtual environment inside the checkout (.venv). Idempotent.
#   bash scripts/bootstrap.sh          # the app and the library
#   bash scripts/bootstrap.sh --dev    # + test and lint tools, and Chromium for the browser tests
#   bash scripts/bootstrap.sh --spacemouse   # + hidapi, for a 3Dconnexion SpaceMouse in the app (with or without --dev)
set -euo pipefail
cd "$(dirname "$0")/.."

dev=0
extras=()
for arg in "$@"; do
  case "$arg" in
    --dev) dev=1; extras+=(dev) ;;
    --spacemouse) extras+=(spacemouse) ;;
    *) echo "unknown option: $arg (use --dev and/or --spacemouse)" >&2; exit 2 ;;
  esac
done
spec="."
if [ "${#extras[@]}" -gt 0 ]; then spec=".[$(IFS=,; echo "${extras[*]}")]"; fi

if [ ! -x .venv/bin/python ]; then
  python3.11 -m venv .venv 2>/dev/null || python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# torch first, pinned, and its CPU build, so that nothing pulls a CUDA build: PyPI's Linux torch is the CUDA one
# (several GB of nvidia-* packages). From PyTorch's CPU index; pip's own find-links still apply (a local CPU wheel
# is found there first). Only if that index cannot be reached, from pip's configured sources as they are.
if ! .venv/bin/python -m pip install -q --index-url https://download.pytorch.org/whl/cpu --timeout 15 --retries 1 \
    "torch==2.13.0"; then
  echo "note: PyTorch's CPU index was not reachable; installing torch==2.13.0 from pip's configured sources" >&2
  .venv/bin/python -m pip install -q "torch==2.13.0"
fi
if ! .venv/bin/python -W ignore -c "import sys, torch; sys.exit(torch.version.cuda is not None)"; then
  echo "warning: .venv has a CUDA build of torch; for the CPU one: .venv/bin/python -m pip install --force-reinstall" \
    "--index-url https://download.pytorch.org/whl/cpu torch==2.13.0" >&2
fi
.venv/bin/python -m pip install -q -e "$spec"
if [ "$dev" = 1 ]; then
  if ! command -v chromium >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
      apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null
    else
      echo "note: install Chromium (Debian package 'chromium') to run the browser tests" >&2
    fi
  fi
fi
echo "ready: .venv/bin/assistive-teleop --help"
