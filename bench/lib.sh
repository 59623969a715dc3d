# Sourced by the benchmark scripts.
# build_target BUILD_DIR TARGET: configures BUILD_DIR (Release, tests off) if it has no
# build yet and builds TARGET; on failure prints the build log and exits.
build_target() {
  local build="$1" target="$2"
  if [ ! -f "$build/build.ninja" ]; then
    cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCHUTE_BUILD_TESTS=OFF >/dev/null
  fi
  if ! ninja -C "$build" -j2 "$target" >"$build/$target-build.log" 2>&1; then
    cat "$build/$target-build.log" >&2
    exit 1
  fi
}

# parse_options "USAGE" NAME... -- "$@": each "--NAME VALUE" of the arguments after "--" sets
# the shell variable NAME to VALUE (NAME among those listed); anything else prints
# "usage: SCRIPT USAGE" and exits 2. An underscore in NAME is a dash in the option (--flow-kn).
parse_options() {
  local usage="$1" names=() name ok
  shift
  while [ "$1" != "--" ]; do names+=("$1"); shift; done
  shift
  while [ $# -gt 0 ]; do
    ok=0
    for name in "${names[@]}"; do
      if [ "$1" = "--${name//_/-}" ] && [ $# -ge 2 ]; then printf -v "$name" '%s' "$2"; ok=1; fi
    done
    if [ "$ok" = 0 ]; then echo "usage: $0 $usage" >&2; exit 2; fi
    shift 2
  done
}
