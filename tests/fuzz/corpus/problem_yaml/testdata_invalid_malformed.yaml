problem: chamber-sine
horizon: {N: 100, dt: 0.005
bounds: {u_min: -2.0, u_max: 2.0}
