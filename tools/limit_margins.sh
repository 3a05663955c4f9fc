#!/usr/bin/env bash
# How close the planned cut comes to each axis' limits, which limits bind,
# and how large the speed loop's share of the following error is along the
# wall and at the measuring points (docs/sensitivity.md, "Which mechanism
# carries each row").
# usage: tools/limit_margins.sh PATH/TO/dynacc [CASE] [simulate options...]
#   (--set and --feed also go to `case`, `points` and `post`; the S piece only)
# Environment: LM_STEP_MS (default: the interpolation cycle MD10071) is the
# step of the differences; LM_BINDING=0 skips part 3 (10 more simulations).
#
# 1. Along the wall (the first and last 2 s of each pass, where the axes start
#    and stop at rest at the strip ends, left out), per pass and axis: the
#    largest |velocity|, |acceleration| and |jerk| of the position setpoints
#    as fractions of MD32000, MD32300 and MD32431 (differences over one
#    interpolation cycle at the interpolation points of `simulate --trace`;
#    single cycles above 1 are the velocity jumps the 840D allows at kinks,
#    MD32310), and the share of the cycles above 0.6 of the limit (where the
#    sensitivity table's -40 % limit would be exceeded); dv, the largest change
#    of the axis velocity between two of its turning points, against
#    amax^2 / jmax: a jerk-limited (SOFT) change of the velocity by dv reaches
#    the acceleration sqrt(dv jmax) at most, so under SOFT MD32300 -40 % can
#    bind only where dv > 0.36 amax^2 / jmax (ratio > 0.36); the largest
#    |speed-loop share| (below); for A and B the largest inertial torque of the
#    table in a deceleration (J_table |a|, from the actual table motion over
#    8 ms) over its friction + damping torque: above 1 the torque through the
#    worm mesh changes sign while the table keeps turning, and the table can
#    cross its lost motion.
# 2. At the measuring points: for each point the instant its cut is generated
#    (the cutter location of `post` whose axis passes nearest to the point,
#    then the trace sample where the actual axes are nearest to that
#    location's axis positions); per pass and axis the largest fractions of
#    the limits over the 3 / Kv before that instant (what the position loop
#    still remembers), the speed-loop share at it, and the reversals of the
#    axis (sign changes of the commanded velocity, where the friction torque
#    steps): how many along the wall, the shortest time from one to a point
#    cut after it, and how many points are cut within 3 / Kv after one; the
#    path speed at the points as a fraction of the programmed feed (per pass,
#    per zone); per zone the bound on the velocity-loop row through the speed
#    loop's share: the mean over the zone's points of
#    sum_axes |share| x lever x ((2 - s) / s - 1), s = 0.9 (Kvp x s,
#    Ti x (2 - s): the sensitivity table's change; lever 1 for the linear
#    axes, for A and B the point's distance from the centre of the rotary
#    axes plus the axis' pivot offset).
# 3. Which limits bind at all: the cut time with each axis' MD32300 and
#    MD32431 lowered by 40 % (the sensitivity table's changes), against the
#    nominal cut time (the whole pass, strip ends included).
#
# The speed loop's share (docs/servo-model.md, "The speed loop's share"): with
# alpha = J Ti / Kvp (J reflected to the motor) and the velocity feedforward
# weight w, the change of the following error with alpha is, to first order,
#   e_alpha = alpha / Kv x [(1 - w) Kv^2 / (s + Kv)^2 + w Kv / (s + Kv)] jerk,
# the setpoint's jerk through the position loop's low pass (twice without
# feedforward, once with it): j alpha / Kv under constant jerk, the transient
# of area a alpha / Kv after a step of acceleration. It is evaluated here from
# the setpoints of the trace (first differences over the position cycle,
# the low passes, second differences over 4 ms).
set -euo pipefail
bin=$1; shift
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
# the case and its overrides, for `case`, `points` and `post`
cargs=()
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then cargs+=("$1"); fi
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[i]}" in
    --set) cargs+=(--set "${args[i + 1]}"); i=$((i + 1)) ;;
    --set=*) cargs+=(--set "${args[i]#--set=}") ;;
    --feed) cargs+=(--set "process.feed_mm_min=${args[i + 1]}"); i=$((i + 1)) ;;
  esac
