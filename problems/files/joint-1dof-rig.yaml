# joint-1dof as deployed on the rig over the wire (`pneuma mpc --problem
# problems/files/joint-1dof-rig.yaml` against `pneuma rig --n-act 2 --mode hand`).
#
# The shipped joint-1dof keeps the spec's weights (alpha_u = alpha_w = 1e-4).
# On its own planning model they track the 0.3 rad sine to 1e-4 rad, but on
# the rig (thin-plate muscles of another volume, tube, spool lag, seal leak)
# the plans bang between the command bounds and the co-contraction (the sum
# of the two pressures, which the angle does not fix) drifts up to the supply
# pressure, where one muscle has nothing left to give: 0.04-0.2 rad RMSE.
# Penalizing the command rate (alpha_w) damps the first and pulling the
# commands towards udes = 0 (alpha_u) holds the co-contraction near the
# middle of the supply range: 0.003 rad RMSE in lockstep, 0.004 rad at
# 200 Hz real time (README, "The joint over the wire").
problem: joint-1dof
cost: {alpha_u: 0.1, alpha_w: 0.1}
