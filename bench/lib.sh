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
