#!/usr/bin/env bash
# Installs what the workspace needs on a fresh Debian machine that has the Rust toolchain:
# `setup_apt` the Debian packages of the -sys crates and tools, `setup_build` the venv .venv with
# the pinned packaging tools (Zig, cargo-zigbuild: tools/requirements-build.txt), `setup_python`
# the same venv with the pinned test packages (tests/requirements.txt, which includes the build
# ones). Sourced by demo.sh and test.sh; each step only installs what is missing.
set -euo pipefail

SECONDS=0
step() { printf '\n== [%4ds] %s\n' "$SECONDS" "$*"; }

APT_PACKAGES=(gcc g++ pkg-config libfontconfig1-dev libfreetype-dev fonts-dejavu-core binutils python3-venv valgrind libtbb12)

setup_apt() {
    local missing=() p
    for p in "${APT_PACKAGES[@]}"; do
        dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
    done
    if [ ${#missing[@]} -gt 0 ]; then
        step "apt-get install ${missing[*]}"
        local sudo=""
        [ "$(id -u)" -eq 0 ] || sudo="sudo"
        $sudo apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
    fi
}

make_venv() {
    if [ ! -x .venv/bin/python ]; then
        step "python venv .venv"
        python3 -m venv .venv
    fi
}

setup_build() {
    make_venv
    .venv/bin/python -m pip install -q --disable-pip-version-check -r tools/requirements-build.txt
}

setup_python() {
    make_venv
    .venv/bin/python -m pip install -q --disable-pip-version-check -r tests/requirements.txt
}