done
"$bin" case "${cargs[@]}" --json > "$tmp/case.json"
"$bin" simulate "$@" --trace "$tmp/trace.csv" --json > "$tmp/sim.json"
"$bin" points "${cargs[@]}" --out "$tmp/points.csv" > /dev/null
"$bin" post "${cargs[@]}" --step-mm 0.05 --out "$tmp/prog.csv" > /dev/null
# per axis: name vmax amax jmax (SI: m, rad), kv (1/s), alpha (s^2), scale trace unit -> SI, ffw weight,
# lever offset (mm, rotary axes: |pivot offset|)
jq -r '.kinematics as $k | .axes | to_entries[] | .key as $n | .value as $a |
  ($n == "A" or $n == "B") as $rot |
  (if $rot then 2 * 3.141592653589793 else 1 end) as $rev |
  (if $rot then ($a.motor_inertia.value + $a.worm_inertia.value / ($a.gear_ratio.value * $a.gear_ratio.value)
                  + $a.load_mass.value / ($a.gear_ratio.value * $a.worm_ratio.value * $a.gear_ratio.value * $a.worm_ratio.value))
   else ($a.screw_lead_mm.value * 1e-3 / (2 * 3.141592653589793)) as $r | ($a.motor_inertia.value + $a.load_mass.value * $r * $r) end) as $J |
  ($a.kvp.value * $a.vel_loop.value) as $kvp | ($a.ti_ms.value * 1e-3 * (2 - $a.vel_loop.value)) as $ti |
  (if $n == "A" then [$k.a_offset_x_mm.value, $k.a_offset_y_mm.value, $k.a_offset_z_mm.value]
   elif $n == "B" then [$k.b_offset_x_mm.value, $k.b_offset_y_mm.value, $k.b_offset_z_mm.value] else [0, 0, 0] end) as $o |
  [$n, (if $rot then $a.vmax.value * $rev / 60 else $a.vmax.value / 60 end), $a.accel.value * $rev, $a.jerk.value * $rev,
   $a.kv.value * 1000 / 60, $J * $ti / $kvp, (if $rot then 3.141592653589793 / 180 else 1e-3 end), $a.ffw.value,
   (($o[0] * $o[0] + $o[1] * $o[1] + $o[2] * $o[2]) | sqrt),
   (if $rot then $a.load_mass.value else 0 end), $a.load_friction.value, $a.load_damping.value] | @tsv' "$tmp/case.json" > "$tmp/axes.tsv"
jq -r '[.controller.ipo_cycle_ms.value, .process.feed_mm_min.value, -.kinematics.wp_origin_x_mm.value,
        -.kinematics.wp_origin_y_mm.value, -.kinematics.wp_origin_z_mm.value, .process.flute_length_mm.value,
        (.kinematics.wp_rot_x_deg.value | fabs) + (.kinematics.wp_rot_y_deg.value | fabs) + (.kinematics.wp_rot_z_deg.value | fabs)]
       | @tsv' "$tmp/case.json" > "$tmp/ctl.tsv"
