#!/usr/bin/env bash
# Reproduces the default BoW vocabulary models/bow/brief256_k10_l5.dlvbow (dlvins's own format)
# byte for byte, from simulator images that no test or benchmark evaluates on:
#   dlvins simulate --world hall --seed 1234 --preset aerial_fast --mono --duration 60   (1201 frames)
#   dlvins vocab train --k 10 --levels 5 --max-corners 500 --seed 1                     (every frame)
# Takes about 40 s on one core (15 s rendering, 10 s BRIEF, 10 s clustering) and 310 MB of
# temporary disk.
#
# usage: scripts/train-vocabulary.sh [--check | --verify] [OUT]
#   OUT       file to write (default models/bow/brief256_k10_l5.dlvbow; the build writes
#             <build>/models/bow/brief256_k10_l5.dlvbow, target default_vocabulary)
#   --check   train into a temporary file and compare it with models/SHA256SUMS; exit 1 if it differs
#   --verify  write OUT, then exit 1 (removing OUT) if it differs from models/SHA256SUMS
# DLVINS=path/to/dlvins overrides the binary (default build/release/dlvins).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dlvins=${DLVINS:-$root/build/release/dlvins}
relative=bow/brief256_k10_l5.dlvbow
check=0
verify=0
case ${1:-} in
  --check) check=1; shift ;;
  --verify) verify=1; shift ;;
  -h|--help) sed -n '2,12p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
  -*) echo "error: unknown option '$1' (usage: scripts/train-vocabulary.sh [--check] [OUT])" >&2; exit 2 ;;
esac
out=${1:-$root/models/$relative}
[[ -x $dlvins ]] || { echo "error: $dlvins not found (build it, or set DLVINS)" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
[[ $check == 1 ]] && out=$work/vocabulary.dlvbow

mkdir -p "$(dirname "$out")"
"$dlvins" simulate --out "$work/sim" --world hall --seed 1234 --preset aerial_fast --mono --duration 60
"$dlvins" vocab train --images "$work/sim/mav0/cam0/data" --k 10 --levels 5 --max-corners 500 --seed 1 --out "$out"

hash=$(sha256sum "$out" | cut -d' ' -f1)
listed=$(awk -v f="$relative" '$2 == f || $2 == "*" f {print $1}' "$root/models/SHA256SUMS" 2>/dev/null || true)
echo "sha256 $hash ($out)"
if [[ $check == 1 ]]; then
  if [[ $hash == "$listed" ]]; then
    echo "reproduced: matches models/SHA256SUMS"
  else
    echo "error: differs from models/SHA256SUMS ($listed)" >&2
    exit 1
  fi
elif [[ $verify == 1 && $hash != "$listed" ]]; then
  rm -f "$out"
  echo "error: the vocabulary differs from models/SHA256SUMS ($listed): BRIEF, the simulator or training changed" >&2
  exit 1
elif [[ -n $listed && $hash != "$listed" ]]; then
  echo "note: differs from models/SHA256SUMS ($listed); update it if this file is to become the default"
fi
