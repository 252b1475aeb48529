#!/usr/bin/env bash
# Idempotent setup for the SPlisHSPlasH peer benchmark.
#  - installs the Debian package libglvnd0 (system libGLdispatch.so.0, needed for the
#    LD_PRELOAD workaround) if it is missing;
#  - creates a venv at scripts/peer/.venv and installs pysplishsplash into it.
# Override the version with PYSPLISHSPLASH_VERSION (default 2.19.0).
# All messages go to stderr; on success the last stderr line names the installed version.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="$HERE/.venv"
WANT="${PYSPLISHSPLASH_VERSION:-2.19.0}"
PY="${PYTHON:-python3}"

log() { echo "[peer/setup] $*" >&2; }
die() { echo "[peer/setup] ERROR: $*" >&2; exit 1; }

# 1. System libGLdispatch (libglvnd0).
if ! dpkg-query -W -f='${Status}' libglvnd0 2>/dev/null | grep -q "install ok installed"; then
    log "libglvnd0 missing; installing with apt-get"
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null || die "need root (or sudo) to apt-get install libglvnd0"
        SUDO="sudo"
    fi
    $SUDO apt-get update -qq >&2 || die "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libglvnd0 >&2 \
        || die "apt-get install libglvnd0 failed"
fi
GLD="$(ldconfig -p 2>/dev/null | awk '/libGLdispatch\.so\.0 .*x86-64/ {print $NF; exit}')"
[ -n "$GLD" ] || GLD="/usr/lib/x86_64-linux-gnu/libGLdispatch.so.0"
[ -e "$GLD" ] || die "system libGLdispatch.so.0 not found (looked at $GLD) even though libglvnd0 is installed"

# 2. venv.
command -v "$PY" >/dev/null || die "$PY not found"
if [ ! -x "$VENV/bin/python" ]; then
    log "creating venv at $VENV"
    "$PY" -m venv "$VENV" || die "python3 -m venv failed (on Debian: apt-get install python3-venv)"
fi
VPY="$VENV/bin/python"

installed() {
    "$VPY" - <<'PYEOF' 2>/dev/null
import importlib.metadata as m
print(m.version("pysplishsplash"))
PYEOF
}

HAVE="$(installed || true)"
if [ "$HAVE" = "$WANT" ]; then
    log "pysplishsplash $HAVE already installed"
else
    log "installing pysplishsplash==$WANT (found: ${HAVE:-none})"
    if ! "$VPY" -m pip install -q --disable-pip-version-check "pysplishsplash==$WANT" >&2; then
        log "pysplishsplash==$WANT could not be installed; trying the newest 2.x"
        "$VPY" -m pip install -q --disable-pip-version-check "pysplishsplash>=2,<3" >&2 \
            || die "pip install pysplishsplash failed (needs PyPI access and a cp3xx manylinux x86_64 wheel for $("$VPY" -V 2>&1))"
    fi
    HAVE="$(installed || true)"
    [ -n "$HAVE" ] || die "pysplishsplash not importable after install"
fi

# 3. Smoke test: the import needs the preload (workaround 1).
if ! LD_PRELOAD="$GLD" "$VPY" -c "import pysplishsplash, pysplishsplash.Utilities" >/dev/null 2>&1; then
    die "import pysplishsplash fails even with LD_PRELOAD=$GLD"
fi
log "ok: pysplishsplash $HAVE in $VENV (LD_PRELOAD=$GLD)"
