# Sourced by run.sh and test.sh from the repository root: make .venv (installing
# python3-venv as root if venv fails), then `venv_install ARGS`: pip install ARGS
# into it from a clean build directory.

make_venv() {
    python3 -m venv .venv
}
if [ ! -x .venv/bin/python ]; then
    if ! make_venv; then
        if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
            echo "python3 -m venv failed; installing python3-venv" >&2
            rm -rf .venv
            apt-get update && apt-get install -y python3-venv
            make_venv
        else
            echo "python3 -m venv failed (is python3-venv installed?)" >&2
            exit 1
        fi
    fi
fi

venv_install() {
    # Upgrading pip costs time; only do it for a pip older than 23 (Debian 12 has 23.0).
    if ! .venv/bin/python -c 'import sys, pip; sys.exit(int(pip.__version__.split(".")[0]) < 23)'; then
        .venv/bin/pip install --quiet --upgrade pip
    fi
    # pip builds in-tree; setuptools never prunes build/lib, so a module deleted
    # from the source would still be shipped. Start from a clean build dir.
    rm -rf build/lib build/bdist.*
    .venv/bin/pip install --quiet "$@"
}
