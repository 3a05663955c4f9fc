base: default.yaml
axes:
  X:
    kv: 3
  A:
    backlash: 0.01
process:
  feed_mm_min: 600
