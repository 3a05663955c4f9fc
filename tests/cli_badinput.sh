#!/usr/bin/env bash
# Bad input, tried systematically (issue 6): case files, base: chains, --set,
# command-line options, numeric edge cases. Every row runs one command and
# asserts its exit code (docs/cli.md), a regex on stderr (the file and line
# or field, and the allowed range where there is one), and that the output
# files it names do not exist afterwards (nor any temporary file beside
# them). The measurement, machine-data and table readers are in
# cli_badinput_meas.sh, which sources this file for the harness.
# usage: cli_badinput.sh PATH/TO/dynacc SOURCE_DIR
set -u
bin=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
export DYNACC_CACHE_DIR="$tmp/cache"
fails=0; passes=0; rows=0

# row DESCRIPTION EXIT REGEX "FILES THAT MUST NOT EXIST" CMD...
# (files relative to $tmp; REGEX is an extended regex matched against stderr,
# "" = stderr must be empty)
row() {
  local desc=$1 want=$2 re=$3 nofiles=$4; shift 4
  rows=$((rows+1))
  local t0=$SECONDS f
  for f in $nofiles; do rm -f "$tmp/$f"; done
  timeout 60 "$@" >"$tmp/out" 2>"$tmp/err"; local got=$?
  local bad=""
  [ "$got" -eq "$want" ] || bad="exit $got, expected $want"
  if [ -z "$re" ]; then [ -s "$tmp/err" ] && bad="$bad${bad:+; }stderr not empty"
  else grep -Eq -- "$re" "$tmp/err" || bad="$bad${bad:+; }stderr does not match /$re/"; fi
  grep -Eiq -- '(^|[^a-z])(nan|inf)([^a-z]|$)' "$tmp/out" && bad="$bad${bad:+; }NaN/Inf in the output"
  for f in $nofiles; do
    [ -e "$tmp/$f" ] && bad="$bad${bad:+; }$f left behind"
    compgen -G "$tmp/$f.tmp.*" >/dev/null && bad="$bad${bad:+; }temporary file of $f left behind"
  done
  [ $((SECONDS - t0)) -le 30 ] || bad="$bad${bad:+; }took $((SECONDS - t0)) s"
  if [ -z "$bad" ]; then passes=$((passes+1)); else
    fails=$((fails+1)); echo "FAIL: $desc: $bad"; echo "  command: $*"; sed 's/^/  stderr: /' "$tmp/err" | head -5
  fi
}
summary() {
  echo "$rows rows: $passes passed, $fails failed"
  [ "$fails" -eq 0 ]
}
[ "${BADINPUT_LIB_ONLY:-0}" = 1 ] && return 0

D=$tmp   # short name for the rows
# a case file that overrides the default: case_with KEY... (YAML lines under the given group)
case_file() { # case_file NAME TEXT
  printf '%s' "$2" > "$tmp/$1"
}
axis_case() { # axis_case NAME AXIS PARAM VALUE
  case_file "$1" "base: default.yaml
axes:
  $2:
    $3: $4
"
}

