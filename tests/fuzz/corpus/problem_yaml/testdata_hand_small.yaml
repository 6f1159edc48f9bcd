# A smaller hand: 6 independent parametric actuators with seeded references.
problem: hand-40
hand: {n_act: 6, seed: 123}
horizon: {N: 50}
cost: {penalty: smooth_abs}