read -r ipo feed cx cy cz flute wprot < "$tmp/ctl.tsv"
[ "$wprot" = 0 ] || echo "note: the workpiece is set up rotated on the table: the rotary levers below are approximate" >&2
step=${LM_STEP_MS:-$ipo}
awk -F',' -v axes="$tmp/axes.tsv" -v stepms="$step" -v feed="$feed" -v cx="$cx" -v cy="$cy" -v cz="$cz" \
    -v flute="$flute" -v velf=0.9 '
  function fabs(x) { return x < 0 ? -x : x }
  BEGIN { OFS = "  "; while ((getline l < axes) > 0) { split(l, f, "\t"); n++; nm[n] = f[1]; vmax[n] = f[2]; amax[n] = f[3];
          jmax[n] = f[4]; kv[n] = f[5]; alpha[n] = f[6]; sc[n] = f[7]; ffw[n] = f[8]; loff[n] = f[9]
          jt[n] = f[10]; fr[n] = f[11]; cd[n] = f[12] } }
  # 1: the measuring plan, 2: the axis program (cutter locations), 3: the trace
  FILENAME ~ /points.csv$/ { if (FNR == 1) next; np++; ps[np] = $1; pz[np] = $3; px[np] = $4; py[np] = $5; pzz[np] = $6; next }
  FILENAME ~ /prog.csv$/ { if (FNR == 1) next; nr++; rp[nr] = $1; rx[nr] = $3; ry[nr] = $4; rz[nr] = $5
                           RL[nr] = (nr > 1 && rp[nr - 1] == $1) ? RL[nr - 1] + sqrt(($3 - rx[nr - 1]) ^ 2 + ($4 - ry[nr - 1]) ^ 2 + ($5 - rz[nr - 1]) ^ 2) : 0
                           ri[nr] = $6; rj[nr] = $7; rk[nr] = $8; for (a = 1; a <= 5; a++) ra[nr, a] = $(8 + a); next }
  FNR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
  { p = $NF; if (!(p in t0)) { t0[p] = $1; npass++ } t1[p] = $1; c = ++cnt[p]; T[p, c] = $1
    for (a = 1; a <= n; a++) { Q[p, c, a] = $col[nm[a] "_cmd"]; QA[p, c, a] = $col[nm[a] "_act"] } }
  END {
    dt = T[1, 2] - T[1, 1]; s = int(stepms * 1e-3 / dt + 0.5); if (s < 1) s = 1; h = s * dt
    d2 = int(0.004 / dt + 0.5); hd = d2 * dt
    # the speed-loop share per pass, axis and sample (SI), from the filtered setpoint velocity
    for (p = 1; p <= npass; p++) for (a = 1; a <= n; a++) {
      cf = 1 - exp(-kv[a] * dt); y1 = y2 = 0
      for (k = 1; k <= cnt[p]; k++) {
        v = (k > 1) ? (Q[p, k, a] - Q[p, k - 1, a]) * sc[a] / dt : 0
        y1 += cf * (v - y1); y2 += cf * (y1 - y2); M[k] = (1 - ffw[a]) * y2 + ffw[a] * y1 }
      for (k = 1; k <= cnt[p]; k++)
        SH[p, k, a] = (k > d2 && k + d2 <= cnt[p]) ? alpha[a] / kv[a] * (M[k + d2] - 2 * M[k] + M[k - d2]) / (hd * hd) : 0 }
    # velocity, acceleration, jerk at the interpolation points (differences over h, SI)
    for (p = 1; p <= npass; p++) for (a = 1; a <= n; a++)
      for (k = 1; k + 3 * s <= cnt[p]; k += s) {
        q0 = Q[p, k, a] * sc[a]; q1 = Q[p, k + s, a] * sc[a]; q2 = Q[p, k + 2 * s, a] * sc[a]; q3 = Q[p, k + 3 * s, a] * sc[a]
        V[p, k, a] = (q1 - q0) / h; A[p, k, a] = (q2 - 2 * q1 + q0) / (h * h); J[p, k, a] = (q3 - 3 * q2 + 3 * q1 - q0) / (h * h * h) }
    print "1. Along the wall (first and last 2 s of each pass left out); differences over " h * 1e3 " ms"
    print "   max: largest |v|, |a|, |j| / limit; >0.6: share of the interpolation cycles above 0.6 of the limit (where"
    print "   the lowered limit of the sensitivity table, -40 %, would be exceeded); dv: largest velocity change between turning points;"
    print "   torque: rotary axes, largest inertial torque of the table in a deceleration / its friction + damping torque"
    print "   (above 1 the mesh torque changes sign while the table keeps turning: it crosses its lost motion)"
    printf "%-4s %-4s %7s %7s %7s %7s %7s %11s %11s %6s %12s %7s\n", "pass", "axis", "v max", "a max", "a >0.6", "j max", "j >0.6",
           "dv", "amax^2/jmax", "ratio", "max |share|", "torque"
    for (p = 1; p <= npass; p++) for (a = 1; a <= n; a++) {
      mv = ma = mj = msh = na = nj = nc = mt = 0; thr = 1e-3 * amax[a] * amax[a] / jmax[a]; dvm = 0; ext = ""; trend = 0
      for (k = 1; k + 3 * s <= cnt[p]; k += s) {
        if (T[p, k] < t0[p] + 2 || T[p, k + 3 * s] > t1[p] - 2) continue
        nc++; v = V[p, k, a]; if (fabs(v) > mv) mv = fabs(v); if (fabs(A[p, k, a]) > ma) ma = fabs(A[p, k, a])
        if (fabs(J[p, k, a]) > mj) mj = fabs(J[p, k, a])
        if (fabs(A[p, k, a]) > 0.6 * amax[a]) na++; if (fabs(J[p, k, a]) > 0.6 * jmax[a]) nj++
        # turning points of the velocity, with a hysteresis of 1e-3 amax^2 / jmax
        if (ext == "") { ext = v; hi = lo = v; continue }
        if (trend >= 0 && v > hi) hi = v
        if (trend <= 0 && v < lo) lo = v
        if (trend >= 0 && v < hi - thr) { if (hi - ext > dvm) dvm = hi - ext; ext = hi; lo = v; trend = -1 }
        else if (trend <= 0 && v > lo + thr) { if (ext - lo > dvm) dvm = ext - lo; ext = lo; hi = v; trend = 1 } }
      if (trend >= 0 && hi - ext > dvm) dvm = hi - ext
      if (trend <= 0 && ext - lo > dvm) dvm = ext - lo
      for (k = 1; k <= cnt[p]; k++) if (T[p, k] >= t0[p] + 2 && T[p, k] <= t1[p] - 2 && fabs(SH[p, k, a]) > msh) msh = fabs(SH[p, k, a])
      # the actual motion of the table (load position), differences over 8 ms
      if (jt[a] > 0) { w = int(0.008 / dt + 0.5)
        for (k = 1; k + 2 * w <= cnt[p]; k += w) {
          if (T[p, k] < t0[p] + 2 || T[p, k + 2 * w] > t1[p] - 2) continue
          om = (QA[p, k + 2 * w, a] - QA[p, k, a]) * sc[a] / (2 * w * dt)
          ac = (QA[p, k + 2 * w, a] - 2 * QA[p, k + w, a] + QA[p, k, a]) * sc[a] / (w * dt) ^ 2
          if (om * ac < 0) { r = jt[a] * fabs(ac) / (fr[a] + cd[a] * fabs(om)); if (r > mt) mt = r } } }
      rot = (sc[a] != 1e-3); u = rot ? "rev/s" : "m/s"; uf = rot ? 1 / (2 * 3.141592653589793) : 1
      printf "%-4d %-4s %7.4f %7.4f %6.2f%% %7.3f %6.2f%% %7.5f %-5s %6.4f %-5s %5.3f %7.3f %-4s %7s\n", p, nm[a], mv / vmax[a], ma / amax[a],
             100 * na / nc, mj / jmax[a], 100 * nj / nc, dvm * uf, u, amax[a] * amax[a] / jmax[a] * uf, u,
             dvm / (amax[a] * amax[a] / jmax[a]), msh * 1e6, rot ? "urad" : "um", rot ? sprintf("%.3f", mt) : "-" }
    # reversals of the commanded axis velocity along the wall (dead band 1e-4 vmax)
    for (p = 1; p <= npass; p++) for (a = 1; a <= n; a++) { sg = 0; nrv[p, a] = 0
      for (k = 1; k + 3 * s <= cnt[p]; k += s) {
        if (T[p, k] < t0[p] + 2 || T[p, k + 3 * s] > t1[p] - 2) continue
        v = V[p, k, a]; if (v > 1e-4 * vmax[a]) sv = 1; else if (v < -1e-4 * vmax[a]) sv = -1; else continue
        if (sg != 0 && sv != sg) RV[p, a, ++nrv[p, a]] = T[p, k]
        sg = sv } }
    # the instant each measuring point is cut
    for (i = 1; i <= np; i++) {
      best = 1e300; rb = 0
      for (r = 1; r <= nr; r++) {
        if (rp[r] != ps[i]) continue
        wx = px[i] - rx[r]; wy = py[i] - ry[r]; wz = pzz[i] - rz[r]; wa = wx * ri[r] + wy * rj[r] + wz * rk[r]
        if (wa < 0 || wa > flute) continue
        d = wx * wx + wy * wy + wz * wz - wa * wa; if (d < best) { best = d; rb = r } }
      # the instant the actual axes pass that cutter location (coarse search, then every sample)
      kb = 0; best = 1e300; p = ps[i]
      for (k = 1; k <= cnt[p]; k += 10) { d = adist(p, k, rb); if (d < best) { best = d; kb = k } }
      k0 = kb; for (k = k0 - 10; k <= k0 + 10; k++) if (k >= 1 && k <= cnt[p]) { d = adist(p, k, rb); if (d < best) { best = d; kb = k } }
      PK[i] = kb; PR[i] = rb
      lev = sqrt((px[i] - cx) ^ 2 + (py[i] - cy) ^ 2 + (pzz[i] - cz) ^ 2)
      # path speed at the point: cutter-location path length over +-25 ms of the trace
      w = int(0.025 / dt + 0.5); ka = kb - w; kc = kb + w; if (ka < 1) ka = 1; if (kc > cnt[p]) kc = cnt[p]
      sa = clpos(p, ka, rb); sb = clpos(p, kc, rb)
      PV[i] = (sb - sa) / (T[p, kc] - T[p, ka]) / (feed / 60)
      bound = 0
      for (a = 1; a <= n; a++) {
        km = kb - int(3 / kv[a] / dt); if (km < 1) km = 1
        for (k = km; k <= kb; k++) { kk = k - (k - 1) % s; if ((p, kk, a) in V) {
          if (fabs(V[p, kk, a]) / vmax[a] > pv[p, a]) pv[p, a] = fabs(V[p, kk, a]) / vmax[a]
          if (fabs(A[p, kk, a]) / amax[a] > pa[p, a]) pa[p, a] = fabs(A[p, kk, a]) / amax[a]
          if (fabs(J[p, kk, a]) / jmax[a] > pj[p, a]) pj[p, a] = fabs(J[p, kk, a]) / jmax[a] } }
        sh = fabs(SH[p, kb, a]); if (sh > psh[p, a]) psh[p, a] = sh
        for (m = nrv[p, a]; m >= 1; m--) if (RV[p, a, m] <= T[p, kb]) {
          e = T[p, kb] - RV[p, a, m]; if (!((p, a) in mdr) || e < mdr[p, a]) mdr[p, a] = e
          if (e < 3 / kv[a]) nwin[p, a]++
          break }
        bound += sh * (sc[a] == 1e-3 ? 1e6 : 1e3 * (lev + loff[a])) * ((2 - velf) / velf - 1) }
      zb[pz[i]] += bound; zn[pz[i]]++; if (!(pz[i] in zord)) { zord[pz[i]] = ++nz; zl[nz] = pz[i] }
      if (!(p in pvmin) || PV[i] < pvmin[p]) pvmin[p] = PV[i]; pvs[p] += PV[i]; pvn[p]++
      zv[pz[i]] += PV[i] }
    print ""
    print "2. At the measuring points (limits: largest over the 3/Kv before each point is cut; reversals of the"
    print "   axis along the wall, the shortest time from one to a point cut after it, the points cut within 3/Kv of one)"
    printf "%-4s %-4s %8s %8s %8s %14s %9s %12s %7s\n", "pass", "axis", "v/vmax", "a/amax", "j/jmax", "|share|", "reversals",
           "after one", "within"
    for (p = 1; p <= npass; p++) for (a = 1; a <= n; a++)
      printf "%-4d %-4s %8.4f %8.4f %8.4f %10.3f %-4s %6d %9s ms %7d\n", p, nm[a], pv[p, a], pa[p, a], pj[p, a], psh[p, a] * 1e6,
             sc[a] == 1e-3 ? "um" : "urad", nrv[p, a], ((p, a) in mdr) ? sprintf("%.0f", mdr[p, a] * 1e3) : "-", nwin[p, a]
    for (p = 1; p <= npass; p++)
      printf "pass %d: path speed at the points / programmed feed: min %.3f, mean %.3f\n", p, pvmin[p], pvs[p] / pvn[p]
    printf "%-5s %10s %22s\n", "zone", "v/feed", "vel_loop bound (um)"
    for (z = 1; z <= nz; z++) printf "%-5s %10.3f %22.3f\n", zl[z], zv[zl[z]] / zn[zl[z]], zb[zl[z]] / zn[zl[z]] }
  # squared distance of the actual axes at sample k of pass p from program row r (mm, 2.2 mm per deg)
  function adist(p, k, r,    d, a, e) {
    d = 0; for (a = 1; a <= n; a++) { e = (QA[p, k, a] - ra[r, a]) * (sc[a] == 1e-3 ? 1 : 2.2); d += e * e }
    return d }
  # the cutter-location path length (mm) at trace sample k of pass p: the program row nearest to its actual axes
  # (searched around row r0), the fraction along the segment to the next row by projection
  function clpos(p, k, r0,    r, rb, best, d, a, e, lo, hi, num, den, fr, g) {
    best = 1e300; lo = r0 - 400; hi = r0 + 400
    for (r = lo; r <= hi; r++) { if (!(r in rp) || rp[r] != p) continue
      d = adist(p, k, r); if (d < best) { best = d; rb = r } }
    if (!((rb + 1) in rp) || rp[rb + 1] != p) rb--
    num = den = 0
    for (a = 1; a <= n; a++) { g = (sc[a] == 1e-3 ? 1 : 2.2); e = (ra[rb + 1, a] - ra[rb, a]) * g
      num += (QA[p, k, a] - ra[rb, a]) * g * e; den += e * e }
    fr = den > 0 ? num / den : 0
    return RL[rb] + fr * (RL[rb + 1] - RL[rb]) }
  ' "$tmp/points.csv" "$tmp/prog.csv" "$tmp/trace.csv"
echo
if [ "${LM_BINDING:-1}" != 0 ]; then
  t_nom=$(jq -r .cut_time_s "$tmp/sim.json")
  echo "3. Cut time $t_nom s; with one limit lowered by 40 %:"
  printf '%-4s %14s %14s\n' axis "MD32300 -40%" "MD32431 -40%"
  for ax in X Y Z A B; do
    ta=$("$bin" simulate "$@" --set "$ax.accel*=0.6" --json | jq -r .cut_time_s)
    tj=$("$bin" simulate "$@" --set "$ax.jerk*=0.6" --json | jq -r .cut_time_s)
    printf '%-4s %+12.3f s %+12.3f s\n' "$ax" "$(echo "$ta - $t_nom" | bc -l)" "$(echo "$tj - $t_nom" | bc -l)"
  done
fi
