#!/usr/bin/env bash
# in_netns.sh COMMAND...: runs COMMAND inside a private network namespace whose loopback
# carries multicast (a test binary that opens udpm sockets of its own). Exits 77 (skipped)
# when namespaces are not available.
set -euo pipefail
source "$(dirname "$0")/netns.sh"
enter_private_netns "$@"
exec "$@"
