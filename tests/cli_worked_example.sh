#!/usr/bin/env bash
# docs/worked-example.md, run as written on cases/measured/: the conclusions
# the page states are checked against the faults the data set is known to
# contain (cases/machine-b.yaml: X kv 2.6, Y kv 2.4, A backlash 0.020 deg;
# controller data in machine-b-md.txt). usage: cli_worked_example.sh PATH/TO/dynacc SOURCE_DIR
set -u
source "$(dirname "$0")/support/cli_lib.sh"
meas=$src/cases/measured/machine-b-piece1.csv md=$src/cases/measured/machine-b-md.txt
params=(--params X.kv,Y.kv,A.backlash --no-nuisance)

# the data set is what its README says it is: regenerating it gives the same file
check "data set regenerates" expect_exit 0 "$bin" simulate machine-b.yaml --noise-um 1 --seed 3 --out "$tmp/regen.csv"
check "data set unchanged" cmp -s "$tmp/regen.csv" "$meas"

# 2. evaluate: X kv and Y kv are the two first causes, E1 the worst zone
check "evaluate" expect_exit 0 "$bin" evaluate "$meas" --json
cp "$tmp/out" "$tmp/ev.json"
check "X kv and Y kv first" jqok '[.causes[0:2][] | "\(.axis).\(.parameter)"] | sort == ["X.kv", "Y.kv"]' "$tmp/ev.json"
check "mean 12.04 um" jqok '(.mean_abs_um - 12.04 | fabs) < 0.005' "$tmp/ev.json"

# 3. identify: the truth within 3 std, identifiable, residual at the noise
check "identify" expect_exit 0 "$bin" identify "$meas" "${params[@]}" --json
cp "$tmp/out" "$tmp/id.json"
for t in X.kv=2.6 Y.kv=2.4 A.backlash=0.020; do
  check "$t within 3 std" jq -e --argjson v "${t#*=}" '.parameters[] | select("\(.axis).\(.name)" == "'"${t%=*}"'")
    | (((.value - $v) | fabs) < 3 * .std) and .identifiable' "$tmp/id.json"
done
check "residual RMS at the 1 um noise" jqok '.converged and .rms_um > 0.8 and .rms_um < 1.2' "$tmp/id.json"

# 4. tune with the controller's data: back to the common 2.5, compensation below the lost motion, >= 26 % better
check "tune" expect_exit 0 "$bin" tune "$meas" "${params[@]}" --md "$md" --listing "$tmp/mb.lst" --json
cp "$tmp/out" "$tmp/tune.json"
check "MD32200 X and Y back to 2.5" jqok '[.changes[] | select(.md == "MD32200") | .new] | length == 2
  and all(. > 2.49 and . < 2.51)' "$tmp/tune.json"
check "MD32200 old values from the listing" jqok '[.changes[] | select(.md == "MD32200") | .old] | sort == [2.4, 2.6]' "$tmp/tune.json"
check "MD32450 A between 0.006 and the lost motion" jqok '.changes[] | select(.md == "MD32450" and .axis == "A")
  | .old == 0.006 and .new > 0.006 and .new < 0.020' "$tmp/tune.json"
check "predicted at least 26 % better" jqok '.predicted.after_mean_abs_um < 0.74 * .predicted.before_mean_abs_um' "$tmp/tune.json"
check "listing has the gains" grep -q '^\$MA_POSCTRL_GAIN\[0,AX1\]=2\.50' "$tmp/mb.lst"

# 5. report: the page is written
check "report" expect_exit 0 "$bin" report "$meas" "${params[@]}" --md "$md" --out "$tmp/mb-report"
check "report page" test -s "$tmp/mb-report/report.html"

finish
