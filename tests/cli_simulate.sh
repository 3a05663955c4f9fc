#!/usr/bin/env bash
# Command-line contract of dynacc (issue 2): names other tools rely on,
# exit codes, messages, and that a failed run leaves no partial file.
# usage: cli_simulate.sh PATH/TO/dynacc SOURCE_DIR
set -u
source "$(dirname "$0")/support/cli_lib.sh"

check "--version" expect_exit 0 "$bin" --version
check "--help lists simulate" bash -c "'$bin' --help | grep -q simulate"
check "help simulate" bash -c "'$bin' help simulate | grep -q -- --trace"
check "unknown command is usage error" expect_exit 2 "$bin" frobnicate
check "unknown option is usage error" expect_exit 2 "$bin" simulate --frobnicate

# case --json: every parameter with value and unit
check "case --json" expect_exit 0 "$bin" case --json --set X.kv*=0.9
check "case json kv scaled" bash -c "jq -e '.axes.X.kv.value == 2.25 and .axes.X.kv.unit == \"(m/min)/mm\"' '$tmp/out' >/dev/null"
check "bad --set exits 3" expect_exit 3 "$bin" case --set X.kv=0
check "bad --set names field and range" grep -qF -- "--set X.kv=0: 0 is out of range (allowed 0.05 .. 50 (m/min)/mm)" "$tmp/err"

# a bad case file: file:line: field
cat > "$tmp/bad.yaml" <<'EOY'
base: default.yaml
axes:
  X:
    kv: -3
EOY
check "bad case file exits 3" expect_exit 3 "$bin" case "$tmp/bad.yaml"
check "bad case message names file:line: field" grep -q "bad.yaml:4: axes.X.kv" "$tmp/err"

# points: the default plan, 50 per side surface
check "points --out" expect_exit 0 "$bin" points --out "$tmp/plan.csv"
check "plan header" bash -c "head -1 '$tmp/plan.csv' | grep -qx 'surface,point,zone,x,y,z,i,j,k'"
check "plan has 100 points" bash -c "[ \$(tail -n +2 '$tmp/plan.csv' | wc -l) -eq 100 ]"

# simulate: measured-data CSV, JSON summary, trace, picture
check "simulate --out --json --trace --png" expect_exit 0 "$bin" simulate --ideal --out "$tmp/m.csv" --json \
  --trace "$tmp/t.csv" --png "$tmp/c.png"
check "json keys" bash -c "jq -e 'has(\"mean_abs_um\") and has(\"max_abs_um\") and (.zones|length)==9 and (.zones[0]|has(\"zone\") and has(\"mean_um\") and has(\"mean_abs_um\") and has(\"max_abs_um\") and has(\"rms_um\"))' '$tmp/out' >/dev/null"
check "measurement columns" bash -c "head -1 '$tmp/m.csv' | grep -q '^surface,point,zone,x,y,z,dev_um,geom_um'"
check "trace columns" bash -c "head -1 '$tmp/t.csv' | grep -q '^t,X_cmd,X_act,Y_cmd,Y_act,Z_cmd,Z_act,A_cmd,A_act,B_cmd,B_act'"
check "png magic" bash -c "head -c 8 '$tmp/c.png' | od -An -tx1 | grep -q '89 50 4e 47 0d 0a 1a 0a'"
check "circle simulate" expect_exit 0 "$bin" simulate --piece circle --ideal --radius 40 --plane xy --direction cw --json
check "circle json" bash -c "jq -e '.piece == \"circle\"' '$tmp/out' >/dev/null"

# failure leaves nothing behind
check "failed run exits non-zero" expect_exit 3 "$bin" simulate --feed 0 --out "$tmp/none.csv"
check "no partial output" bash -c "! ls '$tmp'/none.csv* >/dev/null 2>&1"
check "bad feed message names option, field and range" grep -qF -- "--feed 0: process.feed_mm_min: 0 is out of range (allowed 1 .. 60000 mm/min)" "$tmp/err"


# simulate --program: the part program post --format mpf writes, simulated (docs/part-program.md)
check "post --format mpf" expect_exit 0 "$bin" post --format mpf --out "$tmp/s.mpf"
nblocks=$(sed -n 's/^; 2 passes, \([0-9]*\) cutting blocks.*/\1/p' "$tmp/s.mpf")
check "simulate (reference)" expect_exit 0 "$bin" simulate --json
cp "$tmp/out" "$tmp/ref.json"
check "simulate --program" expect_exit 0 "$bin" simulate --program "$tmp/s.mpf" --json --out "$tmp/pm.csv"
check "program json: file and blocks" jqok --arg f "$tmp/s.mpf" --argjson n "${nblocks:-0}" \
  '.program == $f and .program_blocks == $n and $n > 0' "$tmp/out"
check "program: the default simulation's deviations (within 0.01 um)" jqok --slurpfile r "$tmp/ref.json" \
  '(.mean_abs_um - $r[0].mean_abs_um | fabs) < 0.01 and (.cut_time_s - $r[0].cut_time_s | fabs) < 0.01' "$tmp/out"
