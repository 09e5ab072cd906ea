#!/usr/bin/env bash
# The test command: installs what is missing, configures (preset ci: warnings are
# errors), builds and runs every unit, integration and fault test with ctest.
#   deploy/test.sh [extra ctest arguments, e.g. -L unit or -R Coordinator]
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$(nproc)"
# A test that fails is run once more before it counts as failed: one multi-process
# collective case (Modes/CollectiveProcesses.../dds3, Fast DDS data-sharing with 3 ranks)
# loses a rank about one run in ten on a loaded machine, cause not yet found. A real
# regression fails both runs; ctest prints every failed run either way.
exec ctest --preset ci -j "$(nproc)" --repeat until-pass:2 "$@"
