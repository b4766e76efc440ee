#!/usr/bin/env bash
# installed.sh BUILD_DIR SOURCE_DIR WORK PACKAGE_DIR PYTHON
# Installs the build into WORK/prefix (cmake --install) and imports the
# Python package from the prefix alone (PACKAGE_DIR under it): a case runs
# and its summary says completed.
set -euo pipefail
build=$1 source=$2 work=$3 package_dir=$4 python=$5
case "$work" in */python.installed) ;; *) echo "installed.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
ls "$work/prefix/$package_dir/fibreflow/"_fibreflow*.so "$work/prefix/$package_dir/fibreflow/__init__.py" > /dev/null
cd "$work"
PYTHONPATH="$work/prefix/$package_dir" "$python" - "$source" <<'PY'
import sys
from pathlib import Path

import fibreflow

assert Path(fibreflow.__file__).resolve().is_relative_to(Path.cwd().resolve() / "prefix"), fibreflow.__file__
result = fibreflow.run(Path(sys.argv[1]) / "examples" / "slot" / "kraft_straight.toml")
assert result.summary["status"] == "completed", result.summary["status"]
print(f"installed.sh: fibreflow {fibreflow.__version__} from the prefix ran a case:",
      result.report["contact_outcome"])
PY
