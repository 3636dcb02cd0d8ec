# Coordinated path following of ten vehicles over a sparse random graph; TDMA modem.
# Coordinated path following over a modelled acoustic network (issue 24, docs/consensus.md):
# every vehicle holds the path (the shared plan); the team agrees on the path parameter gamma
# over the graph; only uuv_1 knows the leader's pace (unannounced: 0.8 x over [40, 60) s,
# 1.2 x over [80, 100) s). Safety filter on (2 m). The paper's vehicles, disturbance, gains.
# Line abreast, world-frame slots; starts 3-6 m behind and up to 2 m off the slots, at rest.
# A sparse random connected graph (undirected; a random spanning tree from uuv_1 plus three
# edges, drawn once with seed 12 and written out), uuv_1 pinned; TDMA micro-modem.
# The old scheme (predictors: content target/state): consensus_results.predictor_variant.
name: consensus_random10
disturbance_delta: 5.0
sample_period_s: 0.01
mass_scale: 1.0
path:
  line_m: 30.0
  radius_m: 15.0
  speed_mps: 1.0
  start: [0.0, 0.0]
  speed_profile:  # the leader's pace, unannounced (only uuv_1's slice holds it; issue 24)
    - {from_s: 40.0, to_s: 60.0, scale: 0.8, announced: false}
    - {from_s: 80.0, to_s: 100.0, scale: 1.2, announced: false}
vehicles:
  - {eta0: [-4.35714, 18.2391, 0.254526], offset: [0, 18, 0.0]}
  - {eta0: [-4.39695, 14.0314, 0.0524309], offset: [0, 14, 0.0]}
  - {eta0: [-3.55398, 10.0476, 0.0779296], offset: [0, 10, 0.0]}
  - {eta0: [-5.37893, 4.37649, -0.117959], offset: [0, 6, 0.0]}
  - {eta0: [-3.27201, 3.23858, 0.116063], offset: [0, 2, 0.0]}
  - {eta0: [-3.12564, -0.0712263, 0.278855], offset: [0, -2, 0.0]}
  - {eta0: [-4.96177, -5.53775, -0.205504], offset: [0, -6, 0.0]}
  - {eta0: [-3.045, -9.88647, -0.264269], offset: [0, -10, 0.0]}
  - {eta0: [-3.57062, -15.0322, -0.28195], offset: [0, -14, 0.0]}
  - {eta0: [-4.3918, -18.2379, 0.205456], offset: [0, -18, 0.0]}
communication:
  edges: [[1, 8], [8, 2], [8, 5], [5, 3], [3, 4], [8, 10], [3, 7], [1, 6], [2, 9], [1, 4], [3, 6], [6, 8]]
  pinned: {1: 1.0}
  broadcast: {content: path}
  channel: modem
safety: {enabled: true, distance_m: 2.0}  # the reciprocal-CBF filter, 10 m range-and-bearing sensor
gains:
  # Printed in Section 4:
  l1: 0.01
  l2: 0.5
  l3: [1.0, 1.0, 1.0]
  l4: [1.0, 1.0, 1.0]
  c2: 0.5
  alpha: 0.1
  beta: 0.2
  m: 5
  n: 7
  a0: 0.2
  b0: 1.2
  k1: [5.0, 5.0, 10.0]
  # Eq. 32 read with k1 as a gain, ad_dot = -k1 (sig^a0 + sig^b0); printed as a divisor
  # (k1 ad_dot = ...), which makes the filter slower than T_max: docs/paper-mapping.md, "k1".
  k1_reading: gain
  # Printed k0 = diag(6, 6, 500); 500 is unstable at a 100 Hz sample rate
  # (k0_psi dt = 5 > 2), see docs/paper-mapping.md: yaw uses the surge/sway value.
  k0: [6.0, 6.0, 6.0]
  # Not given by the paper (project choices, docs/paper-mapping.md):
  k2: [5.0, 5.0, 5.0]
  L: 1.0
  law_form: consistent
  trigger: robust   # no lockout under losses (docs/triggers.md)
