#!/usr/bin/env bash
# Installs what the workspace needs on a fresh Debian machine that has the Rust toolchain:
# `setup_apt` the Debian packages of the -sys crates and tools, `setup_build` the venv .venv with
# the pinned packaging tools (Zig, cargo-zigbuild: tools/requirements-build.txt), `setup_python`
# the same venv with the pinned test packages (tests/requirements.txt, which includes the build
# ones). Sourced by demo.sh and test.sh; each step only installs what is missing.
set -euo pipefail

SECONDS=0
# Debian's cargo-web puts a second cargo (and rustc) in /usr/bin for the cross builds; the
# workspace itself builds with the machine's rustup toolchain, so that one comes first.
if [ -x "${CARGO_HOME:-$HOME/.cargo}/bin/cargo" ]; then
    export PATH="${CARGO_HOME:-$HOME/.cargo}/bin:$PATH"
fi
# Every step prints its title and the seconds since the start; while a step runs, a heartbeat
# prints its title again each minute, so that a long build or install never looks like a hang.
HEARTBEAT_FILE="$(mktemp)"
printf 'set-up' > "$HEARTBEAT_FILE"
step() {
    printf '\n== [%4ds] %s\n' "$SECONDS" "$*"
    printf '%s' "$*" > "$HEARTBEAT_FILE"
}
heartbeat() {
    local parent=$1 start=$2
    # The sleep does not hold the output open, so the heartbeat ends at once with its shell.
    while sleep "${HEARTBEAT_SECONDS:-60}" >/dev/null 2>&1 </dev/null; do
        kill -0 "$parent" 2>/dev/null || break
        printf '   [%4ds] still running: %s\n' "$(($(date +%s) - start))" "$(cat "$HEARTBEAT_FILE")"
    done
}
heartbeat $$ "$(($(date +%s) - SECONDS))" &
HEARTBEAT_PID=$!
trap 'kill "$HEARTBEAT_PID" 2>/dev/null; rm -f "$HEARTBEAT_FILE"' EXIT

APT_PACKAGES=(gcc g++ pkg-config libfontconfig1-dev libfreetype-dev fonts-dejavu-core binutils python3-venv valgrind libtbb12)
# The cross builds of the FMU binaries and their tests (without recommended packages): Debian's
# Rust compiler and cargo with the standard library's sources (for -Zbuild-std), mingw-w64 for
# Windows, the aarch64 gcc and glibc, Wine and qemu-user to run the binaries; ld.lld and
# qemu-system-arm for the Cortex-M4F firmware.
CROSS_PACKAGES=(rustc-web cargo-web rust-web-src mingw-w64 binutils-mingw-w64-x86-64
    gcc-aarch64-linux-gnu binutils-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user-static
    wine wine64 lld qemu-system-arm)

setup_apt() {
    local missing=() cross=() p
    for p in "${APT_PACKAGES[@]}"; do
        dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
    done
    for p in "${CROSS_PACKAGES[@]}"; do
        dpkg -s "$p" >/dev/null 2>&1 || cross+=("$p")
    done
    if [ $((${#missing[@]} + ${#cross[@]})) -gt 0 ]; then
        step "apt-get install ${missing[*]} ${cross[*]}"
        local sudo=""
        [ "$(id -u)" -eq 0 ] || sudo="sudo"
        echo "   (apt-get update, then the install: a few minutes on a fresh machine)"
        $sudo apt-get update -qq
        [ ${#missing[@]} -eq 0 ] ||
            DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
        [ ${#cross[@]} -eq 0 ] ||
            DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
                "${cross[@]}"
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
    step "pip install the packaging tools (tools/requirements-build.txt)"
    .venv/bin/python -m pip install -q --disable-pip-version-check -r tools/requirements-build.txt
}

setup_python() {
    make_venv
    step "pip install the test packages (tests/requirements.txt)"
    .venv/bin/python -m pip install -q --disable-pip-version-check -r tests/requirements.txt
}
