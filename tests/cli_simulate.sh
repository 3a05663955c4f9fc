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

finish