check "program notices on stderr" grep -qE '^notice: .*s\.mpf:[0-9]+: S6000: spindle speed' "$tmp/err"
check "program --out written" bash -c "[ \$(tail -n +2 '$tmp/pm.csv' | wc -l) -eq 100 ]"
check "simulate --program table" expect_exit 0 "$bin" simulate --program "$tmp/s.mpf" --ideal
check "table names the program" grep -qE "^program  .*s\.mpf, ${nblocks:-0} G1 blocks in 2 passes, SOFT FFWOF" "$tmp/out"
check "post --format mpf --piece cone" expect_exit 0 "$bin" post --format mpf --piece cone --out "$tmp/c.mpf"
check "simulate --piece cone --program" expect_exit 0 "$bin" simulate --piece cone --program "$tmp/c.mpf" --ideal --json
check "cone program json" jqok '.piece == "cone" and .program_blocks > 0' "$tmp/out"
sed 's/^N500 G1 /N500 G2 /' "$tmp/s.mpf" > "$tmp/g2.mpf"
check "unknown word in the program exits 3" expect_exit 3 "$bin" simulate --program "$tmp/g2.mpf" --out "$tmp/g2.csv"
check "unknown word: FILE:LINE: WORD" grep -qF "g2.mpf:59: G2: not in the subset" "$tmp/err"
check "unknown word: nothing written" bash -c "! ls '$tmp'/g2.csv* >/dev/null 2>&1"
check "post --format mpf --traori" expect_exit 0 "$bin" post --format mpf --traori --out "$tmp/tr.mpf"
check "TRAORI program" expect_exit 0 "$bin" simulate --program "$tmp/tr.mpf" --out "$tmp/tr.csv" --json
check "TRAORI program json" jqok '.program_interpolation == "traori" and .points == 100' "$tmp/out"
cp "$tmp/out" "$tmp/tr.json"
check "TRAORI program written" bash -c "[ \$(tail -n +2 '$tmp/tr.csv' | wc -l) -eq 100 ]"
# program.interpolation: traori cuts the TRAORI program the post writes for the case (its written digits apart)
check "simulate with program.interpolation traori" expect_exit 0 "$bin" simulate --set program.interpolation=traori --json
check "program.interpolation traori = the TRAORI program" jq -e --slurpfile t "$tmp/tr.json" \
  '(.mean_abs_um - $t[0].mean_abs_um | fabs) < 0.01 and (.cut_time_s - $t[0].cut_time_s | fabs) < 0.002' "$tmp/out"
check "post with program.interpolation traori writes TRAORI" bash -c \
  "'$bin' post --set program.interpolation=traori --format mpf | grep -q '^N[0-9]* TRAORI ORIWKS ORIVECT$'"
check "machine-axis program json" expect_exit 0 "$bin" simulate --program "$tmp/s.mpf" --json
check "machine-axis program: interpolation" jqok '.program_interpolation == "axes"' "$tmp/out"
# the same piece cut both ways: the same cut time, the servo's share of the error alike (within 0.5 um on the
# mean), the ideal axes' error apart by the TRAORI program's orientation tolerance (docs/part-program.md)
check "TRAORI against machine axes" jq -e --slurpfile t "$tmp/tr.json" \
  '(.cut_time_s - $t[0].cut_time_s | fabs) < 0.5 and (.mean_abs_um - $t[0].mean_abs_um | fabs) < 0.5' "$tmp/out"
check "--program with planning smooth is a usage error" expect_exit 2 "$bin" simulate --program "$tmp/s.mpf" \
  --set program.planning=smooth

# errors of the actual machine (case group errors): they move the cut; the same change of the controller's
# kinematic model (kinematics.*) moves the tool path with it and cancels
check "simulate with a pivot error" expect_exit 0 "$bin" simulate --set errors.b_offset_x_mm=0.02 --json
jq '.mean_abs_um' "$tmp/out" > "$tmp/err_mean"
check "simulate with the model changed" expect_exit 0 "$bin" simulate --set kinematics.b_offset_x_mm=0.02 --json
jq '.mean_abs_um' "$tmp/out" > "$tmp/kin_mean"
check "simulate nominal" expect_exit 0 "$bin" simulate --json
jq '.mean_abs_um' "$tmp/out" > "$tmp/nom_mean"
check "a pivot error moves the cut" bash -c "awk -v e=\$(cat '$tmp/err_mean') -v n=\$(cat '$tmp/nom_mean') \
  'BEGIN { exit !(e > n + 3) }'"
check "the model's pivot cancels" bash -c "awk -v k=\$(cat '$tmp/kin_mean') -v n=\$(cat '$tmp/nom_mean') \
  'BEGIN { d = k - n; exit !(d < 0.5 && d > -0.5) }'"
check "errors out of range" expect_exit 3 "$bin" simulate --set errors.b_offset_x_mm=6

# the circle: an everyday ballbar test (R 100 at F 2000, Kv 2, no feedforward) and the extremes of radius,
# feed, direction and plane are evaluated over the full revolution (docs/test-pieces.md, "The circle")
check "circle R100 F2000 Kv 2 no ffw" expect_exit 0 "$bin" simulate --piece circle --radius 100 --feed 2000 --plane xy \
  --set X.kv=2 --set Y.kv=2 --set X.ffw=0 --set Y.ffw=0
while IFS='|' read -r what args; do
  # shellcheck disable=SC2086
  check "circle $what" expect_exit 0 "$bin" simulate --piece circle $args --json
  check "circle $what: 360 points" jq -e '(.zones | map(.n) | add) == 360' "$tmp/out"
done <<'EOT'
R 10 F 5000|--radius 10 --feed 5000
R 300 F 5000 cw|--radius 300 --feed 5000 --direction cw
R 10 F 100|--radius 10 --feed 100
plane yz F 5000|--radius 100 --feed 5000 --plane yz
plane zx cw|--radius 100 --feed 3000 --plane zx --direction cw
Kv 0.5|--radius 150 --feed 3000 --set X.kv=0.5 --set Y.kv=0.5
EOT

finish
