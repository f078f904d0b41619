#!/usr/bin/env bash
# Sets up a fresh Debian machine for kiterunner: the renderer's system libraries (when missing), a virtual
# environment in .venv, and the package with its test dependencies. Safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
ldconfig -p | grep -q 'libEGL.so.1 ' || need_apt+=(libegl1)
ldconfig -p | grep -q 'libEGL_mesa.so.0 ' || need_apt+=(libegl-mesa0)
ls /usr/lib/*/dri/swrast_dri.so /usr/lib/*/dri/*_dri.so >/dev/null 2>&1 || need_apt+=(libgl1-mesa-dri)
ldconfig -p | grep -q 'libOSMesa.so' || need_apt+=(libosmesa6)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "installing Debian packages for offscreen rendering: ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# torch==2.13.0 is pinned in pyproject: on these machines it resolves to the local CPU wheel.
.venv/bin/python -m pip install -q -e '.[dev]'
