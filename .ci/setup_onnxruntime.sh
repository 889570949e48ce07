#!/usr/bin/env bash
# Provide ONNX Runtime for the C++ build under third_party/onnxruntime/{include,lib}.
#
# Order: (1) a system ONNX Runtime (pkg-config libonnxruntime, or headers in /usr/include) is used
# as is, and nothing is written; (2) otherwise the C/C++ headers come from Debian trixie's
# libonnxruntime-dev .deb (downloaded with apt-get through a temporary source list built from the
# mirror this machine's apt already uses; extracted with dpkg -x, nothing from trixie is installed)
# and the shared library from the onnxruntime wheel installed in the project venv (the same
# version the Python side uses).
# Usage: setup_onnxruntime.sh PREFIX VENV_PYTHON
set -euo pipefail
prefix=${1:?prefix}
py=${2:?venv python}

if pkg-config --exists libonnxruntime 2>/dev/null || [ -f /usr/include/onnxruntime/onnxruntime_cxx_api.h ]; then
  echo "onnxruntime: using the system installation"
  exit 0
fi
if [ -f "$prefix/include/onnxruntime_cxx_api.h" ] && ls "$prefix"/lib/libonnxruntime.so* >/dev/null 2>&1; then
  exit 0
fi

# Mirror of the configured Debian archive (deb822 sources first, then one-line sources).
mirror=$(grep -hE '^URIs:' /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '{print $2}' | grep -v security | head -n1 || true)
if [ -z "$mirror" ]; then
  mirror=$(grep -hE '^deb ' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null | awk '{print $2}' | grep -v security | head -n1 || true)
fi
[ -n "$mirror" ] || { echo "onnxruntime: no Debian mirror found in the apt configuration" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/lists/partial" "$work/cache/archives/partial"
echo "deb $mirror trixie main" > "$work/trixie.list"
aptopts=(-o Dir::Etc::sourcelist="$work/trixie.list" -o Dir::Etc::sourceparts=- \
         -o Dir::State::Lists="$work/lists" -o Dir::Cache="$work/cache" -o APT::Get::List-Cleanup=0 -o APT::Sandbox::User=root)
apt-get "${aptopts[@]}" update -qq
( cd "$work" && apt-get "${aptopts[@]}" download libonnxruntime-dev >/dev/null )
deb=$(ls "$work"/libonnxruntime-dev_*.deb)
dpkg -x "$deb" "$work/x"
hdr=$(dirname "$(find "$work/x" -name onnxruntime_cxx_api.h | head -n1)")
[ -n "$hdr" ] || { echo "onnxruntime: headers not found in $deb" >&2; exit 1; }

so=$("$py" - <<'PY'
import glob, os, onnxruntime
d = os.path.join(os.path.dirname(onnxruntime.__file__), "capi")
libs = sorted(glob.glob(os.path.join(d, "libonnxruntime.so.*")))
print(libs[0] if libs else "")
PY
)
[ -n "$so" ] || { echo "onnxruntime: the onnxruntime wheel has no libonnxruntime.so" >&2; exit 1; }

rm -rf "$prefix"
mkdir -p "$prefix/include" "$prefix/lib"
cp "$hdr"/*.h "$prefix/include/"
cp "$so" "$prefix/lib/"
base=$(basename "$so")
ln -sf "$base" "$prefix/lib/libonnxruntime.so.1"
ln -sf "$base" "$prefix/lib/libonnxruntime.so"
hv=$(basename "$deb" | sed -E 's/libonnxruntime-dev_([^_]+)_.*/\1/')
echo "headers $hv (Debian trixie libonnxruntime-dev), library $base (PyPI onnxruntime wheel)" > "$prefix/VERSION"
echo "onnxruntime: $(cat "$prefix/VERSION")"
