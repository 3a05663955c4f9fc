# The default machine with velocity feedforward on every axis, as most 840D
# machines run (FFW_MODE on, MD32610 VELO_FFW_WEIGHT 100 %). MD32810 is
# balanced for this servo model: the actual position then trails the setpoint
# by dead_time + posctrl_cycle / 2 = 0.5 + 0.5 ms (docs/servo-model.md; the
# PI speed loop adds no lag on ramps), measured on the linear axes of this case.
name: default machine with velocity feedforward
base: default.yaml
axes:
  X:
    ffw: 1                   # 1, MD32610 = 100 %
    ffw_time_ms: 1.0         # ms, MD32810, balanced (dead time 0.5 ms + half position cycle 0.5 ms)
  Y:
    ffw: 1                   # 1
    ffw_time_ms: 1.0         # ms
  Z:
    ffw: 1                   # 1
    ffw_time_ms: 1.0         # ms
  A:
    ffw: 1                   # 1
    ffw_time_ms: 1.0         # ms
  B:
    ffw: 1                   # 1
    ffw_time_ms: 1.0         # ms
