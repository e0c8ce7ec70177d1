#!/usr/bin/env bash
# Proves the set-up complete: makes a minimal Debian 12 root (debootstrap --variant=minbase, from
# the same mirror apt uses), copies a clean clone of this repository's HEAD into it, and runs the
# README's commands inside it (chroot): `apt-get install make` (a bare Debian has no make), then
# `make demo`, then `make test`. Prints each command's exit code and wall time; exits non-zero
# when any of them failed. Needs root (or sudo). Too slow for CI: about 21 minutes on a 2-core machine (README).
#
#   scripts/fresh-machine-check.sh [--root DIR] [--keep] [--no-shared]
#     --root DIR    where the root is made (default /var/tmp/dlvins-fresh-root; emptied first)
#     --keep        keep the root afterwards (default: delete it)
#     --no-shared   do not bind ../shared into the root (tests that need it then skip, as in a
#                   user's fresh clone); by default it is bound read-only beside the clone
#
# Logs: <root>/../dlvins-fresh-check-logs/{debootstrap,make-demo,make-test}.log
set -euo pipefail

ROOT=/var/tmp/dlvins-fresh-root
KEEP=0
SHARED=1
while [ $# -gt 0 ]; do
  case "$1" in
    --root) ROOT=$2; shift 2 ;;
    --keep) KEEP=1; shift ;;
    --no-shared) SHARED=0; shift ;;
    -h | --help) sed -n 2,14p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "fresh-machine-check: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

REPO=$(cd "$(dirname "$0")/.." && pwd)
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
"$REPO/scripts/install-deps.sh" --fresh-check

LOGS="$(dirname "$ROOT")/dlvins-fresh-check-logs"
mkdir -p "$LOGS"
MIRROR=$(grep -hoE 'https?://deb\.debian\.org/debian/?' /etc/apt/sources.list /etc/apt/sources.list.d/*.sources \
           /etc/apt/sources.list.d/*.list 2>/dev/null | head -n1 || true)
MIRROR=${MIRROR:-http://deb.debian.org/debian}

MOUNTS=()
cleanup() {
  for ((i = ${#MOUNTS[@]} - 1; i >= 0; i--)); do $SUDO umount -l "${MOUNTS[i]}" 2>/dev/null || true; done
  if [ "$KEEP" -eq 0 ] && [ -d "$ROOT" ]; then $SUDO rm -rf --one-file-system "$ROOT"; fi
}
trap cleanup EXIT
bind() {  # bind SRC DEST [ro]
  $SUDO mkdir -p "$2"
  $SUDO mount --bind "$1" "$2"
  MOUNTS+=("$2")
  if [ "${3:-}" = ro ]; then $SUDO mount -o remount,bind,ro "$2"; fi
}

# A check that was killed (session stopped, SIGKILL) never ran cleanup: its mounts are still there.
# Detach every mount under the root, deepest first, before emptying it.
stale_mounts() { awk -v r="$ROOT" '$2 == r || index($2, r "/") == 1 { print $2 }' /proc/self/mounts | sort -r; }
for m in $(stale_mounts); do
  echo "fresh-machine-check: detaching a mount left by an earlier check: $m"
  $SUDO umount -l "$m" 2>/dev/null || true
done
if [ -n "$(stale_mounts)" ]; then
  echo "fresh-machine-check: mounts under $ROOT could not be detached; not emptying it:" >&2
  stale_mounts >&2
  exit 1
fi

echo "fresh-machine-check: debootstrap bookworm (minbase) from $MIRROR into $ROOT"
$SUDO rm -rf --one-file-system "$ROOT"
t0=$(date +%s)
if ! $SUDO debootstrap --variant=minbase bookworm "$ROOT" "$MIRROR" > "$LOGS/debootstrap.log" 2>&1; then
  echo "fresh-machine-check: debootstrap failed, see $LOGS/debootstrap.log" >&2
  exit 1
fi
echo "fresh-machine-check: root made in $(($(date +%s) - t0)) s"
# The root's apt uses the host's sources (the same mirror and security archive), nothing else.
$SUDO cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
for f in /etc/apt/sources.list.d/debian.sources /etc/apt/sources.list; do
  [ -f "$f" ] && grep -q 'deb.debian.org' "$f" && $SUDO cp "$f" "$ROOT$f"
done

# A clean clone of HEAD (committed work only, as CI sees it).
$SUDO mkdir -p "$ROOT/work"
$SUDO git clone -q --no-local "$REPO" "$ROOT/work/dlvins"
echo "fresh-machine-check: cloned $(git -C "$REPO" rev-parse --short HEAD) into /work/dlvins"
bind /proc "$ROOT/proc"
bind /sys "$ROOT/sys"
# The cgroup file systems under /sys, which a plain bind leaves out: slurmd (the Slurm engine's
# test cluster, tests/support/slurm_cluster) does not start without them. A slave copy, so that
# nothing done in the root reaches the host's mounts; cleanup's lazy umount detaches the subtree.
if mountpoint -q /sys/fs/cgroup; then
  $SUDO mount --rbind /sys/fs/cgroup "$ROOT/sys/fs/cgroup"
  $SUDO mount --make-rslave "$ROOT/sys/fs/cgroup"
  MOUNTS+=("$ROOT/sys/fs/cgroup")
fi
bind /dev "$ROOT/dev"
bind /dev/pts "$ROOT/dev/pts"
if [ "$SHARED" -eq 1 ] && [ -d "$REPO/../shared" ]; then bind "$(cd "$REPO/../shared" && pwd)" "$ROOT/work/shared" ro; fi

run_in_root() {  # run_in_root NAME COMMAND: prints "NAME: exit RC after S s"
  local name=$1 cmd=$2 t rc
  t=$(date +%s)
  set +e
  $SUDO chroot "$ROOT" /usr/bin/env -i HOME=/root PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 \
    /bin/bash -c "cd /work/dlvins && $cmd" > "$LOGS/$name.log" 2>&1
  rc=$?
  set -e
  echo "fresh-machine-check: '$cmd': exit $rc after $(($(date +%s) - t)) s (log: $LOGS/$name.log)"
  return $rc
}

status=0
run_in_root apt-install-make "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq make" || status=1
if [ $status -eq 0 ]; then
  run_in_root make-demo "make demo" || status=1
  tail -n 4 "$LOGS/make-demo.log" | sed 's/^/  demo> /'
  run_in_root make-test "make test" || status=1
  grep -E 'tests passed|tests failed' "$LOGS/make-test.log" | sed 's/^/  test> /' || true
fi
grep -hE '^(Need to get|Fetched) ' "$LOGS/make-demo.log" | sed 's/^/  downloads> /' || true
if [ $status -eq 0 ]; then echo "fresh-machine-check: PASSED"; else echo "fresh-machine-check: FAILED"; fi
exit $status
