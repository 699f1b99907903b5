#!/usr/bin/env bash
# The main job on a fresh machine: installs the Debian packages (with the cross compilers) and the
# packaging tools (Zig and cargo-zigbuild, into .venv) it needs, then builds and packages the FMUs
# for every platform and runs every scenario with both plants (`cargo xtask demo`), writing
# out/demo/.
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/scripts/setup.sh
setup_apt
setup_build
step "cargo xtask demo: build the tools, package the FMUs for every platform, run the scenarios"
cargo xtask demo "$@"
