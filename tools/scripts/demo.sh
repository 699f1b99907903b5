#!/usr/bin/env bash
# The main job on a fresh machine: installs the Debian packages it needs, then builds and packages
# the FMU and runs every scenario with both plants (`cargo xtask demo`), writing out/demo/.
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/scripts/setup.sh
setup_apt
exec cargo xtask demo "$@"
