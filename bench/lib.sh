# Sourced by the benchmark scripts (which set $root to the repository).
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

# reference_lammps LMP PACKAGE...: prints the LAMMPS to compare with: LMP if given, else the
# anchor's current upstream build (../shared/anchors/lammps/build.sh, built once, about 10
# minutes on two cores); exits with the reason if there is none, it is not an executable,
# or it lacks one of the PACKAGEs.
reference_lammps() {
  local lmp="$1" anchor="$root/../shared/anchors/lammps/build.sh" packages pkg
  shift
  if [ -z "$lmp" ]; then
    if [ ! -f "$anchor" ]; then
      echo "no reference LAMMPS: pass --lammps LMP (packages $*), or keep the anchor sources at $anchor" >&2
      exit 1
    fi
    echo "# the reference LAMMPS (built once; about 10 minutes on two cores) ..." >&2
    lmp="$(bash "$anchor" | tail -1)"
  fi
  [ -x "$lmp" ] || { echo "--lammps $lmp: not an executable" >&2; exit 1; }
  packages="$("$lmp" -h | sed -n '/^Installed packages:/,/^List of individual style options/p')"
  for pkg in "$@"; do
    [[ "$packages" == *"$pkg"* ]] || { echo "--lammps $lmp: built without the $pkg package" >&2; exit 1; }
  done
  echo "$lmp"
}

# mpi_launch VAR N: sets the array VAR to the command that starts N MPI ranks unbound
# (allowed as root, as on the project's machines).
mpi_launch() {
  local -n launch_ref="$1"
  launch_ref=(mpirun -np "$2" --bind-to none)
  if [ "$(id -u)" -eq 0 ]; then launch_ref=(mpirun --allow-run-as-root -np "$2" --bind-to none); fi
}
