# Shared harness of the tests/cli_*.sh scripts (source it after `set -u`).
# Arguments of the script: PATH/TO/dynacc [SOURCE_DIR]. Sets bin, src, tmp (a
# temporary directory removed on exit) and DYNACC_CACHE_DIR inside it, so a
# test never reads or writes the user's sensitivity cache.
bin=$1; src=${2:-}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
export DYNACC_CACHE_DIR="$tmp/cache"
fails=0; passes=0

check() { # check NAME CONDITION...: counts a pass or prints FAIL (the condition's stdout is not shown)
  local name=$1; shift
  if "$@" >/dev/null; then passes=$((passes+1)); else echo "FAIL: $name"; fails=$((fails+1)); fi
}
jqok() { jq -e "$@" >/dev/null; }
expect_exit() { # expect_exit CODE CMD...: stdout in $tmp/out, stderr in $tmp/err
  local want=$1; shift
  "$@" >"$tmp/out" 2>"$tmp/err"; local got=$?
  [ "$got" -eq "$want" ] || { echo "  exit $got, expected $want: $*" >&2; cat "$tmp/err" >&2; return 1; }
}
finish() { # the summary line and the script's exit status
  echo "$passes passed, $fails failed"
  [ "$fails" -eq 0 ]
}
