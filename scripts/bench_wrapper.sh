# The common part of the benchmark wrappers (bench_ooc.sh, bench_quality.sh,
# bench_scaling.sh), sourced with the wrapper's arguments after it sets
# `root` (the checkout), `bench` (its script in bench/) and `small_args` (what
# --small stands for). --help prints the wrapper's header comment and the
# benchmark's options; the project is built first unless --no-build; then the
# benchmark runs with the programs in $TESSERA_BUILD_DIR (default build/).
build=${TESSERA_BUILD_DIR:-$root/build}
# Debian's interpreter, where python3-matplotlib is installed, when there is one.
python=python3
[[ -x /usr/bin/python3 ]] && python=/usr/bin/python3

args=()
build_first=1
for a in "$@"; do
  case $a in
    --small) args+=("${small_args[@]}") ;;
    -h|--help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[1]}" | sed '$d; s/^# \{0,1\}//'
               exec "$python" "$root/bench/$bench" --help ;;
    --no-build) build_first=0 ;;
    *) args+=("$a") ;;
  esac
done
((build_first)) && "$root/scripts/build.sh" >/dev/null
exec "$python" "$root/bench/$bench" --build-dir "$build" "${args[@]}"
