# Sampler class roles for the simulator's classes (schemas/classes.py).
# Valid as the sampler's service config (sge service sampler --config THIS) and as
# `sge sampler explain --roles THIS`. Format: services/sampler/README.md.

# Eq. (1) coefficients (paper defaults). Per-class c_a / c_b below override c_a / c_b.
c_a: 3.0
c_b: 5.0
c_b_scale: 1.0              # multiplies every obstacle's c_b, per-class ones too (0: no obstacle term)
c_c: 0.2
c_d: 8.0
m: 8
baseline_value: 0.5

roles:                        # merged over the built-in table for these classes: list changes only
  none: ignore
  ground: traversable         # own c_a: {role: traversable, c_a: 2.0}; default the global c_a
  trail: traversable          # "favour the trail": {role: traversable, interest: true}
  tunnel_floor: traversable
  grass: baseline
  vegetation: baseline        # own value: {role: baseline, value: 1.0}; default baseline_value
  mud: obstacle               # own weight: {role: obstacle, c_b: 8.0}; default the global c_b
  rock: obstacle
  wall: obstacle
  door: obstacle
  tree_trunk: obstacle
  ceiling: obstacle
  sign: interest              # object of interest; its own pixels get value (default 0)

# A class name that is not listed above gets this role (and the `unknown_class` counter).
unknown_class_role: ignore

# Only for `sge sampler explain` (the service reads names from each LabelImage):
# class_names: [none, ground, trail, tunnel_floor, grass, vegetation, mud, rock, wall, door, tree_trunk, sign, ceiling]
