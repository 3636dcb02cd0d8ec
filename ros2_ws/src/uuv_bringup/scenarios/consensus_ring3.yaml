# Coordinated path following of three vehicles over an undirected ring, uuv_1 pinned; TDMA modem.
# Coordinated path following over a modelled acoustic network (issue 24, docs/consensus.md):
# every vehicle holds the path (the shared plan) and the team agrees on the path parameter
# gamma over the graph; nominal pace. Safety filter on (2 m). The paper's vehicles,
# disturbance and gains. Line abreast, world-frame slots; starts 3-6 m behind and up to 2 m
# off the slots, at rest. A ring of three (undirected), uuv_1 pinned; TDMA micro-modem.
# The old scheme (predictors: content target/state): consensus_results.predictor_variant.
name: consensus_ring3
disturbance_delta: 5.0
sample_period_s: 0.01
mass_scale: 1.0
path: {line_m: 30.0, radius_m: 15.0, speed_mps: 1.0, start: [0.0, 0.0]}
vehicles:
  - {eta0: [-3.71389, 5.17692, -0.0780269], offset: [0, 5, 0.0]}
  - {eta0: [-4.81176, 0.502881, -0.260683], offset: [0, 0, 0.0]}
  - {eta0: [-3.0395, -3.65012, -0.144388], offset: [0, -5, 0.0]}
communication:
  edges: [[1, 2], [2, 3], [3, 1]]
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
