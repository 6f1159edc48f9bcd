problem: hand-40
horizon: {N: 1000000}
