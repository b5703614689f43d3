"""Any planar closed chain from an MJCF file: the numerical route (docs/mechanisms.md).

:mod:`.model` reads and checks a user's file (joints, loop-closing equality constraints,
motors, the task site); :mod:`.route` is the numerical kinematics with MuJoCo's own functions
as the model: the constraint residual and Jacobian, inverse kinematics of the closed chain
along a planned task motion, and the ASCs of the actuated set (the rank loss of the passive
joints' constraint block) with crossing times by bisection.
"""
