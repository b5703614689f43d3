"""A real controller: its clock (rate, zero-order hold, delay), its sensors, its motors.

Pure functions of (tick, true state, seed) on preallocated arrays, compiled with numba when
available and callable from Python, shared by every runner (controller/realtime/discrete.py).
"""
