problem: chamber-sine
horizon: {N: 100, dtt: 0.005}
