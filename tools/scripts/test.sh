#!/usr/bin/env bash
# Runs every check of the workspace on a fresh machine: installs what is missing (apt packages,
# a Python venv with pinned packages), then formatting, lints, Rust tests, packaging, leak and
# fuzz checks, the demo, a sharded sweep and the Python tests that load the FMUs with fmpy.
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/scripts/setup.sh
setup_apt
setup_python

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy"
cargo clippy --release --workspace --all-targets --quiet -- -D warnings
cargo clippy --release -p fmi-export --features fault-injection --quiet -- -D warnings
# The controller core without the standard library, as the firmware uses it.
cargo clippy --release -p prnn-abc --no-default-features --quiet -- -D warnings
(cd firmware && cargo fmt --check)

step "cargo deny: the licences, bans and sources of every dependency (deny.toml)"
.venv/bin/cargo-deny --log-level error check --hide-inclusion-graph licenses bans sources

step "cargo test"
cargo test --release --workspace

step "the panic guard's test DLL (Windows, fault injection: target/fault-injection)"
cargo xtask fault-dll

step "package the FMUs (target/fmu: FMI 2.0, target/fmu/fmi3: FMI 3.0; x86-64 Linux, x86-64 Windows, aarch64 Linux)"
cargo xtask fmu

step "leaks: 10,000 lifecycles of each FMU (PrnnAbc, CartPole, CartPoleRapier) per FMI version natively (memory flat), 2,000 under valgrind"
cargo build --release --quiet -p prnn-abc-fmu --example lifecycle
target/release/examples/lifecycle 10000 --check-flat
# The handle registry's slot chunks live for the whole process (still reachable); definite and
# indirect leaks fail the run. A leak in any cycle shows, so valgrind runs fewer of them.
valgrind -q --leak-check=full --show-possibly-lost=no --errors-for-leak-kinds=definite,indirect \
    --error-exitcode=1 target/release/examples/lifecycle 2000

step "fuzz smoke runs (libFuzzer + AddressSanitizer, ${FUZZ_SECONDS:-15} s each: the FMI functions of PrnnAbc, CartPole, CartPoleRapier; the master's import path)"
# cargo-fuzz 0.13.2 comes with the pinned test packages (tests/requirements.txt, into .venv/bin),
# so a fresh machine does not compile it; cargo finds it at the end of the PATH of the runs below.
fuzz_path="$PATH:$PWD/.venv/bin"
# cargo fuzz passes nightly-only flags (-Zsanitizer=address); RUSTC_BOOTSTRAP lets the stable
# toolchain accept them.
mkdir -p target
for fuzz_target in fmi_calls plant_calls rapier_plant_calls import_archives; do
    log="target/fuzz-smoke-$fuzz_target.log"
    # A target with seeds (fuzz/seeds/<target>) starts from them; new inputs go to its corpus.
    corpus=()
    if [ -d "fuzz/seeds/$fuzz_target" ]; then
        mkdir -p "fuzz/corpus/$fuzz_target"
        corpus=("corpus/$fuzz_target" "seeds/$fuzz_target")
    fi
    if ! (cd fuzz && PATH="$fuzz_path" RUSTC_BOOTSTRAP=1 cargo fuzz run -O "$fuzz_target" "${corpus[@]}" -- \
        -max_total_time="${FUZZ_SECONDS:-15}" -print_final_stats=1) > "$log" 2>&1; then
        tail -60 "$log"
        exit 1
    fi
    printf '%s: ' "$fuzz_target"
    grep -E "^stat::number_of_executed_units" "$log"
done

step "the demo into target/demo-check (checked by tests/python/test_demo.py)"
target/release/xtask demo --out target/demo-check > target/demo-check.log
tail -1 target/demo-check.log

step "prnn-cosim: sweeps/smoke.toml as 2 shards, merged"
rm -rf target/sweep-check
for k in 0 1; do
    target/release/prnn-cosim sweep sweeps/smoke.toml --shard $k/2 --out target/sweep-check/part-$k \
        --fmu target/fmu/PrnnAbc.fmu > /dev/null
done
target/release/prnn-cosim sweep-merge target/sweep-check/part-0 target/sweep-check/part-1 \
    --out target/sweep-check/merged > target/sweep-check/merge.log
head -1 target/sweep-check/merge.log

step "the quick report into target/report-check (checked by tests/python/test_report.py)"
rm -rf target/report-check
target/release/prnn-cosim report --quick --out target/report-check --fmu target/fmu/PrnnAbc.fmu \
    > target/report-check.log 2>&1 || { tail -20 target/report-check.log; exit 1; }
tail -1 target/report-check.log

step "the estimator sweep into target/estimator-sweep-check (checked by tests/python/test_estimator_sweep.py)"
target/release/prnn-cosim estimator-sweep --runs 1000 --out target/estimator-sweep-check \
    > target/estimator-sweep-check.log 2>&1 || { tail -20 target/estimator-sweep-check.log; exit 1; }
sed -n 3p target/estimator-sweep-check.log; sed -n 5p target/estimator-sweep-check.log

step "firmware: the no_std core and the analytic plant on a Cortex-M4F (thumbv7em-none-eabihf; run in QEMU by tests/python/test_firmware.py)"
# Debian's rustc-web builds core for the target from rust-web-src (-Zbuild-std, unstable: hence
# RUSTC_BOOTSTRAP); Debian's ld.lld links it against cortex-m-rt's link.x.
(cd firmware && RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 /usr/bin/cargo build --release --quiet \
    -Zbuild-std=core)
size firmware/target/thumbv7em-none-eabihf/release/prnn-abc-firmware
cargo build --release --quiet -p prnn-abc --example sil

step "pytest (fmpy, FMU Manipulation Toolbox, lxml, pythonfmu)"
.venv/bin/python -m pytest -q tests/python
