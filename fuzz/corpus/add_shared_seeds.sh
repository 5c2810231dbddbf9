#!/usr/bin/env bash
# Adds seeds taken from the real data to a run-time seed folder (never to fuzz/corpus/, and
# never committed): the first bytes of each Stanford scan (the header and the first vertices,
# so the fuzzer starts from the real dialect: obj_info lines, range_grid elements, binary
# bodies), each of them also shrunk to a few vertices as a valid file (shrink_ply.py), and each
# .conf file whole.
#   fuzz/corpus/add_shared_seeds.sh DATA_DIR OUT_DIR [HEAD_BYTES]
# writes OUT_DIR/ply/* and OUT_DIR/conf/*. Missing data is not an error (nothing is added).
set -euo pipefail
data=${1:?usage: add_shared_seeds.sh DATA_DIR OUT_DIR [HEAD_BYTES]}
out=${2:?usage: add_shared_seeds.sh DATA_DIR OUT_DIR [HEAD_BYTES]}
head_bytes=${3:-4096}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
mkdir -p "$out/ply" "$out/conf"
[ -d "$data" ] || exit 0
count=0
while IFS= read -r -d '' file; do
  name=$(echo "${file#"$data"/}" | tr '/' '_')
  case "$file" in
    *.ply)
      head -c "$head_bytes" "$file" >"$out/ply/$name"
      # and the same file shrunk to a few vertices, which the reader accepts
      /usr/bin/python3 "$here/shrink_ply.py" "$file" "$out/ply/small-$name" 16 ||
        rm -f "$out/ply/small-$name" ;;
    *.conf) head -c "$head_bytes" "$file" >"$out/conf/$name" ;;
    *) continue ;;
  esac
  count=$((count + 1))
done < <(find "$data" -type f \( -name '*.ply' -o -name '*.conf' \) -print0 | sort -z)
echo "$count seeds from $data" >&2
