base: default.yaml
circle:
  plane: yz
  direction: cw
s_piece:
  points_per_surface: 42
