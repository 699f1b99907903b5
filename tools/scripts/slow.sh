#!/usr/bin/env bash
# The slow studies that stay out of the test command: the compatibility table with the slow
# importers (compat-slow.sh, about 10 min for fmi-sim's build), the report's robustness sweep as
# a Slurm job array on a one-node Slurm on this machine, checked row for row against the local
# run (slurm-sweep.sh), and the full report into out/report. Run after the demo or the test
# command, which build and package what these need.
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/scripts/compat-slow.sh
bash tools/scripts/slurm-sweep.sh sweeps/robustness.toml
target/release/prnn-cosim report --out out/report --fmu target/fmu/PrnnAbc.fmu
