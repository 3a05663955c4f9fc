# machine-b-fast.yaml (machine B at 3000 mm/min under BRISK, CTOL 1 um) with
# the speed loop of the tilting cradle A commissioned at half the default's
# bandwidth: Kvp 0.45 instead of 0.9 N m s/rad (16 Hz instead of 32 Hz
# crossover on 4.4e-3 kg m^2) and Ti 40 instead of 20 ms (the same
# Ti x crossover), as on a cradle whose first mode lies lower than the
# default's 73 Hz mesh mode (a heavier fixture, a longer belt). The cut at
# which the velocity-loop row of A moves a zone by more than 1 um
# (docs/sensitivity.md, "Velocity loop: where it stays below 1 um, and where
# it does not"); on machine-b-fast's own A loop that row is 0.38 um.
name: machine B at 3000 mm/min, BRISK, CTOL 1 um, A speed loop at half bandwidth
base: machine-b-fast.yaml
axes:
  A:
    kvp: 0.45                # N m s/rad, p1460; 102 rad/s (16 Hz) on 4.4e-3 kg m^2 (assumption)
    ti_ms: 40                # ms, p1462; ti x crossover = 4.1, as the default's
