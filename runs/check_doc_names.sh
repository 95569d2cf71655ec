#!/usr/bin/env bash
# docs/ARCHITECTURE.md names the code's functions, types and files: every
# `CamelCase` identifier in it must occur in a source file, and every
# `path/like/this.h` must exist (under the repository or one of the source
# folders), so the description cannot drift from the code unnoticed.
# Templates (NAME, *) and file pairs (x.h/.cpp) are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
doc=docs/ARCHITECTURE.md
missing=0
while IFS= read -r name; do
  name=${name%%(*}
  case "$name" in *NAME* | *'*'* | */.cpp | "#include"* | build/*) continue ;; esac
  if [[ "$name" == */* || "$name" =~ \.(h|cpp|md|sh|toml)$ ]]; then
    found=0
    for root in . docs kernel kernel/effects objectives calibrate calibrate/calibration \
      calibrate/diagnosis runs runs/cli runs/executor runs/files runs/jobs tests; do
      [[ -e "$root/${name%/}" ]] && found=1 && break
    done
    ((found)) || { echo "ARCHITECTURE.md names a file that does not exist: $name" >&2; missing=1; }
  elif [[ "$name" =~ ^[A-Za-z_][A-Za-z0-9_:]*$ && "$name" =~ [A-Z] ]]; then
    git grep -qw -- "${name##*::}" -- '*.h' '*.cpp' ||
      { echo "ARCHITECTURE.md names what no source defines: $name" >&2; missing=1; }
  fi
done < <(grep -o '`[^`]*`' "$doc" | tr -d '`' | sort -u)
exit "$missing"
