# Coordinated path following of ten vehicles over a directed chain, uuv_1 pinned; TDMA modem.
# Coordinated path following over a modelled acoustic network (issue 24, docs/consensus.md):
# every vehicle holds the path (the shared plan); the team agrees on the path parameter gamma
# over the graph; only uuv_1 knows the leader's pace (unannounced: 0.8 x over [40, 60) s,
# 1.2 x over [80, 100) s). Safety filter on (2 m). The paper's vehicles, disturbance, gains.
# Line abreast, world-frame slots; starts 3-6 m behind and up to 2 m off the slots, at rest.
# A directed chain: uuv_i+1 hears uuv_i; realistic TDMA micro-modem channel.
# The old scheme (predictors: content target/state): consensus_results.predictor_variant.
name: consensus_chain10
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
  - {eta0: [-4.71421, 17.7156, 0.0468548], offset: [0, 18, 0.0]}
  - {eta0: [-3.61829, 15.2533, 0.194153], offset: [0, 14, 0.0]}
  - {eta0: [-4.96042, 8.64092, 0.0124016], offset: [0, 10, 0.0]}
  - {eta0: [-3.98332, 4.99999, 0.27169], offset: [0, 6, 0.0]}
  - {eta0: [-5.98967, 0.178226, 0.216097], offset: [0, 2, 0.0]}
  - {eta0: [-4.80957, -2.47358, -0.129829], offset: [0, -2, 0.0]}
  - {eta0: [-5.02489, -6.17268, 0.111517], offset: [0, -6, 0.0]}
  - {eta0: [-4.98554, -11.4681, 0.160703], offset: [0, -10, 0.0]}
  - {eta0: [-5.94724, -12.1224, 0.0679961], offset: [0, -14, 0.0]}
  - {eta0: [-3.13278, -19.9838, -0.219616], offset: [0, -18, 0.0]}
communication:
  edges: [[1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 7], [7, 8], [8, 9], [9, 10]]
  directed: true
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
