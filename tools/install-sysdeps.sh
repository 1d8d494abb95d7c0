#!/usr/bin/env bash
# Installs the Debian packages a fresh machine lacks: Mesa EGL and OSMesa for offscreen
# rendering, and, when the Python given (default python3) cannot create a virtual
# environment (Debian's python3 without ensurepip), its venv package. Idempotent; does
# nothing on a machine that already has them.
#   usage: tools/install-sysdeps.sh [PYTHON]
set -euo pipefail
python="${1:-python3}"
need=(libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6)
missing=()
for p in "${need[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if command -v "$python" >/dev/null 2>&1 && ! "$python" -c "import ensurepip" >/dev/null 2>&1; then
  ver="$("$python" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
  if command -v apt-cache >/dev/null 2>&1 && apt-cache show "python${ver}-venv" >/dev/null 2>&1; then
    missing+=("python${ver}-venv")
  else
    missing+=(python3-venv)
  fi
fi
[ ${#missing[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
  echo "install-sysdeps: no apt-get here; install these (or their equivalents) by hand: ${missing[*]}" >&2
  exit 0
fi
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
echo "install-sysdeps: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