# ---- case files: empty, truncated, binary, syntax ------------------------------------
: > "$D/empty.yaml"
printf '# only a comment\n\n' > "$D/comment.yaml"
# cut inside s_piece: in the middle of the key points_per_surface
cut=$(grep -bo 'points_per_surface' "$src/cases/default.yaml" | head -1 | cut -d: -f1)
head -c $((cut + 10)) "$src/cases/default.yaml" > "$D/trunc.yaml"
head -c 3000 /dev/urandom > "$D/binary.yaml"
printf 'name: x\0\nbase: default.yaml\n' > "$D/nul.yaml"
printf 'base: default.yaml\nprocess:\n  feed_mm_min: [1, 2\n' > "$D/syntax.yaml"
printf 'base: default.yaml\n---\nname: second\n' > "$D/twodocs.yaml"
printf 'name: %s\n' "$(printf '[%.0s' $(seq 1 5000))" > "$D/deep.yaml"
{ echo "name: many keys"; echo "process:"; for i in $(seq 1 20000); do echo "  k$i: 1"; done; } > "$D/keys.yaml"
head -c 2000000 /dev/zero | tr '\0' '#' > "$D/huge.yaml"
row "empty case file"          3 'empty\.yaml: empty file' "" "$bin" case "$D/empty.yaml"
row "comment-only case file"   3 'comment\.yaml: empty file' "" "$bin" case "$D/comment.yaml"
row "truncated case file"      3 'trunc\.yaml:[0-9]+: YAML syntax error' "" "$bin" case "$D/trunc.yaml"
row "binary case file"         3 'binary\.yaml(:[0-9]+)?: (YAML error|a NUL byte)' "" "$bin" case "$D/binary.yaml"
row "NUL byte in a case file"  3 'nul\.yaml:1: a NUL byte at column 8' "" "$bin" case "$D/nul.yaml"
row "YAML syntax error"        3 'syntax\.yaml:[34]: YAML syntax error' "" "$bin" case "$D/syntax.yaml"
row "two YAML documents"       3 'twodocs\.yaml:3: a second YAML document' "" "$bin" case "$D/twodocs.yaml"
row "deep [ nesting, no hang"  3 "deep\.yaml:1: '\[' or '\{' nested deeper than 32 levels" "" "$bin" case "$D/deep.yaml"
row "20000 keys, no hang"      3 'keys\.yaml:3: process\.k1: unknown parameter \(allowed feed_mm_min' "" "$bin" case "$D/keys.yaml"
row "2 MB case file"           3 'huge\.yaml: too large for a case file \(allowed at most 1 MiB\)' "" "$bin" case "$D/huge.yaml"
row "case file is /dev/zero"   3 '/dev/zero: too large for a case file' "" "$bin" case /dev/zero
row "case file is a directory" 4 'cannot read the case file: it is a directory' "" "$bin" case "$D"
row "absent case file"         4 'nothere\.yaml: no such case file or embedded case' "" "$bin" case "$D/nothere.yaml"

# ---- case files: keys and values -----------------------------------------------------
case_file unknown_top.yaml $'base: default.yaml\nprocss:\n  feed_mm_min: 600\n'
case_file unknown_par.yaml $'base: default.yaml\nprocess:\n  feed_mm_mni: 600\n'
case_file unknown_axis.yaml $'base: default.yaml\naxes:\n  W:\n    kv: 2\n'
case_file dup.yaml $'base: default.yaml\naxes:\n  X:\n    kv: 2\n    kvp: 1\n    kv: 3\n'
case_file quoted.yaml $'base: default.yaml\nprocess:\n  feed_mm_min: "600"\n'
case_file list.yaml $'base: default.yaml\nprocess:\n  feed_mm_min: [600]\n'
case_file scalar_group.yaml $'base: default.yaml\nprocess: 600\n'
case_file enum.yaml $'base: default.yaml\naxes:\n  B:\n    position_encoder: scale\n'
case_file rotary_only.yaml $'base: default.yaml\naxes:\n  A:\n    screw_lead_mm: 10\n'
case_file frac.yaml $'base: default.yaml\ncone:\n  points: 72.5\n'
case_file longname.yaml "name: $(printf 'x%.0s' $(seq 1 200))
base: default.yaml
"
case_file noname.yaml $'kinematics:\n  tool_length_mm: 120\n'
row "unknown top-level key"    3 "unknown_top\.yaml:2: procss: unknown key \(did you mean 'process'\?\)" "" "$bin" case "$D/unknown_top.yaml"
row "unknown parameter"        3 "unknown_par\.yaml:3: process\.feed_mm_mni: unknown parameter \(did you mean 'feed_mm_min'\?\)" "" "$bin" case "$D/unknown_par.yaml"
row "unknown axis"             3 'unknown_axis\.yaml:3: axes\.W: unknown axis' "" "$bin" case "$D/unknown_axis.yaml"
row "duplicated key"           3 'dup\.yaml:6: axes\.X\.kv: duplicate key \(first given at line 4\)' "" "$bin" case "$D/dup.yaml"
row "quoted number"            3 'quoted\.yaml:3: process\.feed_mm_min: expected a number, found quoted text "600" \(allowed 1 \.\. 60000 mm/min\)' "" "$bin" case "$D/quoted.yaml"
row "list instead of a number" 3 'list\.yaml:3: process\.feed_mm_min: expected a number, found a list \(allowed 1 \.\. 60000' "" "$bin" case "$D/list.yaml"
row "group given a value"      3 'scalar_group\.yaml:2: process: expected a mapping' "" "$bin" case "$D/scalar_group.yaml"
row "bad enum name"            3 "enum\.yaml:4: axes\.B\.position_encoder: 'scale' is not a valid name \(allowed load, motor\)" "" "$bin" case "$D/enum.yaml"
row "linear parameter on A"    3 'rotary_only\.yaml:4: axes\.A\.screw_lead_mm: not a parameter of a rotary axis' "" "$bin" case "$D/rotary_only.yaml"
row "fraction for a count"     3 "frac\.yaml:3: cone\.points: '72\.5' is not a whole number \(allowed 8 \.\. 100000\)" "" "$bin" case "$D/frac.yaml"
row "name too long"            3 'longname\.yaml:1: name: 200 characters is too long \(allowed at most 127\)' "" "$bin" case "$D/longname.yaml"
# a newline in the name would end the comment line of a tune listing and start a live MD line
printf 'name: "M1\\n$MA_POSCTRL_GAIN[0,AX1]=99"\nbase: default.yaml\n' > "$D/ctlname.yaml"
row "control character in name" 3 'ctlname\.yaml:1: name: a control character \(byte 3\) in the name' "" "$bin" case "$D/ctlname.yaml"
row "required name missing"    3 'noname\.yaml: name: missing \(required' "" "$bin" case "$D/noname.yaml"

