#!/bin/sh
# Runs every benchmark and regenerates bench/figures.md (see bench/figures.py).
exec python3 "$(dirname "$0")/figures.py" "$@"
