#!/usr/bin/env bash
# One rank of an MPI pytest run: rank 0 reports, the others log and show it on failure.
rank="${OMPI_COMM_WORLD_RANK:-0}"
if [ "$rank" = 0 ]; then
    exec python -m pytest -p no:cacheprovider --color=no "$@"
fi
log="$(mktemp)"
python -m pytest -p no:cacheprovider -q "$@" >"$log" 2>&1
code=$?
if [ "$code" -ne 0 ]; then
    echo "== pytest on rank $rank failed (exit $code):"
    cat "$log"
fi
rm -f "$log"
exit "$code"
