#!/usr/bin/env bash
# One-command set-up of the workspace (run by `make setup`):
#   1. .venv with Python 3.11          2. the pinned requirements/*.txt
#   3. the ROS wheels' cmake fix-up    4. core and tools editable in .venv (.venv/bin/uav-coverage)
#   5. `colcon build` of src/ into build/ and install/
# Each step keeps a stamp keyed on a hash of its inputs and is skipped when they did not change.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
VENV="$ROOT/.venv"
STAMPS="$VENV/.setup-stamps"
BUILD_STAMP="$ROOT/build/.setup-stamp"
REQS=(requirements/ros.txt requirements/base.txt requirements/train.txt requirements/llm.txt)
T0=$SECONDS

say() { printf '[setup %3ds] %s\n' "$((SECONDS - T0))" "$*"; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }
# pip's notes about the local mirrors are noise: drop them, keep everything else.
filter_pip() {
    grep -v -E "Location 'file:///opt/pypi|^Looking in (indexes|links)|^ *WARNING: Location" || true
}
stamp_ok() { [[ -f "$1" && "$(cat "$1")" == "$2" ]]; }

# --- 1. the virtual environment -----------------------------------------------------------
find_python() {
    local cand
    for cand in "${PYTHON:-}" python3.11 python3; do
        [[ -n "$cand" ]] || continue
        command -v "$cand" >/dev/null 2>&1 || continue
        if "$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
            echo "$cand"; return 0
        fi
    done
    return 1
}
if ! "$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
    PY=$(find_python) || die "Python 3.11 not found (the ROS 2 Jazzy wheels are cp311): install python3.11 or set PYTHON=/path/to/python3.11"
    say "creating .venv with $("$PY" --version 2>&1)"
    rm -rf "$VENV"
    "$PY" -m venv "$VENV"
fi
VPY="$VENV/bin/python"
mkdir -p "$STAMPS"
hash_of() { "$VPY" "$ROOT/tools/tree_hash.py" "$@"; }

# --- 2. pinned requirements ---------------------------------------------------------------
for r in "${REQS[@]}"; do [[ -f "$r" ]] || die "missing $r"; done
REQ_HASH=$(cat "${REQS[@]}" | sha256sum | cut -c1-32)
if stamp_ok "$STAMPS/requirements" "$REQ_HASH"; then
    say "requirements: unchanged, skipped"
else
    rm -f "$STAMPS/requirements" "$STAMPS/core"
    say "requirements: installing ${REQS[*]} (first time: several minutes)"
    pip_args=()
    for r in "${REQS[@]}"; do pip_args+=(-r "$r"); done
    "$VPY" -m pip install --quiet --disable-pip-version-check "${pip_args[@]}" 2>&1 | filter_pip \
        || die "pip install of ${REQS[*]} failed (see above): fix the pin it names"
    echo "$REQ_HASH" > "$STAMPS/requirements"
    say "requirements: installed"
fi

# --- 3. ROS wheel workarounds (idempotent, cheap: always checked) --------------------------
"$VPY" "$ROOT/tools/patch_ros_wheels.py" "$VENV" | sed 's/^/[setup] /'
# the venv as a ROS underlay (local_setup.*), so install/setup.bash chains it (AMENT_PREFIX_PATH)
"$VPY" "$ROOT/tools/venv_underlay.py" "$VENV" | sed 's/^/[setup] /'

# --- 4. the onboard library and the tools, editable, so .venv/bin/uav-coverage exists -------
EDITABLE=(src/uav_coverage_core src/uav_coverage_tools)
EDIT_HASH="$REQ_HASH-$(hash_of $(for p in "${EDITABLE[@]}"; do echo "$p/setup.py" "$p/setup.cfg" "$p/package.xml"; done))"
if stamp_ok "$STAMPS/core" "$EDIT_HASH" && [[ -x "$VENV/bin/uav-coverage" ]]; then
    say "core and tools packages: unchanged, skipped"
else
    say "core and tools packages: pip install -e ${EDITABLE[*]}"
    # one at a time: a core from before the split owned uav-coverage, and its uninstall
    # would remove the script the tools package just made
    for p in "${EDITABLE[@]}"; do
        "$VPY" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
            -e "$p" 2>&1 | filter_pip || die "pip install -e $p failed (see above)"
    done
    [[ -x "$VENV/bin/uav-coverage" ]] || die "pip did not create .venv/bin/uav-coverage"
    echo "$EDIT_HASH" > "$STAMPS/core"
fi

# --- 5. colcon build ------------------------------------------------------------------------
# --symlink-install links each ament_python package's module folder into build/, so edits and
# new modules inside src/<pkg>/<pkg>/ need no rebuild: those folders are left out of the hash.
# Anything else (setup.py, package.xml, launch/, config/, msg/, CMakeLists.txt) rebuilds.
skip=()
for setup_py in src/*/setup.py; do
    pkg_dir=$(dirname "$setup_py")
    skip+=(--skip "$pkg_dir/$(basename "$pkg_dir")")
done
SRC_HASH="$REQ_HASH-$(hash_of "${skip[@]}" src colcon.meta tools/venv_underlay.py)"
filter_colcon() {
    # An older venv without local_setup files (tools/venv_underlay.py): colcon's warning is noise.
    grep -v "in the environment variable AMENT_PREFIX_PATH doesn't contain any 'local_setup" || true
}
if stamp_ok "$BUILD_STAMP" "$SRC_HASH" && [[ -f install/setup.bash ]]; then
    say "colcon build: src/ unchanged, skipped"
else
    rm -f "$BUILD_STAMP"
    say "colcon build: building src/ (log: log/latest_build)"
    # A clean environment for the build: the venv is the only underlay, whatever the caller sourced.
    if ! env -u PYTHONPATH -u COLCON_PREFIX_PATH -u ROS_PACKAGE_PATH -u AMENT_CURRENT_PREFIX \
        VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" \
        AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" \
        "$VENV/bin/colcon" build --symlink-install \
            --event-handlers console_cohesion- console_direct- console_start_end+ status- \
            summary+ desktop_notification- terminal_title- 2>&1 | filter_colcon
    then
        die "colcon build failed: see log/latest_build/<package>/stdout_stderr.log"
    fi
    # --symlink-install leaves links to files since removed from src/: drop the dangling ones.
    find build install -xtype l -delete
    echo "$SRC_HASH" > "$BUILD_STAMP"
fi
say "done: .venv/bin/uav-coverage, install/setup.bash ready"
