#!/usr/bin/env bash
# Runs a command (output discarded) and prints its peak resident memory in MB (the children's
# maximum RSS, from getrusage). Usage: bench/peak_rss.sh CMD [ARGS...]
exec /usr/bin/python3 -c 'import resource, subprocess, sys
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(round(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024))' "$@"
