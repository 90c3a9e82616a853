#!/usr/bin/env bash
# The main job (make demo). Grows with the project; see README "Status".
set -euo pipefail
LSF=${1:-build/bin/lsf}
"$LSF" --version
"$LSF" --help
