#!/usr/bin/env bash
# Install the package (non-editable) into .venv and run lint + the test suite.
# Extra arguments are forwarded to pytest, e.g. ./scripts/test.sh -k test_package
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)

. scripts/_venv.sh

# The FMU tests compile C with the platform compiler.
if ! command -v cc >/dev/null && ! command -v gcc >/dev/null; then
    if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
        echo "no C compiler; installing gcc" >&2
        apt-get update && apt-get install -y gcc libc6-dev
    else
        echo "a C compiler (cc or gcc) is needed for the FMU tests" >&2
        exit 1
    fi
fi

venv_install '.[test]'

export AMENT_PREFIX_PATH="$ROOT/.venv"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=$(( $$ % 100 + 1 ))
export MPLBACKEND=Agg

lint_dirs=()
for d in wheelrail_ros test bench; do
    if [ -d "$d" ]; then lint_dirs+=("$d"); fi
done
.venv/bin/ruff check "${lint_dirs[@]}"

# Run pytest from test/ with importlib import mode and PYTHONSAFEPATH so the
# source tree's wheelrail_ros/ is never put on sys.path: the tests exercise the
# installed package. test/test_package.py asserts this.
# A test file or directory among the arguments replaces the default (the whole test/).
targets=("$ROOT/test")
for arg in "$@"; do
    case "$arg" in
        -*) ;;
        *) if [ -e "$arg" ] || [ -e "$ROOT/$arg" ] || [ -e "${arg%%::*}" ] \
               || [ -e "$ROOT/${arg%%::*}" ]; then targets=(); fi ;;
    esac
done
cd "$ROOT/test"
# Relative test paths are taken from the repository root.
args=()
for arg in "$@"; do
    case "$arg" in
        -*) args+=("$arg") ;;
        *) if [ ! -e "${arg%%::*}" ] && [ -e "$ROOT/${arg%%::*}" ]; then
               args+=("$ROOT/$arg")
           else
               args+=("$arg")
           fi ;;
    esac
done
PYTHONSAFEPATH=1 exec "$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider \
    --rootdir "$ROOT" --import-mode=importlib "${args[@]}" "${targets[@]}"