# non-numeric, NaN/Inf, zero and negative physical values in a case file
while IFS='|' read -r ax par val re; do
  axis_case "v_${ax}_${par}.yaml" "$ax" "$par" "$val"
  row "case $ax.$par: $val" 3 "v_${ax}_${par}\.yaml:4: axes\.$ax\.$par: $re" "" "$bin" case "$D/v_${ax}_${par}.yaml"
done <<'EOT'
X|kv|abc|'abc' is not a number \(allowed 0\.05 \.\. 50 \(m/min\)/mm\)
Y|kv|.nan|'\.nan' is not a finite number \(allowed 0\.05 \.\. 50
Z|kv|-.inf|'-\.inf' is not a finite number
X|kvp|1e999|'1e999' is not a finite number \(allowed 1e-06 \.\. 10000 N m s/rad\)
X|load_mass|0|0 is out of range \(allowed 0\.01 \.\. 100000 kg\)
A|load_mass|-30|-30 is out of range \(allowed 0\.0001 \.\. 100000 kg m\^2\)
Y|motor_inertia|0|0 is out of range \(allowed 1e-07 \.\. 100 kg m\^2\)
B|worm_inertia|-1|-1 is out of range \(allowed 1e-07 \.\. 100 kg m\^2\)
Z|axial_stiffness|0|0 is out of range \(allowed 1 \.\. 10000 N/um\)
A|mesh_stiffness|-5|-5 is out of range \(allowed 1 \.\. 1e\+10 N m/rad\)
X|kv|0|0 is out of range \(allowed 0\.05 \.\. 50 \(m/min\)/mm\)
Y|kv|-2|-2 is out of range
X|ti_ms|0|0 is out of range \(allowed 0\.1 \.\. 10000 ms\)
X|accel|0|0 is out of range \(allowed 0\.001 \.\. 100 m/s\^2\)
A|jerk|-1|-1 is out of range \(allowed 0\.01 \.\. 10000 rev/s\^3\)
B|vmax|0|0 is out of range \(allowed 0\.001 \.\. 1000 rev/min\)
X|torque_max|0|0 is out of range \(allowed 0\.01 \.\. 100000 N m\)
X|backlash|-0.01|-0\.01 is out of range \(allowed 0 \.\. 10 mm\)
X|backlash|2.5mm|'2\.5mm' is not a number
EOT
case_file cycle0.yaml $'base: default.yaml\ncontroller:\n  posctrl_cycle_ms: 0\n'
row "zero controller cycle"    3 'cycle0\.yaml:3: controller\.posctrl_cycle_ms: 0 is out of range \(allowed 0\.0625 \.\. 20 ms\)' "" "$bin" case "$D/cycle0.yaml"
case_file cycle3.yaml $'base: default.yaml\ncontroller:\n  posctrl_cycle_ms: 0.3\n'
row "cycles not multiples"     3 'cycle3\.yaml: controller\.posctrl_cycle_ms: 0\.3 ms must be a whole multiple of the speed-control cycle controller\.speedctrl_cycle_us = 125 us' "" "$bin" case "$D/cycle3.yaml"
case_file travel.yaml $'base: default.yaml\naxes:\n  Y:\n    travel_min: 100\n    travel_max: 50\n'
row "travel_min above travel_max" 3 'travel\.yaml: axes\.Y\.travel_min: 100 mm must be below axes\.Y\.travel_max = 50 mm' "" "$bin" case "$D/travel.yaml"
case_file bigbl.yaml $'base: default.yaml\naxes:\n  A:\n    travel_min: -2\n    travel_max: 2\n    backlash: 5\n'
row "backlash larger than travel" 3 'bigbl\.yaml: axes\.A\.backlash: 5 deg is not below the axis travel \(allowed 0 \.\. below 4 deg\)' "" "$bin" case "$D/bigbl.yaml"

# ---- base: inheritance ----------------------------------------------------------------
case_file cyc_a.yaml $'base: cyc_b.yaml\n'
case_file cyc_b.yaml $'base: cyc_a.yaml\n'
case_file self.yaml $'base: self.yaml\n'
case_file nobase.yaml $'base: nothere.yaml\n'
case_file listbase.yaml $'base: [default.yaml]\n'
case_file badbase.yaml $'base: empty.yaml\n'
axis_case childbase.yaml X kv abc
case_file child.yaml $'base: childbase.yaml\nname: child\n'
row "base: cycle"              3 'cyc_b\.yaml:1: base: inheritance cycle: .*cyc_a\.yaml -> .*cyc_b\.yaml -> .*cyc_a\.yaml' "" "$bin" case "$D/cyc_a.yaml"
row "base: names itself"       3 'self\.yaml:1: base: inheritance cycle' "" "$bin" case "$D/self.yaml"
row "base: absent"             4 "nobase\.yaml:1: base: no such case file or embedded case 'nothere\.yaml' \(embedded: .*default\.yaml" "" "$bin" case "$D/nobase.yaml"
row "base: a list"             3 'listbase\.yaml:1: base: expected the name of a case file, found a list' "" "$bin" case "$D/listbase.yaml"
row "base: an empty file"      3 'empty\.yaml: empty file' "" "$bin" case "$D/badbase.yaml"
row "error inside the base"    3 "childbase\.yaml:4: axes\.X\.kv: 'abc' is not a number" "" "$bin" case "$D/child.yaml"

# ---- --set ------------------------------------------------------------------------------
while IFS='|' read -r set code re; do
  row "--set $set" "$code" "$re" "" "$bin" case --set "$set"
done <<'EOT'
X.kv=abc|3|--set X\.kv=abc: 'abc' is not a number \(allowed 0\.05 \.\. 50 \(m/min\)/mm\)
X.kv=nan|3|--set X\.kv=nan: 'nan' is not a finite number \(allowed 0\.05 \.\. 50
X.kv=-inf|3|--set X\.kv=-inf: '-inf' is not a finite number
X.kv=|3|--set X\.kv=: no value given \(allowed 0\.05 \.\. 50
X.kv=0|3|--set X\.kv=0: 0 is out of range \(allowed 0\.05 \.\. 50 \(m/min\)/mm\)
X.kv*=0|3|--set X\.kv\*=0: 0 is out of range \(allowed 0\.05 \.\. 50
X.kv*=nan|3|--set X\.kv\*=nan: 'nan' is not a finite number
X.kv*=-1|3|--set X\.kv\*=-1: -2\.5 is out of range
X.kvv=1|3|--set X\.kvv=1: unknown parameter 'kvv' \(did you mean 'kv'\?\)
X.foo=1|3|--set X\.foo=1: unknown parameter 'foo' \(allowed travel_min, travel_max, vmax
process.foo=1|3|--set process\.foo=1: unknown parameter 'foo' \(allowed feed_mm_min, spindle_rpm, cutter_diameter_mm, flute_length_mm, radial_depth_mm, teeth, helix_deg, stickout_mm, bend_factor, tool_modulus_gpa, spindle_k_n_um, spindle_krot_nm_mrad, ktc_n_mm2, krc_n_mm2, kac_n_mm2, kte_n_mm, kre_n_mm, kae_n_mm\)
Q.kv=1|3|--set Q\.kv=1: unknown axis or group 'Q'
x.kv=1|3|--set x\.kv=1: unknown axis or group 'x' \(did you mean 'X'\?\)
X.kv|3|--set X\.kv: expected AXIS\.PARAM=VALUE
kv=2|3|--set kv=2: expected AXIS\.PARAM=VALUE
=2|3|--set =2: expected AXIS\.PARAM=VALUE
A.screw_lead_mm=10|3|--set A\.screw_lead_mm=10: not a parameter of a rotary axis
X.load_mass=0|3|--set X\.load_mass=0: 0 is out of range \(allowed 0\.01 \.\. 100000 kg\)
A.load_mass=-1|3|--set A\.load_mass=-1: -1 is out of range \(allowed 0\.0001 \.\. 100000 kg m\^2\)
X.motor_inertia=0|3|--set X\.motor_inertia=0: 0 is out of range \(allowed 1e-07
Y.axial_stiffness=-1|3|--set Y\.axial_stiffness=-1: -1 is out of range \(allowed 1 \.\. 10000 N/um\)
B.gear_stiffness=0|3|--set B\.gear_stiffness=0: 0 is out of range \(allowed 1 \.\. 1e\+09 N m/rad\)
X.kvp=0|3|--set X\.kvp=0: 0 is out of range \(allowed 1e-06 \.\. 10000 N m s/rad\)
controller.posctrl_cycle_ms=0|3|--set controller\.posctrl_cycle_ms=0: 0 is out of range \(allowed 0\.0625 \.\. 20 ms\)
controller.ipo_cycle_ms=1.5|3|--set controller\.ipo_cycle_ms=1\.5: controller\.ipo_cycle_ms: 1\.5 ms must be a whole multiple of the position-control cycle
controller.speedctrl_cycle_us=4000|3|--set controller\.speedctrl_cycle_us=4000: controller\.speedctrl_cycle_us: 4000 us is longer than the position-control cycle \(allowed at most controller\.posctrl_cycle_ms = 1 ms\)
X.travel_max=-600|3|--set X\.travel_max=-600: axes\.X\.travel_min: -500 mm must be below axes\.X\.travel_max = -600 mm
X.backlash=20|3|--set X\.backlash=20: 20 is out of range \(allowed 0 \.\. 10 mm\)
circle.plane=xz|3|--set circle\.plane=xz: 'xz' is not a valid name \(allowed xy, yz, zx\)
circle.plane*=2|3|--set circle\.plane\*=2: '\*=' needs a numeric parameter
cone.points*=1.3|3|--set cone\.points\*=1\.3: 93\.6 is not a whole number
process.feed_mm_min=0|3|--set process\.feed_mm_min=0: 0 is out of range \(allowed 1 \.\. 60000 mm/min\)
s_piece.points_per_surface=10|3|--set s_piece\.points_per_surface=10: 10 is out of range \(allowed 42 \.\. 1000\)
EOT
row "backlash above travel via --set" 3 '--set A\.travel_max=-109\.5: axes\.A\.backlash: 0\.6 deg is not below the axis travel \(allowed 0 \.\. below 0\.5 deg\)' "" \
  "$bin" case --set A.backlash=0.6 --set A.travel_max=-109.5
row "--set without a value"    2 "option '--set' needs a value" "" "$bin" case --set
row "--set on a bad base too"  3 'v_X_kv\.yaml:4: axes\.X\.kv' "" "$bin" case "$D/v_X_kv.yaml" --set X.kv=2

# ---- options of the commands --------------------------------------------------------
O="$D/o.csv" T="$D/t.csv" P="$D/p.png"
while IFS='|' read -r code re args; do
  # shellcheck disable=SC2086
  row "simulate $args" "$code" "$re" "o.csv t.csv p.png" "$bin" simulate --ideal --out "$O" --trace "$T" --png "$P" $args
done <<'EOT'
2|unknown option '--feed-mm-min'|--feed-mm-min -5
3|--feed -5: process\.feed_mm_min: -5 is out of range \(allowed 1 \.\. 60000 mm/min\)|--feed -5
3|--feed 0: process\.feed_mm_min: 0 is out of range \(allowed 1 \.\. 60000 mm/min\)|--feed 0
3|--feed abc: process\.feed_mm_min: 'abc' is not a number \(allowed 1 \.\. 60000 mm/min\)|--feed abc
2|--noise-um: 'nan' is not a number|--noise-um nan
2|--noise-um: -1 is out of range \(allowed 0 \.\. 1000\)|--noise-um -1
2|--seed: 'abc' is not a whole number \(allowed 0 \.\. 4294967295\)|--seed abc
2|--seed: '-1' is not a whole number \(allowed 0 \.\. 4294967295\)|--seed -1
2|--seed: '1\.5' is not a whole number|--seed 1.5
2|--seed: '99999999999' is not a whole number|--seed 99999999999
2|--seed sets the seed of the measurement noise: give --noise-um S with it|--seed 4
2|--piece: 'sphere' is not a test piece \(allowed s, cone, circle\)|--piece sphere
3|--radius 0: circle\.radius_mm: 0 is out of range \(allowed 1 \.\. 1000 mm\)|--piece circle --radius 0
3|--plane xz: circle\.plane: 'xz' is not a valid name \(allowed xy, yz, zx\)|--piece circle --plane xz
3|--direction up: circle\.direction: 'up' is not a valid name \(allowed ccw, cw\)|--piece circle --direction up
2|unexpected argument 'extra'|default.yaml extra
EOT
row "simulate --noise-um without value" 2 "option '--noise-um' needs a value" "o.csv" "$bin" simulate --ideal --out "$O" --noise-um
row "simulate --out and --trace the same" 2 "--out and --trace name the same file" "o.csv" "$bin" simulate --ideal --out "$O" --trace "$O"
row "simulate --png into a missing directory" 4 'nodir/p\.png: cannot write' "o.csv t.csv" "$bin" simulate --ideal --out "$O" --trace "$T" --png "$D/nodir/p.png"
row "simulate --out into a missing directory" 4 'nodir/o\.csv: cannot write' "t.csv p.png" "$bin" simulate --ideal --out "$D/nodir/o.csv" --trace "$T" --png "$P"
row "simulate --feed 7 times (no overflow)" 0 "" "" "$bin" simulate --ideal --feed 1 --feed 2 --feed 3 --feed 4 --feed 5 --feed 6 --feed 800
row "simulate --feed too long" 2 '--feed: the value is too long' "" "$bin" simulate --feed "$(printf '6%.0s' $(seq 1 120))"
row "post --step-mm 0"        2 '--step-mm: 0 is out of range \(allowed 0\.001 \.\. 100\)' "o.csv" "$bin" post --step-mm 0 --out "$O"
row "post --step-mm nan"      2 "--step-mm: 'nan' is not a number" "o.csv" "$bin" post --step-mm nan --out "$O"
row "post --out missing value" 2 "option '--out' needs a value" "" "$bin" post --out
row "post --format nc"        2 "--format 'nc' is not a format \(allowed csv, mpf\)" "o.mpf" "$bin" post --format nc --out "$D/o.mpf"
row "post --tol-mm 0"         2 '--tol-mm: 0 is out of range \(allowed 0\.0001 \.\. 1\)' "o.mpf" "$bin" post --format mpf --tol-mm 0 --out "$D/o.mpf"
row "post --otol-deg abc"     2 "--otol-deg: 'abc' is not a number" "o.mpf" "$bin" post --format mpf --otol-deg abc --out "$D/o.mpf"
row "post --clearance-mm 0"   2 '--clearance-mm: 0 is out of range \(allowed 0\.1 \.\. 1000\)' "o.mpf" "$bin" post --format mpf --clearance-mm 0 --out "$D/o.mpf"
row "post --traori without --format mpf" 2 'are options of --format mpf' "o.csv" "$bin" post --traori --out "$O"
row "points --out nowhere"    4 'nodir/o\.csv: cannot write' "" "$bin" points --out "$D/nodir/o.csv"
row "points --step-mm without --optimal" 2 'need --optimal' "o.csv" "$bin" points --step-mm 5 --out "$O"
row "points --threads 1.5"    2 '--threads: 1\.5 is not a whole number \(allowed 1 \.\. 256\)' "o.csv" "$bin" points --optimal --threads 1.5 --out "$O"
row "points --piece missing value" 2 "option '--piece' needs a value" "" "$bin" points --piece
row "points cone.points below range" 3 '--set cone\.points=7: 7 is out of range \(allowed 8 \.\. 100000\)' "o.csv" "$bin" points --piece cone --set cone.points=7 --out "$O"
row "sensitivity --kv-change 0" 2 '--kv-change: 0 % is no change \(allowed -90 \.\. 900 %, not 0\)' "" "$bin" sensitivity --kv-change 0
row "sensitivity --kv-change abc" 2 "--kv-change: 'abc' is not a number" "" "$bin" sensitivity --kv-change abc%
row "sensitivity --accel-change -95%" 2 '--accel-change: -95 is out of range \(allowed -90 \.\. 900\)' "" "$bin" sensitivity --accel-change -95%
row "sensitivity --threads 0"  2 '--threads: 0 is out of range \(allowed 1 \.\. 256\)' "" "$bin" sensitivity --threads 0
row "sensitivity --threads 2.5" 2 '--threads: 2\.5 is not a whole number' "" "$bin" sensitivity --threads 2.5
row "sensitivity --backlash-mm -1" 2 '--backlash-mm: -1 is out of range \(allowed 0\.0001 \.\. 1\)' "" "$bin" sensitivity --backlash-mm -1
row "sensitivity --piece circle" 2 '--piece: circle has no zones \(allowed s, cone\)' "" "$bin" sensitivity --piece circle
row "sensitivity --out missing value" 2 "option '--out' needs a value" "" "$bin" sensitivity --out
row "case --json extra argument" 2 "unexpected argument 'b'" "" "$bin" case a b
row "unknown command"          2 "unknown command 'frobnicate'" "" "$bin" frobnicate
row "help of an unknown command" 2 "unknown command 'nope'" "" "$bin" help nope

# ---- simulate --program: bad part programs (docs/part-program.md, "Simulating a program") ----
"$bin" post --format mpf --out "$D/s.mpf" 2>/dev/null
"$bin" post --format mpf --piece cone --out "$D/cone.mpf" 2>/dev/null
"$bin" post --format mpf --traori --out "$D/tr.mpf" 2>/dev/null
# line 59 is N500, a cutting block of pass 1
sed 's/^N500 G1 /N500 G2 /' "$D/s.mpf" > "$D/g2.mpf"
sed -E 's/^N500 G1 X[-0-9.]+/N500 G1 X9999/' "$D/s.mpf" > "$D/travel.mpf"
sed -E 's/^(N500 G1 .*) F[0-9.]+$/\1 F0/' "$D/s.mpf" > "$D/f0.mpf"
awk '/^N500 G1 /{ for (i = 1; i <= NF; i++) if ($i ~ /^X/) $i = sprintf("X%.4f", substr($i, 2) + 1) } 1' \
  "$D/s.mpf" > "$D/off.mpf"   # X 1 mm off
SP=(simulate --ideal --out "$O" --trace "$T" --png "$P")
row "simulate --program: no such file" 4 'nofile\.mpf: cannot read the part program' "o.csv t.csv p.png" \
  "$bin" "${SP[@]}" --program "$D/nofile.mpf"
row "simulate --program: unknown word" 3 'g2\.mpf:59: G2: not in the subset' "o.csv t.csv p.png" \
  "$bin" "${SP[@]}" --program "$D/g2.mpf"
row "simulate --program: beyond travel" 3 'travel\.mpf:59: X9999: axis X = 9999\.0000 mm is beyond its travel \(allowed' \
  "o.csv t.csv p.png" "$bin" "${SP[@]}" --program "$D/travel.mpf"
row "simulate --program: feed zero" 3 'f0\.mpf:59: F0: the feed must be positive' "o.csv t.csv p.png" \
  "$bin" "${SP[@]}" --program "$D/f0.mpf"
row "simulate --program: a block off the path" 3 'off\.mpf:59: N500: the tool tip is [0-9.]+ mm from the piece.s pass 1 \(allowed 0\.05 mm\): this program does not cut this piece' \
  "o.csv t.csv p.png" "$bin" "${SP[@]}" --program "$D/off.mpf"
row "simulate --program: the cone's program on the S piece" 3 'cone\.mpf:[0-9]+: N[0-9]+: the tool tip is [0-9.]+ mm from the piece.s pass 1 \(allowed 0\.05 mm\): this program does not cut this piece' \
  "o.csv t.csv p.png" "$bin" "${SP[@]}" --program "$D/cone.mpf"
sed -E 's/^(N500 G1 .*) A3=[-0-9.]+ B3=[-0-9.]+ C3=[-0-9.]+/\1 A3=0 B3=1 C3=0/' "$D/tr.mpf" > "$D/orient.mpf"
row "simulate --program: TRAORI, an orientation out of reach" 3 'orient\.mpf:[0-9]+: A3/B3/C3: the machine cannot reach this pose' \
  "o.csv t.csv p.png" "$bin" "${SP[@]}" --program "$D/orient.mpf"
row "simulate --program --piece circle" 2 '--program: the circle is a circular interpolation' "o.csv t.csv p.png" \
  "$bin" "${SP[@]}" --program "$D/s.mpf" --piece circle
row "simulate --program --feed" 2 "--feed: with --program the program's F words set the feed" "o.csv t.csv p.png" \
  "$bin" "${SP[@]}" --program "$D/s.mpf" --feed 600
row "simulate --program with planning smooth" 2 '--program: program\.planning is smooth' "o.csv t.csv p.png" \
  "$bin" "${SP[@]}" --program "$D/s.mpf" --set program.planning=smooth
row "simulate --program without a value" 2 "option '--program' needs a value" "" "$bin" simulate --program

# ---- numeric edge cases -----------------------------------------------------------------
row "zero feed"                3 'process\.feed_mm_min=0: 0 is out of range \(allowed 1 \.\. 60000 mm/min\)' "o.csv" "$bin" simulate --set process.feed_mm_min=0 --out "$O"
row "piece exceeds X travel"   5 'IK: axis X = [0-9.]+ mm outside travel -500 \.\. 10 mm' "o.csv t.csv p.png" \
  "$bin" simulate --set X.travel_max=10 --out "$O" --trace "$T" --png "$P"
row "post beyond A travel"     5 'IK: axis A = [0-9.]+ deg outside travel -110 \.\. 10 deg' "o.csv" "$bin" post --set A.travel_max=10 --out "$O"
row "circle at A = -90 deg"    5 'IK: tool axis at A = -90\.000 deg .*singularity' "o.csv" \
  "$bin" simulate --piece circle --set kinematics.wp_rot_x_deg=90 --out "$O"
# the cone's rulings pass through the workpiece z axis when half angle = base tilt; the
# set-up turned 90 deg about x makes that direction the A = -90 deg pose
row "cone path through A = -90 deg" 5 'A = -(90\.000|89\.99[0-9]) deg.*singularity' "o.csv" \
  "$bin" simulate --piece cone --set cone.half_angle_deg=10 --set kinematics.wp_rot_x_deg=90 --out "$O"
row "post through A = -90 deg" 5 'post: pass 1 at tip .*A = -90\.000 deg.*singularity' "o.csv" \
  "$bin" post --piece cone --set cone.half_angle_deg=10 --set kinematics.wp_rot_x_deg=90 --out "$O"
row "post to stdout at the singularity: nothing written" 5 'singularity' "" \
  "$bin" post --piece circle --set kinematics.wp_rot_x_deg=90
[ -s "$tmp/out" ] && { echo "FAIL: post wrote a partial program to stdout"; fails=$((fails+1)); }
row "post mpf beyond A travel: nothing written" 5 'IK: axis A = [0-9.]+ deg outside travel -110 \.\. 10 deg' "o.mpf" \
  "$bin" post --format mpf --set A.travel_max=10 --out "$D/o.mpf"
row "post mpf to stdout at the singularity: nothing written" 5 'singularity' "" \
  "$bin" post --format mpf --piece circle --set kinematics.wp_rot_x_deg=90
[ -s "$tmp/out" ] && { echo "FAIL: post --format mpf wrote a partial program to stdout"; fails=$((fails+1)); }
row "Kv too high: unstable X"  6 'axis X: (oscillating|diverging).*Kv 50 \(m/min\)/mm too high' "o.csv t.csv p.png" \
  "$bin" simulate --set X.kv=50 --out "$O" --trace "$T" --png "$P"
row "Kv high on a weak speed loop: unstable A" 6 'axis A: (oscillating|diverging).*Kv 50' "o.csv" \
  "$bin" simulate --set A.kv=50 --set A.vel_loop=0.1 --out "$O"
summary
