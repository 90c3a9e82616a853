# Sourced by tools/demo.sh and tools/demo_single_domain.sh after they set DEMO_DEFAULT_OUT: the set-up
# both demos share. Arguments: [LSF_BINARY] [OUT_DIR] (defaults build/bin/lsf and DEMO_DEFAULT_OUT).
set -euo pipefail
LSF=${1:-build/bin/lsf}
OUT=${2:-$DEMO_DEFAULT_OUT}
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# Worker threads sleep instead of spinning while they wait: on a shared or busy machine spinning
# threads make every small parallel region wait for descheduled spinners (docs/training.md).
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}

"$LSF" --version
demo_start=$(date +%s)

# "demo finished in M min S s:" from the start above.
demo_finished() {
    local t=$(( $(date +%s) - demo_start ))
    echo "demo finished in $(( t / 60 )) min $(( t % 60 )) s:"
}
