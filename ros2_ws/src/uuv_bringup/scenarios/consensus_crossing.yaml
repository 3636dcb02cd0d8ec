# Four vehicles on crossing courses to their slots (head-on pairs); ring, safety on; TDMA modem.
# Coordinated path following over a modelled acoustic network (issue 24, docs/consensus.md),
# the start that exercises the safety filter: uuv_1 <-> uuv_4 and uuv_2 <-> uuv_3 start on
# the far side of their slots, all on one line across the path, so their courses to their
# slots cross head-on. Without the filter two of them come within 0.01 m; with it (2 m safety
# distance, head-on rule: each turns to starboard) they pass port to port, no deadlock.
# An undirected ring of four, uuv_1 pinned; nominal pace. The paper's vehicles, disturbance
# and gains (as scenarios/consensus_chain10.yaml).
name: consensus_crossing
disturbance_delta: 5.0
sample_period_s: 0.01
mass_scale: 1.0
path: {line_m: 30.0, radius_m: 15.0, speed_mps: 1.0, start: [0.0, 0.0]}
vehicles:
  - {eta0: [0.0, -9.0, 0.0], offset: [0, 9, 0.0]}
  - {eta0: [0.0, -3.0, 0.0], offset: [0, 3, 0.0]}
  - {eta0: [0.0, 3.0, 0.0], offset: [0, -3, 0.0]}
  - {eta0: [0.0, 9.0, 0.0], offset: [0, -9, 0.0]}
communication:
  edges: [[1, 2], [2, 3], [3, 4], [4, 1]]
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
