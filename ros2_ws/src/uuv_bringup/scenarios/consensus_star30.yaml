# Coordinated path following of thirty vehicles over a star, the hub uuv_1 pinned; TDMA modem.
# Coordinated path following over a modelled acoustic network (issue 24, docs/consensus.md):
# every vehicle holds the path (the shared plan) and the team agrees on the path parameter
# gamma over the graph; nominal pace. Safety filter on (2 m). The paper's vehicles,
# disturbance and gains. Line abreast, world-frame slots; starts 3-6 m behind and up to 2 m
# off the slots, at rest. A star of 30: every other vehicle hears only the hub; TDMA modem.
# The old scheme (predictors: content target/state): consensus_results.predictor_variant.
name: consensus_star30
disturbance_delta: 5.0
sample_period_s: 0.01
mass_scale: 1.0
path: {line_m: 30.0, radius_m: 15.0, speed_mps: 1.0, start: [0.0, 0.0]}
vehicles:
  - {eta0: [-4.61724, 42.6568, -0.281978], offset: [0, 43.5, 0.0]}
  - {eta0: [-4.96091, 39.34, -0.145634], offset: [0, 40.5, 0.0]}
  - {eta0: [-4.19159, 38.0663, 0.293287], offset: [0, 37.5, 0.0]}
  - {eta0: [-4.3846, 36.4739, 0.295543], offset: [0, 34.5, 0.0]}
  - {eta0: [-3.72803, 29.7906, -0.204059], offset: [0, 31.5, 0.0]}
  - {eta0: [-5.52571, 28.8982, 0.250478], offset: [0, 28.5, 0.0]}
  - {eta0: [-5.91651, 26.1177, 0.0211229], offset: [0, 25.5, 0.0]}
  - {eta0: [-3.20289, 20.594, 0.183177], offset: [0, 22.5, 0.0]}
  - {eta0: [-5.01591, 20.552, 0.0393915], offset: [0, 19.5, 0.0]}
  - {eta0: [-5.02168, 17.0549, 0.237105], offset: [0, 16.5, 0.0]}
  - {eta0: [-3.33525, 13.4778, -0.114484], offset: [0, 13.5, 0.0]}
  - {eta0: [-5.48803, 12.0083, -0.148782], offset: [0, 10.5, 0.0]}
  - {eta0: [-3.24103, 6.47289, -0.111231], offset: [0, 7.5, 0.0]}
  - {eta0: [-5.30891, 4.1389, 0.14994], offset: [0, 4.5, 0.0]}
  - {eta0: [-3.90286, 1.59497, -0.188179], offset: [0, 1.5, 0.0]}
  - {eta0: [-4.93615, -1.44758, 0.217597], offset: [0, -1.5, 0.0]}
  - {eta0: [-5.84539, -4.41993, -0.259047], offset: [0, -4.5, 0.0]}
  - {eta0: [-5.81181, -5.72062, -0.0154477], offset: [0, -7.5, 0.0]}
  - {eta0: [-4.45695, -8.76986, -0.147799], offset: [0, -10.5, 0.0]}
  - {eta0: [-3.7668, -12.7191, 0.104987], offset: [0, -13.5, 0.0]}
  - {eta0: [-5.05818, -15.188, 0.00745126], offset: [0, -16.5, 0.0]}
  - {eta0: [-4.26043, -20.598, -0.171999], offset: [0, -19.5, 0.0]}
  - {eta0: [-4.10956, -22.773, 0.143787], offset: [0, -22.5, 0.0]}
  - {eta0: [-4.86009, -25.4571, -0.0719048], offset: [0, -25.5, 0.0]}
  - {eta0: [-4.87634, -28.9709, 0.178383], offset: [0, -28.5, 0.0]}
  - {eta0: [-4.93144, -30.7211, -0.0760667], offset: [0, -31.5, 0.0]}
  - {eta0: [-4.55369, -33.615, 0.274003], offset: [0, -34.5, 0.0]}
  - {eta0: [-4.58631, -38.2169, 0.113566], offset: [0, -37.5, 0.0]}
  - {eta0: [-3.35862, -41.1616, -0.28038], offset: [0, -40.5, 0.0]}
  - {eta0: [-4.6584, -44.4847, -0.0649447], offset: [0, -43.5, 0.0]}
communication:
  edges: [[1, 2], [1, 3], [1, 4], [1, 5], [1, 6], [1, 7], [1, 8], [1, 9], [1, 10], [1, 11], [1, 12], [1, 13], [1, 14], [1, 15], [1, 16], [1, 17], [1, 18], [1, 19], [1, 20], [1, 21], [1, 22], [1, 23], [1, 24], [1, 25], [1, 26], [1, 27], [1, 28], [1, 29], [1, 30]]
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
